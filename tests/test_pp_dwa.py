"""Pure Pursuit and DWA: the paper's orderings against NMPC, the equality of a Rust episode
with the same episode stepped through gymnasium.make, the Python API's errors and reports,
the DWA on an obstacle straight ahead, and the NumPy DWA peer (`baselines.peers.python_dwa`)."""

from __future__ import annotations

import functools

import gymnasium as gym
import numpy as np
import pytest

from baselines.harness.episodes import record_policy_episode
from baselines.peers.python_dwa import PythonDWA
from fishenv.agents import DWA, NMPC, PurePursuit

PAPER_IDS = ["fishenv/SCurve-v0", "fishenv/Cloverleaf-v0", "fishenv/CircleObstacles-v0"]
AGENTS = {"pp": PurePursuit, "dwa": DWA}
#: With NMPC too, the reference every ordering is measured against.
ALL_AGENTS = {"nmpc": NMPC, **AGENTS}
#: An obstacle straight ahead on a straight path (10 m along x, obstacle at x = 3 m).
STRAIGHT_BLOCKED = {
    "waypoints": [(0, 0), (10, 0)],
    "obstacles": [(3, 0, 0.3)],
    "safety_distance": 0.4,
}


@functools.cache
def episode(agent: str, env_id: str) -> dict:
    """One closed-loop Rust episode, seed 0 (cached: several tests read the same one)."""
    return ALL_AGENTS[agent]().run_episode(gym.make(env_id), seed=0)


def cross_track(agent: str, env_id: str) -> tuple[float, float]:
    e = np.abs(episode(agent, env_id)["cross_track_error"])
    return float(e.max()), float(np.sqrt(np.mean(e**2)))


def python_episode(env_id: str, agent, seed: int, **config) -> dict[str, np.ndarray]:
    env = gym.make(env_id, **config)
    env.reset(seed=seed)
    agent.reset(env)

    def act(_obs, e):
        """The agent's action, checked before the env sees it."""
        action = agent.act(e)
        assert action.dtype == np.float32 and action.shape == (2,)
        assert np.all(np.isfinite(action)) and e.action_space.contains(action)
        return action

    # Recorded as the harness records any policy stepped through gymnasium.make.
    return record_policy_episode(env, act, seed)


@pytest.mark.parametrize("env_id", ["fishenv/SCurve-v0", "fishenv/Cloverleaf-v0"])
def test_nmpc_tracks_tighter_than_pure_pursuit(env_id):
    nmpc_max, nmpc_rms = cross_track("nmpc", env_id)
    pp_max, pp_rms = cross_track("pp", env_id)
    assert episode("nmpc", env_id)["end_reason"] == episode("pp", env_id)["end_reason"] == "goal"
    assert nmpc_max < pp_max and nmpc_rms < pp_rms, (nmpc_max, pp_max, nmpc_rms, pp_rms)


def test_circle_obstacles_nmpc_and_dwa_avoid_and_nmpc_tracks_tighter():
    env_id = "fishenv/CircleObstacles-v0"
    radius = np.array([o[2] for o in gym.make(env_id).unwrapped.config["obstacles"]])
    for agent in ("nmpc", "dwa"):
        ep = episode(agent, env_id)
        assert ep["end_reason"] == "goal"
        assert np.all(ep["obstacle_distances"].min(axis=0) > radius)  # no contact
    assert cross_track("nmpc", env_id)[0] < cross_track("dwa", env_id)[0]


def test_pure_pursuit_collides_on_circle_obstacles():
    # PP has no obstacle handling: on the paper's obstacle scenario it runs into one. This is
    # the honest outcome of the paper's tracking baseline, asserted so a change is noticed.
    ep = episode("pp", "fishenv/CircleObstacles-v0")
    assert ep["end_reason"] == "collision"
    assert ep["obstacle_distances"][-1].min() <= 0.2


def test_pure_pursuit_default_lookahead_cuts_corners_like_the_paper():
    # The paper reports a maximum cross-track error of 0.2046 m on the S-curve for PP.
    worst, _ = cross_track("pp", "fishenv/SCurve-v0")
    assert 0.1 <= worst <= 0.4, worst


@pytest.mark.parametrize(
    ("agent", "env_id"),
    [
        # DWA's Python loop round the cloverleaf is the longest (seconds): the slow lane's.
        pytest.param(agent, env_id, marks=pytest.mark.slow)
        if (agent, env_id) == ("dwa", "fishenv/Cloverleaf-v0")
        else (agent, env_id)
        for agent in sorted(AGENTS)
        for env_id in PAPER_IDS
    ],
)
def test_rust_episode_equals_the_gymnasium_loop_bit_for_bit(agent, env_id):
    rust = episode(agent, env_id)
    python = python_episode(env_id, AGENTS[agent](), seed=0)
    np.testing.assert_array_equal(rust["states"], python["states"])
    np.testing.assert_array_equal(rust["rewards"], python["rewards"])
    assert rust["end_reason"] == python["end_reason"]
    assert np.all(np.isfinite(rust["actions"])) and np.all(np.abs(rust["actions"]) <= 1)


