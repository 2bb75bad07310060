"""The docstring examples of the public modules (and of the harness's policy protocol) run as
doctests; the Gymnasium sections of the env docstring; the docs pages the README links."""

from __future__ import annotations

import doctest

import pytest

import baselines.harness.policies
import fishenv
import fishenv.agents
import fishenv.envs
import fishenv.vector


@pytest.mark.parametrize(
    ("module", "at_least"),
    [
        (fishenv, 4),
        (fishenv.envs, 6),
        (fishenv.agents, 7),
        (fishenv.vector, 5),
        (baselines.harness.policies, 5),
    ],
    ids=["fishenv", "fishenv.envs", "fishenv.agents", "fishenv.vector", "policies"],
)
def test_doctests(module, at_least):
    result = doctest.testmod(module, verbose=False, report=True, raise_on_error=False)
    assert result.failed == 0
    assert result.attempted >= at_least >= 1


def test_class_docstring_has_the_gymnasium_sections():
    doc = fishenv.FishEnv.__doc__
    sections = [
        "## Description",
        "## Action Space",
        "## Observation Space",
        "## Rewards",
        "## Starting State",
        "## Episode End",
        "## Arguments",
        "## Version History",
    ]
    positions = [doc.index(section) for section in sections]
    assert positions == sorted(positions)
    examples = doctest.DocTestFinder().find(fishenv.envs.FishEnv, "FishEnv")
    assert sum(len(t.examples) for t in examples) >= 5
