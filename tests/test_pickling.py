"""Pickling beyond the env's contract (test_conformance_env.py copies every id mid-episode
three ways): a copy before the first reset, its frame, a copy continuing in a fresh process
(as RLlib's workers need; SB3's SubprocVecEnv is test_conformance_sb3.py's), agents' copies,
and damaged or foreign snapshots refused."""

from __future__ import annotations

import copy
import pickle
import struct
import subprocess
import sys

import cloudpickle
import gymnasium as gym
import numpy as np
import pytest
from _rollout import (
    PRELUDE,
    assert_records_equal,
    continue_rollout,
    episodes_ended,
)
from _rollout import actions as _actions

import fishenv
from fishenv import _core
from fishenv.agents import DWA, NMPC, PurePursuit

COPIERS = {
    "pickle": lambda obj: pickle.loads(pickle.dumps(obj)),
    "deepcopy": copy.deepcopy,
    "cloudpickle": lambda obj: cloudpickle.loads(cloudpickle.dumps(obj)),
}


def test_a_copy_before_the_first_reset_resets_like_the_original():
    env = gym.make("fishenv/RandomTrack-v0")
    clone = pickle.loads(pickle.dumps(env))
    ours = [("reset", *env.reset(seed=3)), *continue_rollout(env, _actions(200))]
    theirs = [("reset", *clone.reset(seed=3)), *continue_rollout(clone, _actions(200))]
    assert_records_equal(ours, theirs)


def test_a_copy_renders_the_same_frame_and_keeps_the_trail():
    env = gym.make("fishenv/CircleObstacles-v0", render_mode="rgb_array")
    env.reset(seed=0)
    for action in _actions(30):
        env.step(action)
    clone = copy.deepcopy(env)
    np.testing.assert_array_equal(env.render(), clone.render())


def test_a_copy_continues_in_a_fresh_process():
    # A tight lost-track distance ends episodes within the run: the copy resets there too.
    env = gym.make("fishenv/RandomTrack-v0", lose_track_distance=0.5)
    env.reset(seed=5)
    for action in _actions(20):
        env.step(action)
    actions = _actions(300, seed=9)
    script = (
        PRELUDE
        + "import pickle\nfrom _rollout import continue_rollout\n"
        + "env, actions = pickle.load(sys.stdin.buffer)\n"
        + "pickle.dump(continue_rollout(env, actions), sys.stdout.buffer)\n"
    )
    done = subprocess.run(
        [sys.executable, "-c", script],
        input=pickle.dumps((env, actions)),
        capture_output=True,
        check=False,
        timeout=120,
    )
    assert done.returncode == 0, done.stderr.decode()
    ours = continue_rollout(env, actions)
    assert_records_equal(ours, pickle.loads(done.stdout))
    assert episodes_ended(ours) >= 2, "episodes ended and the fresh copy reset after them"


def _active_set_nmpc() -> NMPC:
    return NMPC(qp_solver="active_set", sqp_iterations=20)


@pytest.mark.parametrize("agent_cls", [NMPC, _active_set_nmpc, PurePursuit, DWA])
@pytest.mark.parametrize("how", list(COPIERS))
@pytest.mark.parametrize("env_id", ["fishenv/CircleObstacles-v0", "fishenv/RandomTrack-v0"])
def test_agent_copies_act_bit_identically(agent_cls, how, env_id):
    env = gym.make(env_id)
    env.reset(seed=2)
    agent = agent_cls()
    agent_cls = type(agent)
    agent.reset(env)
    for _ in range(40):
        env.step(agent.act(env))
    env_copy, agent_copy = COPIERS[how](env), COPIERS[how](agent)
    assert type(agent_copy) is agent_cls
    for k in range(100):
        a, b = agent.act(env), agent_copy.act(env_copy)
        assert a.dtype == b.dtype == np.float32
        np.testing.assert_array_equal(a, b, err_msg=f"{agent_cls.__name__} action at step {k}")
        assert agent.last_solve["status"] == agent_copy.last_solve["status"]
        env.step(a)
        env_copy.step(b)


def test_an_unreset_agent_pickles_and_configured_keywords_survive():
    agent = NMPC(prediction_horizon=8, control_horizon=2)
    clone = pickle.loads(pickle.dumps(agent))
    env = gym.make("fishenv/SCurve-v0")
    env.reset(seed=0)
    clone.reset(env)
    assert clone.horizons[:2] == (8, 2)


