"""Stable-Baselines3's own env checker on every id (runs only where SB3 is installed)."""

from __future__ import annotations

import warnings

import gymnasium as gym
import pytest

import fishenv

env_checker = pytest.importorskip("stable_baselines3.common.env_checker")


@pytest.mark.parametrize("env_id", list(fishenv.ENV_IDS))
def test_sb3_check_env_passes_without_warnings(env_id):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        env_checker.check_env(gym.make(env_id).unwrapped, warn=True)
    assert [str(w.message) for w in caught] == []
