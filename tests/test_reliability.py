"""Holes found by adversarial probing (issue 13), each pinned by a regression test, and the
properties that generalise them: no accepted config aborts or fails later, a rejected call
changes nothing, the reward is finite and the sum of its terms, and types are what they say."""

from __future__ import annotations

import re
import subprocess
import sys
import textwrap

import gymnasium as gym
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import fishenv
import fishenv.agents
from fishenv import FishEnv
from fishenv.agents import DWA, NMPC, PurePursuit
from fishenv.vector import FishVectorEnv

KEYS = fishenv.config_keys()
ZERO = np.zeros(2, dtype=np.float32)


def _run_limited(code: str, address_space_gib: float) -> subprocess.CompletedProcess:
    """`code` in a fresh interpreter whose address space is capped (an abort shows as a signal)."""
    prelude = textwrap.dedent(
        f"""
        import resource
        limit = int({address_space_gib} * 2**30)
        resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
        """
    )
    return subprocess.run(
        [sys.executable, "-c", prelude + textwrap.dedent(code)],
        capture_output=True,
        text=True,
        timeout=300,
    )


# ------------------------------------------------------------------ 1. derived step limits


def test_an_absurd_derived_step_limit_is_refused_at_make_naming_the_keywords():
    with pytest.raises(ValueError) as excinfo:
        gym.make("fishenv/CircleObstacles-v0", speed=0.001, dt=1e-4, start=[0, 0, 1.57, 8, 9])
    message = str(excinfo.value)
    assert message.startswith("invalid `episode_steps`"), message
    assert "`speed`" in message and "`dt`" in message, message
    high = KEYS["episode_steps"]["high"]
    with pytest.raises(ValueError, match="episode_steps"):
        FishEnv("Track", waypoints=[[0, 0], [10000, 0]], speed=0.001, dt=1e-4)
    # With the limit given, the config is valid and the episode ends where it ends.
    env = gym.make(
        "fishenv/CircleObstacles-v0",
        speed=0.001,
        dt=1e-4,
        start=[0, 0, 1.57, 8, 9],
        episode_steps=int(high),
    )
    episode = PurePursuit().run_episode(env, seed=0, max_steps=50)
    assert episode["steps"] == 50 and len(episode["times"]) == 51


def test_a_random_track_limit_is_checked_on_the_probe_tracks():
    with pytest.raises(ValueError, match="`episode_steps`"):
        gym.make("fishenv/RandomTrack-v0", speed=0.001, dt=1e-4)


@pytest.mark.slow  # a fresh interpreter steps until its record outgrows a 1.5 GiB address space
def test_run_episode_with_the_largest_limit_raises_memory_error_not_an_abort():
    # A lap of 6.4 M steps does not fit its record in 1.5 GiB: the Rust record grows fallibly.
    result = _run_limited(
        """
        import gymnasium as gym, fishenv
        from fishenv.agents import PurePursuit
        corners = [[-2000, -2000], [2000, -2000], [2000, 2000], [-2000, 2000]]
        env = gym.make("fishenv/Track-v0", waypoints=corners, closed=True, speed=0.5,
                       dt=0.005, episode_steps=10_000_000, lose_track_distance=1e4)
        try:
            PurePursuit().run_episode(env, seed=0)
        except MemoryError as exc:
            print("MemoryError:", exc)
        """,
        address_space_gib=1.5,
    )
    assert result.returncode == 0, result.stderr[-2000:]
    assert "MemoryError: out of memory" in result.stdout and "episode record" in result.stdout


# ------------------------------------------------------- 2. random tracks and batch steps


def test_settings_that_rarely_draw_a_track_are_refused_at_make():
    with pytest.raises(ValueError) as excinfo:
        gym.make("fishenv/RandomTrack-v0", track_waypoints=10, track_max_turn=3.14)
    message = str(excinfo.value)
    # The tracks bend more than the curvature limit allows: the limit is named first (a
    # keyword since the school's slots need it), then what the caller set.
    assert message.startswith("invalid `track_max_curvature`"), message
    assert "`track_max_turn`" in message and "`track_waypoints`" in message
    names = re.findall(r"`([^`]+)`", message)
    assert all(name in KEYS for name in names), f"only keywords are named: {names}"


