"""The harness's `metrics.json` read back in tests, a duplicate key an error (the labels of a
suite's cases and agents must be unique)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any


def _no_duplicates(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    keys = [k for k, _ in pairs]
    assert len(keys) == len(set(keys)), f"duplicate keys in metrics.json: {keys}"
    return dict(pairs)


def read_metrics(out: Path) -> dict[str, Any]:
    """`out/metrics.json`, each object's keys checked unique."""
    return json.loads((out / "metrics.json").read_text(), object_pairs_hook=_no_duplicates)