def test_damaged_and_foreign_snapshots_are_refused_with_a_clear_error():
    env = gym.make("fishenv/SCurve-v0").unwrapped
    env.reset(seed=0)
    restore_env, env_bytes = env.core.__reduce__()
    assert restore_env is _core._restore_env
    with pytest.raises(ValueError, match=r"invalid `state`: not a fishenv FishEnv snapshot"):
        _core._restore_env(b"junk")
    with pytest.raises(ValueError, match=r"invalid `state`: damaged FishEnv snapshot"):
        _core._restore_env(env_bytes[0][:-9])
    _, agent_bytes = NMPC()._core.__reduce__()
    with pytest.raises(ValueError, match=r"a AgentCore snapshot, expected a FishEnv snapshot"):
        _core._restore_env(agent_bytes[0])
    other = env_bytes[0].replace(fishenv.__version__.encode(), b"9" * len(fishenv.__version__), 1)
    with pytest.raises(ValueError, match=r"written by fishenv 9+ .* cannot be restored"):
        _core._restore_env(other)


def _patched(data: bytes, old: bytes, new: bytes) -> bytes:
    assert data.count(old) == 1, "the patched bytes occur once"
    return data.replace(old, new)


_HORIZON, _ROLLOUT_DT = struct.pack("<d", 1.0), struct.pack("<d", 0.1)
#: One flipped exponent bit: 0.1 s becomes 2.3e-11 s, 4e10 rollout steps per sample.
_FLIPPED = struct.pack("<Q", struct.unpack("<Q", _ROLLOUT_DT)[0] ^ (1 << 57))
_DWA_DAMAGE = {
    "a flipped bit in rollout_dt": (_ROLLOUT_DT, _FLIPPED, "rollout_dt"),
    "a NaN rollout_dt": (_ROLLOUT_DT, struct.pack("<d", float("nan")), "rollout_dt"),
    "a negative horizon": (
        _HORIZON + _ROLLOUT_DT,
        struct.pack("<d", -1.0) + _ROLLOUT_DT,
        "horizon",
    ),
    # samples_per_axis (21, one varint byte) comes just before the horizon.
    "samples_per_axis=0": (
        bytes([21]) + _HORIZON + _ROLLOUT_DT,
        bytes([0]) + _HORIZON + _ROLLOUT_DT,
        "samples_per_axis",
    ),
}


@pytest.mark.parametrize("damage", list(_DWA_DAMAGE))
def test_a_dwa_snapshot_with_a_bad_config_is_refused_naming_state_and_the_field(damage):
    assert struct.unpack("<d", _FLIPPED)[0] == pytest.approx(2.3e-11, rel=0.02)
    old, new, field = _DWA_DAMAGE[damage]
    _, (data,) = DWA()._core.__reduce__()
    expected = rf"^invalid `state`: damaged AgentCore snapshot: `{field}`"
    with pytest.raises(ValueError, match=expected):
        _core._restore_agent(_patched(data, old, new))


def _varint(n: int) -> bytes:
    """postcard's encoding of an unsigned integer (LEB128)."""
    out = bytearray()
    while True:
        low, n = n & 0x7F, n >> 7
        out.append(low | (0x80 if n else 0))
        if not n:
            return bytes(out)


def test_an_env_snapshot_whose_path_has_one_sample_is_refused_at_restore():
    env = gym.make("fishenv/Track-v0").unwrapped
    env.reset(seed=0)
    positions = env.core.path_positions()
    _, (data,) = env.core.__reduce__()
    # The samples: a varint count, then 64 bytes each, the first 16 the position.
    first = data.index(positions[0].tobytes())
    while data[first + 64 : first + 80] != positions[1].tobytes():
        first = data.index(positions[0].tobytes(), first + 1)
    count = _varint(len(positions))
    assert data[first - len(count) : first] == count
    after = first + 64 * len(positions)
    one = data[: first - len(count)] + _varint(1) + data[first : first + 64] + data[after:]
    with pytest.raises(ValueError, match=r"^invalid `state`: .*`scenario.path.samples` must be 2"):
        _core._restore_env(one)