TRACK_SETTINGS = st.fixed_dictionaries(
    {
        "track_waypoints": st.integers(3, 14),
        "track_max_turn": st.floats(0.0, np.pi),
        "track_extent": st.floats(2.0, 8.0),
        "track_segment_length": st.floats(0.5, 4.0),
        "closed": st.booleans(),
    }
)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(TRACK_SETTINGS)
def test_an_accepted_random_track_config_resets_for_every_seed(config):
    try:
        env = FishEnv("RandomTrack", **config)
    except ValueError as exc:
        # Refused at make, naming a keyword.
        assert str(exc).startswith("invalid `track_") or "`closed`" in str(exc), exc
        return
    for seed in range(40):
        obs, info = env.reset(seed=seed)
        assert np.isfinite(obs).all()
    vec = FishVectorEnv(num_envs=16, preset="RandomTrack", **config)
    vec.reset(seed=0)
    rng = np.random.default_rng(0)
    for _ in range(60):
        vec.step(rng.uniform(-1, 1, (16, 2)).astype(np.float32))


BAD_BATCHES = {
    "nan": lambda n: np.full((n, 2), np.nan, np.float32),
    "one-inf": lambda n: np.vstack([np.zeros((n - 1, 2)), [[0, np.inf]]]).astype(np.float32),
    "shape": lambda n: np.zeros((n, 3), np.float32),
    "ragged": lambda n: [[0.0, 0.0]] * (n - 1) + [[0.0]],
    "bool": lambda n: np.zeros((n, 2), bool),
    "complex": lambda n: np.zeros((n, 2), np.complex128),
    "str": lambda n: "left",
}


@pytest.mark.parametrize("bad", list(BAD_BATCHES), ids=list(BAD_BATCHES))
def test_a_rejected_batch_step_moves_no_sub_env(bad):
    n = 6
    envs, twin = (FishVectorEnv(num_envs=n, preset="RandomTrack") for _ in range(2))
    actions = np.random.default_rng(1).uniform(-1, 1, (60, n, 2)).astype(np.float32)
    for v in (envs, twin):
        v.reset(seed=3)
        for a in actions[:30]:
            v.step(a)
    # A row of a sequence is named as such (`actions[5]`), as the school names `actions['fish_0']`.
    with pytest.raises((ValueError, TypeError), match=r"`actions?(\[\d+\])?`"):
        envs.step(BAD_BATCHES[bad](n))
    for a in actions[30:]:
        got, want = envs.step(a), twin.step(a)
        for x, y in zip(got[:4], want[:4], strict=True):
            assert np.array_equal(x, y)
        assert np.array_equal(got[4]["tracking_error"], want[4]["tracking_error"])


@pytest.mark.parametrize("same_step", [False, True])
def test_a_rejected_core_step_moves_no_sub_env_in_either_autoreset_mode(same_step):
    n = 5
    cores = [
        fishenv._core.VecEnvCore("RandomTrack", n, 1, {"episode_steps": 7}, same_step=same_step)
        for _ in range(2)
    ]
    actions = np.random.default_rng(2).uniform(-1, 1, (30, n, 2)).astype(np.float32)
    for core in cores:
        core.reset(list(range(n)))
        for a in actions[:10]:
            core.step(a)
    for bad in (np.full((n, 2), np.nan, np.float32), np.zeros((n + 1, 2), np.float32)):
        with pytest.raises(ValueError, match="`actions`"):
            cores[0].step(bad)
    with pytest.raises(TypeError):
        cores[0].step(np.zeros((n, 2), np.float64))
    for a in actions[10:]:
        for core in cores:
            core.step(a)
        for x, y in zip(cores[0].outputs(), cores[1].outputs(), strict=True):
            assert np.array_equal(x, y)


# ------------------------------------------------------------------- 6. out of memory


def test_batches_too_large_for_memory_raise_memory_error():
    result = _run_limited(
        """
        import gymnasium as gym, fishenv
        for make in (
            lambda: gym.make_vec("fishenv/CircleObstacles-v0", num_envs=10_000_000),
            lambda: gym.make_vec("fishenv/RandomTrack-v0", num_envs=200_000).reset(seed=0),
        ):
            try:
                make()
                print("built")
            except MemoryError as exc:
                print("MemoryError:", exc)
        """,
        address_space_gib=3,
    )
    assert result.returncode == 0, result.stderr[-2000:]
    assert result.stdout.count("MemoryError") == 2, result.stdout


# --------------------------------------------------------------------------- 7. reward


def test_zeta_below_its_range_is_refused():
    assert KEYS["obstacle_zeta"]["low"] > 0 and KEYS["obstacle_zeta"]["low_inclusive"]
    with pytest.raises(ValueError, match="`obstacle_zeta`"):
        FishEnv("Track", obstacle_zeta=5e-324)