@pytest.mark.parametrize("env_id", ["fishenv/CircleObstacles-v0", "fishenv/RandomTrack-v0"])
@pytest.mark.parametrize("agent", sorted(ALL_AGENTS))
def test_identical_situations_give_identical_actions(agent, env_id):
    # Two agents built alike, on two envs reset alike, act alike: no hidden shared state.
    envs = [gym.make(env_id) for _ in range(2)]
    agents = [ALL_AGENTS[agent](), ALL_AGENTS[agent]()]
    for env, a in zip(envs, agents, strict=True):
        env.reset(seed=4)
        a.reset(env)
    for k in range(150):
        actions = [a.act(env) for env, a in zip(envs, agents, strict=True)]
        assert actions[0].dtype == actions[1].dtype == np.float32
        np.testing.assert_array_equal(actions[0], actions[1], err_msg=f"step {k}")
        results = [env.step(action) for env, action in zip(envs, actions, strict=True)]
        np.testing.assert_array_equal(envs[0].unwrapped.state, envs[1].unwrapped.state)
        assert results[0][1:4] == results[1][1:4], f"step {k}"
        if results[0][2] or results[0][3]:
            break


def test_last_solve_reports():
    env = gym.make("fishenv/CircleObstacles-v0")
    env.reset(seed=0)
    pp, dwa = PurePursuit(), DWA()
    for agent in (pp, dwa):
        agent.reset(env)
        agent.act(env)
    report = pp.last_solve
    assert set(report) >= {"status", "solve_time", "fallback", "curvature", "lookahead_point"}
    assert report["status"] == "ok" and report["fallback"] is False
    assert 0 <= report["solve_time"] < 0.01 and np.isfinite(report["curvature"])
    assert len(report["lookahead_point"]) == 2
    report = dwa.last_solve
    assert set(report) >= {"status", "samples", "admissible", "escaping", "fallback", "cost"}
    assert report["samples"] == 441 and 0 < report["admissible"] <= 441
    assert report["escaping"] is False and report["fallback"] is False
    assert np.isfinite(report["cost"]) and report["cost"] >= 0


def test_bad_use_raises_clear_errors():
    with pytest.raises(ValueError, match="`lookahead`"):
        PurePursuit(lookahead=1)
    with pytest.raises(ValueError, match="`samples_per_axis`"):
        DWA(samples_per_axis=1)
    with pytest.raises(ValueError, match="`horizon`"):
        DWA(horizon=-1)
    with pytest.raises(TypeError, match="`samples_per_axis`"):
        DWA(samples_per_axis=2.5)
    with pytest.raises(TypeError, match="`lookahead_gain`"):
        PurePursuit(lookahead_gain="far")
    with pytest.raises(TypeError, match="`horizon`"):
        DWA(horizon="1 s")
    for agent in (PurePursuit(), DWA()):
        with pytest.raises(TypeError, match="fishenv environment"):
            agent.reset(gym.make("CartPole-v1"))
        env = gym.make("fishenv/SCurve-v0")
        with pytest.raises(gym.error.ResetNeeded):
            agent.reset(env)  # env not reset
    env = gym.make("fishenv/SCurve-v0")
    env.reset(seed=0)
    with pytest.raises(gym.error.ResetNeeded, match="agent.reset"):
        DWA().act(env)


def test_pure_pursuit_act_before_reset_raises():
    env = gym.make("fishenv/SCurve-v0")
    env.reset(seed=0)
    with pytest.raises(gym.error.ResetNeeded, match="agent.reset"):
        PurePursuit().act(env)


