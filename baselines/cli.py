"""Argument types shared by the `baselines` command lines (argparse names the option)."""

from __future__ import annotations

import argparse
import json
from typing import Any


def json_object(text: str) -> dict[str, Any]:
    """A JSON object of keywords, e.g. `'{"speed": 0.4}'`."""
    try:
        value = json.loads(text)
    except json.JSONDecodeError as exc:
        raise argparse.ArgumentTypeError(f"not JSON: {exc}") from None
    if not isinstance(value, dict):
        raise argparse.ArgumentTypeError("must be a JSON object of keywords")
    return value


def _int_at_least(text: str, low: int) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be an integer >= {low}, got {text!r}") from None
    if value < low:
        raise argparse.ArgumentTypeError(f"must be >= {low}, got {value}")
    return value


def positive(text: str) -> int:
    """An integer >= 1."""
    return _int_at_least(text, 1)


def non_negative(text: str) -> int:
    """An integer >= 0."""
    return _int_at_least(text, 0)
