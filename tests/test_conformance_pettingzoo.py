"""The PettingZoo contract of the school (`fishenv.multi`): PettingZoo's own parallel API and
seed tests on a school of every registered id, its AEC API test on each too (the AEC env is
PettingZoo's conversion of the parallel one), and its AEC seed, state and render tests;
pickling mid-episode; headless human rendering.

PettingZoo's tests (pettingzoo/test/: api_test, parallel_test, seed_test, state_test,
render_test) are run as they are: they are the yardstick. The school's behaviour (one fish =
the single env, formations, fish collisions, neighbours, errors, `--suite school`) is
test_multi.py's.
"""

from __future__ import annotations

import pickle
import sys
import warnings

import numpy as np
import pytest

import fishenv

pytest.importorskip("pettingzoo")

from pettingzoo.test import (  # noqa: E402
    api_test,
    parallel_api_test,
    parallel_seed_test,
    render_test,
    seed_test,
    state_test,
)

from fishenv.multi import env, parallel_env  # noqa: E402

ENV_IDS = list(fishenv.ENV_IDS)


def _school(env_id: str) -> dict:
    """Three fish on `env_id`, in a formation that fits its path."""
    if env_id == "fishenv/SCurve-v0":  # its tightest bend has too small a radius for a wedge
        return {"scenario": env_id, "n_fish": 3, "formation": "column"}
    if env_id.startswith("fishenv/RandomTrack"):
        return {"scenario": env_id, "n_fish": 3, "spacing": 0.4}
    return {"scenario": env_id, "n_fish": 3}


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_pettingzoo_parallel_api_and_seed_tests_pass(env_id):
    kwargs = _school(env_id)
    parallel_api_test(parallel_env(**kwargs), num_cycles=300)
    parallel_seed_test(lambda: parallel_env(**kwargs), num_cycles=50)


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_pettingzoo_aec_api_test_passes(env_id):
    api_test(env(**_school(env_id)), num_cycles=100)


def test_pettingzoo_aec_seed_state_and_render_tests_pass():
    kwargs = _school("fishenv/RandomTrack-v0")
    seed_test(lambda: env(**kwargs), num_cycles=200)
    with warnings.catch_warnings():
        # The school's state is unbounded (positions anywhere): PettingZoo's state test warns
        # that its Box reaches ±inf, as it does of any unbounded space. (On a random track with
        # fewer than 3 obstacles the empty slots are +inf, which it warns of too: so the
        # circle course here.)
        warnings.filterwarnings("ignore", "Environment's (minimum|maximum) state space value")
        circle = _school("fishenv/CircleObstacles-v0")
        state_test(env(**circle), parallel_env(**circle), num_cycles=50)
    with warnings.catch_warnings():
        # Headless: the human viewer has no window here.
        warnings.simplefilter("ignore")
        render_test(lambda render_mode=None: env(n_fish=3, render_mode=render_mode))


def test_a_pickled_school_continues_bit_identically():
    school = parallel_env("fishenv/RandomTrack-v0", n_fish=3, spacing=0.4, formation="column")
    school.reset(seed=5)
    rng = np.random.default_rng(0)
    for _ in range(20):
        school.step({a: rng.uniform(-1, 1, 2) for a in school.agents})
    copy = pickle.loads(pickle.dumps(school))
    for _ in range(30):
        actions = {a: rng.uniform(-1, 1, 2) for a in school.agents}
        first, second = school.step(actions), copy.step(actions)
        for a in first[0]:
            np.testing.assert_array_equal(first[0][a], second[0][a])
            assert first[1][a] == second[1][a]


def test_a_human_school_without_a_window_warns_once_at_the_first_step(monkeypatch):
    if not sys.platform.startswith("linux"):
        pytest.skip("the display check is Linux's")
    pytest.importorskip("matplotlib")
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setenv("MPLBACKEND", "Agg")
    school = parallel_env(n_fish=2, render_mode="human")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        school.reset(seed=0)
        assert caught == []
        for _ in range(3):
            school.step({a: [0.2, 0.0] for a in school.agents})
    assert len(caught) == 1 and 'render_mode="human" shows nothing' in str(caught[0].message)
    school.close()