def test_dwa_passes_an_obstacle_straight_ahead_without_needing_the_escape():
    # What happens: the 1 s rollouts already see the obstacle, so the DWA swerves (to the
    # right, y < 0: a_x is the outer sample index and ties go to the first) and passes it at
    # 0.47 m from its centre, never stalling, so the escape is never triggered.
    env = gym.make("fishenv/Track-v0", **STRAIGHT_BLOCKED)
    env.reset(seed=0)
    agent = DWA()
    agent.reset(env)
    escaping, fallback, distances = [], [], []
    while True:
        action = agent.act(env)
        escaping.append(agent.last_solve["escaping"])
        fallback.append(agent.last_solve["fallback"])
        _, _, terminated, truncated, info = env.step(action)
        distances.append(info["obstacle_distances"][0])
        if terminated or truncated:
            break
    assert info["end_reason"] == "goal"
    assert not any(escaping) and not any(fallback)
    closest = min(distances)
    assert 0.4 <= closest <= 0.55, closest  # outside the safety distance, close by
    assert info["safety_violations"] == 0
    ep = DWA().run_episode(gym.make("fishenv/Track-v0", **STRAIGHT_BLOCKED), seed=0)
    assert ep["obstacle_distances"].min() == pytest.approx(closest, abs=0)
    passing = ep["states"][1:][np.argmin(ep["obstacle_distances"][:, 0])]
    assert abs(passing[3] - 3.0) < 0.1 and passing[4] < -0.4  # abreast of it, on the right


def compare_with_rust(env_id: str, steps: int, **config) -> tuple[int, int]:
    """Drive `env_id` with the Rust DWA; on each state compute the Python DWA's action too.

    Returns (steps compared, steps with the same action). Where the actions differ, the Rust
    action must cost the same as the Python one in the Python cost table (a tie)."""
    env = gym.make(env_id, **config)
    env.reset(seed=0)
    rust = DWA()
    rust.reset(env)
    peer = PythonDWA(env)
    compared = same = 0
    for _ in range(steps):
        action = rust.act(env)
        mine = peer.act(env)
        report, own = rust.last_solve, peer.last_solve
        assert mine.dtype == np.float32 and env.action_space.contains(mine)
        if not report["escaping"]:
            compared += 1
            assert own["admissible"] == report["admissible"]
            assert own["fallback"] == report["fallback"]
            if np.array_equal(action, mine):
                same += 1
                if not report["fallback"]:
                    assert own["cost"] == pytest.approx(report["cost"], rel=1e-12, abs=1e-12)
            else:
                tie = peer.last_costs[peer.sample_index(action)]
                assert tie == pytest.approx(own["cost"], rel=1e-12, abs=1e-12)
        _, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            break
    return compared, same


def test_python_dwa_agrees_with_rust_on_circle_obstacles():
    compared, same = compare_with_rust("fishenv/CircleObstacles-v0", 100)
    assert compared >= 95
    assert same >= 0.95 * 100


@pytest.mark.parametrize(
    ("env_id", "config", "steps"),
    [
        ("fishenv/Track-v0", STRAIGHT_BLOCKED, 200),  # obstacle ahead: many inadmissible
        ("fishenv/SCurve-v0", {"integrator": "rk4"}, 40),  # the RK4 rollouts
        # Start inside the required clearance: no sample is admissible (the fallback).
        (
            "fishenv/Track-v0",
            {**STRAIGHT_BLOCKED, "obstacles": [(0.2, 0.0, 0.05)]},
            10,
        ),
    ],
)
def test_python_dwa_agrees_with_rust_on_other_states(env_id, config, steps):
    compared, same = compare_with_rust(env_id, steps, **config)
    assert compared == steps and same >= 0.95 * steps


def test_python_dwa_settings_are_checked():
    env = gym.make("fishenv/SCurve-v0")
    env.reset(seed=0)
    with pytest.raises(ValueError, match="`samples`"):
        PythonDWA(env, samples=3)
    with pytest.raises(ValueError, match="`escape_time`"):
        PythonDWA(env, escape_time=1.0)
    with pytest.raises(ValueError, match="`horizon`"):
        PythonDWA(env, horizon=-1)
    with pytest.raises(TypeError, match="`samples_per_axis`"):
        PythonDWA(env, samples_per_axis=2.5)
    assert PythonDWA(env, samples_per_axis=5).act(env).shape == (2,)


def test_dwa_escape_takes_it_around_a_wide_obstacle_straight_ahead():
    # A 0.8 m obstacle on a straight: every 1 s rollout that keeps 1.0 m clearance scores
    # worse than waiting, so the fish stalls until the escape moves its goal sideways.
    env = gym.make(
        "fishenv/Track-v0",
        waypoints=[(0, 0), (10, 0)],
        obstacles=[(3, 0, 0.8)],
        safety_distance=1.0,
    )
    env.reset(seed=0)
    agent = DWA()
    agent.reset(env)
    escaping, closest = 0, np.inf
    while True:
        action = agent.act(env)
        escaping += agent.last_solve["escaping"]
        _, _, terminated, truncated, info = env.step(action)
        closest = min(closest, info["obstacle_distances"][0])
        if terminated or truncated:
            break
    assert info["end_reason"] == "goal"
    assert escaping > 0
    assert closest >= 1.0
