"""What the suites' tests share about the harness: `metrics.json` read back with a duplicate
key an error (the labels of a suite's cases and agents must be unique), and a trivial
learned policy to pass as `--policy`."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest


def _no_duplicates(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    keys = [k for k, _ in pairs]
    assert len(keys) == len(set(keys)), f"duplicate keys in metrics.json: {keys}"
    return dict(pairs)


def read_metrics(out: Path) -> dict[str, Any]:
    """`out/metrics.json`, each object's keys checked unique."""
    return json.loads((out / "metrics.json").read_text(), object_pairs_hook=_no_duplicates)


def coasting_policy(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> str:
    """A `module:callable` policy that always returns zero acceleration, importable for the
    rest of the test: the `--policy` argument naming it."""
    (tmp_path / "drift.py").write_text(
        "import numpy as np\n"
        "def coast(obs):\n    return np.zeros(2, dtype=np.float32)\n"
    )  # fmt: skip
    monkeypatch.syspath_prepend(str(tmp_path))
    return "drift:coast"
