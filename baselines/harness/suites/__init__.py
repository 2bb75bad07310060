"""The evaluation's suites (`python -m baselines.evaluate --suite NAME`), one module each, each
a `Suite` (`base`): `paper` (the scenarios as they are), `currents` (under water disturbances),
`moving` (among moving obstacles) and `school` (several fish in formation).

The currents and moving suites' cases are importable from here too, as they were from the
former `baselines/harness/suites.py`."""

from __future__ import annotations

from baselines.harness.suites.base import Suite
from baselines.harness.suites.currents import (
    VORTEX_SPEED_MPS,
    CurrentsSuite,
    current_field,
    currents_cases,
    currents_summary,
    directions,
    group_of,
    place_vortex,
)
from baselines.harness.suites.moving import ENCOUNTER_RADIUS_M, MOVING_CASES, MovingSuite, encounter
from baselines.harness.suites.paper import PaperSuite
from baselines.harness.suites.school import SchoolSuite

#: `--suite` name → its suite (a fresh one per evaluation: it keeps what it draws at the end).
SUITES: dict[str, type[Suite]] = {
    "paper": PaperSuite,
    "currents": CurrentsSuite,
    "moving": MovingSuite,
    "school": SchoolSuite,
}

__all__ = [
    "ENCOUNTER_RADIUS_M",
    "MOVING_CASES",
    "SUITES",
    "VORTEX_SPEED_MPS",
    "Suite",
    "current_field",
    "currents_cases",
    "currents_summary",
    "directions",
    "encounter",
    "group_of",
    "place_vortex",
]
