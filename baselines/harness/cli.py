"""Argument types and loaders shared by the `baselines` command lines."""

from __future__ import annotations

import argparse
import importlib
import json
from collections.abc import Callable
from typing import Any


class EvaluationError(Exception):
    """A name, file or policy the evaluation cannot use (one line of its report)."""


def cause(exc: BaseException) -> str:
    """An exception as a line of a report: its type too, since user code may raise anything."""
    return f"{type(exc).__name__}: {exc}"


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


def int_in(low: int, high: int) -> Callable[[str], int]:
    """An argparse type: an integer in [low, high]."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            value = low - 1
        if not low <= value <= high:
            raise argparse.ArgumentTypeError(f"must be an integer in [{low}, {high}], got {text!r}")
        return value

    return parse


def positive(text: str) -> int:
    """An integer >= 1."""
    return _int_at_least(text, 1)


def non_negative(text: str) -> int:
    """An integer >= 0."""
    return _int_at_least(text, 0)


def load_callable(
    spec: str,
    label: str,
    error: type[Exception] = ValueError,
    catch: tuple[type[BaseException], ...] = (Exception,),
) -> Callable[..., Any]:
    """The callable a `module:attr` spec names (e.g. a policy obs -> action).

    A failure of type `catch` while importing or looking it up, or a value that is not
    callable, raises `error` as "`label` 'spec': ...", naming the cause.
    """
    module_name, _, attr = spec.partition(":")
    try:
        value = getattr(importlib.import_module(module_name), attr)
    except catch as exc:
        raise error(f"{label} {spec!r}: {cause(exc)}") from None
    if not callable(value):
        raise error(f"{label} {spec!r}: {attr} is not callable")
    return value