REWARD_TERMS = ["reward_tracking", "reward_effort", "reward_obstacle", "reward_progress"]


@settings(max_examples=30, deadline=None)
@given(
    zeta=st.sampled_from([KEYS["obstacle_zeta"]["low"], 1e-3, KEYS["obstacle_zeta"]["high"]]),
    gain=st.sampled_from([0.0, 1.0, KEYS["obstacle_gain"]["high"]]),
    weight=st.sampled_from([0.0, 1.0, KEYS["reward_obstacle"]["high"]]),
    speed=st.floats(0.0, 5.0),
    seed=st.integers(0, 2**16),
)
def test_the_reward_is_finite_and_the_sum_of_its_terms(zeta, gain, weight, speed, seed):
    # Radius-0 obstacles on the path: the fish runs through their centres at speed.
    env = FishEnv(
        "Track",
        waypoints=[[0, 0], [3, 0], [6, 0]],
        obstacles=[[1.0, 0.0, 0.0], [2.0, 0.0, 0.0]],
        start=[speed, 0.0, 0.0, 0.0, 0.0],
        obstacle_zeta=zeta,
        obstacle_gain=gain,
        reward_obstacle=weight,
        reward_tracking=KEYS["reward_tracking"]["high"],
        max_acceleration=KEYS["max_acceleration"]["high"],
        lose_track_distance=KEYS["lose_track_distance"]["high"],
    )
    env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    for _ in range(40):
        _, reward, terminated, truncated, info = env.step(rng.uniform(-1, 1, 2))
        terms = [info[t] for t in REWARD_TERMS] + [info["reward_terminal"]]
        assert np.isfinite(terms).all() and np.isfinite(reward)
        assert reward == terms[0] + terms[1] + terms[2] + terms[3] + terms[4]
        if terminated or truncated:
            break


# ----------------------------------------------------------------- 8. copy=False arrays


def test_copy_false_end_reason_cannot_drift_from_the_truth():
    envs = gym.make_vec("fishenv/SCurve-v0", num_envs=3, copy=False, episode_steps=3)
    _, info = envs.reset(seed=0)
    with pytest.raises(ValueError, match="read-only"):
        info["end_reason"][0] = "goal"
    for step in range(1, 7):
        *_, info = envs.step(np.zeros((3, 2), np.float32))
        want = ["time_limit" if step % 4 == 3 else ""] * 3
        assert list(info["end_reason"]) == want, step
    # Every other copy=False array is rewritten whole by each step.
    obs, rewards, *_, info = envs.step(np.zeros((3, 2), np.float32))
    obs[:] = 99.0
    info["tracking_error"][:] = -1.0
    obs2, *_, info2 = envs.step(np.zeros((3, 2), np.float32))
    assert obs2 is obs and (obs2 != 99.0).any() and (info2["tracking_error"] >= 0).all()


# ---------------------------------------------------------------- 9. rejected resets


def test_a_rejected_reset_leaves_gymnasiums_generator_as_it_was():
    env = gym.make("fishenv/Track-v0")
    env.reset(seed=1)
    before = env.unwrapped.np_random.bit_generator.state
    with pytest.raises(ValueError, match="`options`"):
        env.reset(seed=5, options={"x": 1})
    assert env.unwrapped.np_random.bit_generator.state == before
    assert env.unwrapped.np_random_seed == 1
    envs = gym.make_vec("fishenv/Track-v0", num_envs=2)
    envs.reset(seed=1)
    before = envs.np_random.bit_generator.state
    for bad in ({"seed": 5, "options": {"x": 1}}, {"seed": [1, 2, 3]}, {"seed": -1}):
        with pytest.raises(ValueError):
            envs.reset(**bad)
        assert envs.np_random.bit_generator.state == before


# ----------------------------------------------------------------------------- 10. types

COMPLEX_AND_BYTES = {
    "speed": [np.complex128(0.5), np.complex64(0.5)],
    "start": [b"abcde", bytearray(b"abcde"), np.array([0, 0, 1.5, 0, 0], dtype=complex)],
    "waypoints": [
        np.array([[0, 0], [4, 1], [8, 0]], dtype=complex),
        [b"ab", b"cd"],
        b"abcdef",
    ],
    "obstacles": [[(5.0, 5.0, np.complex128(0.5))], [b"abc"]],
    "obstacle_count": [b"\x01\x02"],
}


@pytest.mark.parametrize(
    ("key", "value"),
    [(k, v) for k, values in COMPLEX_AND_BYTES.items() for v in values],
    ids=lambda x: type(x).__name__,
)
def test_complex_and_bytes_are_type_errors(key, value):
    preset = "RandomTrack" if key == "obstacle_count" else "Track"
    with pytest.raises(TypeError, match=f"`{key}"):
        FishEnv(preset, **{key: value})


AGENTS = {
    NMPC: fishenv.agents.nmpc_keys,
    DWA: fishenv.agents.dwa_keys,
    PurePursuit: fishenv.agents.pure_pursuit_keys,
}


@pytest.mark.parametrize("agent", list(AGENTS), ids=lambda a: a.__name__)
def test_complex_agent_keywords_are_type_errors(agent):
    for name, spec in AGENTS[agent]().items():
        if spec["kind"].startswith("real"):
            with pytest.raises(TypeError, match=f"`{name}`"):
                agent(**{name: np.complex128(1.0)})


@pytest.mark.parametrize("cast", [np.int64, np.int32, np.uint16, int], ids=lambda c: c.__name__)
def test_numpy_integers_are_ints(cast):
    env = FishEnv("Track", episode_steps=cast(7))
    env.reset(seed=0)
    assert env.core.max_episode_steps == 7
    assert FishEnv("RandomTrack", track_waypoints=cast(7)).config["track_waypoints"] == 7
    for agent in (NMPC, DWA):
        for name, spec in AGENTS[agent]().items():
            if spec["kind"].startswith("int"):
                agent(**{name: cast(max(int(spec["low"]), min(7, int(spec["high"]))))})
    with pytest.raises(TypeError, match="`episode_steps`"):
        FishEnv("Track", episode_steps=np.bool_(True))
    with pytest.raises(TypeError, match="`episode_steps`"):
        FishEnv("Track", episode_steps=np.float64(7.0))


def test_the_step_limits_two_names_must_agree_in_make_vec():
    with pytest.raises(ValueError, match="`episode_steps`.*`max_episode_steps`"):
        gym.make_vec("fishenv/SCurve-v0", num_envs=2, episode_steps=5, max_episode_steps=7)
    envs = gym.make_vec("fishenv/SCurve-v0", num_envs=2, episode_steps=5, max_episode_steps=5)
    envs.reset(seed=0)
    flags = [envs.step(np.zeros((2, 2), np.float32))[3][0] for _ in range(5)]
    assert flags == [False] * 4 + [True]


# ----------------------------------------------------- the property behind items 1, 2, 7

NUMERIC = {k: s for k, s in KEYS.items() if s["kind"] in ("real", "int", "int or None")}


def _at(spec: dict, where: str):
    """The keyword's value at its range's low or high end (just inside an open one), or mid."""
    integer = spec["kind"].startswith("int")
    low, high = spec["low"], spec["high"]
    if where == "mid":
        x = np.sqrt(low * high) if low > 0 else 0.5 * (low + high)
    elif where == "low":
        x = low if spec["low_inclusive"] else (low + 1 if integer else np.nextafter(low, np.inf))
    else:
        x = high if spec["high_inclusive"] else (high - 1 if integer else np.nextafter(high, 0))
    return int(x) if integer else float(x)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    preset=st.sampled_from(["Track", "SCurve", "CircleObstacles", "RandomTrack"]),
    picks=st.dictionaries(
        st.sampled_from(sorted(NUMERIC)), st.sampled_from(["low", "high", "mid"]), max_size=4
    ),
    seed=st.integers(0, 2**32),
)
def test_any_accepted_config_runs_episodes_and_batches(preset, picks, seed):
    config = {name: _at(NUMERIC[name], where) for name, where in picks.items()}
    try:
        env = FishEnv(preset, **config)
    except (ValueError, TypeError) as exc:
        assert str(exc).startswith("invalid `"), exc  # refused at make, naming a keyword
        return
    episode = PurePursuit().run_episode(env, seed=seed, max_steps=150)
    assert 1 <= episode["steps"] <= 150
    rewards = episode["rewards"]
    assert np.isfinite(rewards).all()
    terms = sum(episode[t] for t in [*REWARD_TERMS, "reward_terminal"])
    assert np.array_equal(rewards, terms)
    envs = FishVectorEnv(num_envs=3, preset=preset, **config)
    envs.reset(seed=seed)
    rng = np.random.default_rng(seed)
    for _ in range(40):
        obs, rewards, *_ = envs.step(rng.uniform(-1, 1, (3, 2)).astype(np.float32))
        assert np.isfinite(obs).all() and np.isfinite(rewards).all()
