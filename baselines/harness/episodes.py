"""One record format for every episode, whether a Rust agent ran it in Rust or a Python
policy stepped it through `gymnasium.make`: a dict of numpy arrays (the keys of
`AgentCore.run_episode`), so the metrics and plots treat both alike. The policies are those
of `baselines.harness.policies`."""

from __future__ import annotations

import time
from typing import Any

import gymnasium as gym
import numpy as np

import fishenv
from baselines.harness.policies import AgentPolicy, Policy, reset_policy

#: The per-step info columns a record carries (the core's schema), with their dtypes.
STEP_COLUMNS = {
    c["name"]: np.dtype(c["dtype"])
    for c in fishenv.info_columns()
    if c["width"] == "one" and c["dtype"] != "str"
}


def run_episode(env: gym.Env, policy: Policy, seed: int | None) -> dict[str, Any]:
    """One episode of `policy` on `env` from `seed`: in Rust for an `AgentPolicy`
    (`AgentPolicy.run_episode`), through `env.step` for any other policy
    (`record_policy_episode`); the same record either way."""
    if isinstance(policy, AgentPolicy):
        return policy.run_episode(env, seed)
    return record_policy_episode(env, policy, seed)


def record_policy_episode(env: gym.Env, policy: Policy, seed: int | None) -> dict[str, Any]:
    """Resets `env` with `seed`, then the policy (`reset_policy`), and steps `env` with
    `policy` until the episode ends.

    Each action goes to `env.step` as the policy returned it, so a malformed action raises
    the env's `ValueError` naming the problem. `act_times` is the policy's wall-clock time.
    """
    obs, info = env.reset(seed=seed)
    reset_policy(policy, env)
    core = env.unwrapped.core
    states, times, distances = [core.state], [core.time], [info["obstacle_distances"]]
    # Obstacles that move: where each was and how fast, per state (as run_episode records).
    motion = {k: [info[k]] for k in ("obstacle_positions", "obstacle_velocities") if k in info}
    actions, rewards, act_times = [], [], []
    columns: dict[str, list] = {name: [] for name in STEP_COLUMNS}
    end = ""
    while True:
        start = time.perf_counter()
        action = policy(obs, env)
        act_times.append(time.perf_counter() - start)
        obs, reward, terminated, truncated, info = env.step(action)
        # What the env applied: finite actions are clipped to the box (the step accepted it).
        actions.append(np.clip(np.asarray(action, dtype=np.float64).reshape(2), -1.0, 1.0))
        rewards.append(reward)
        for key, values in columns.items():
            values.append(info[key])
        states.append(core.state)
        times.append(core.time)
        distances.append(info["obstacle_distances"])
        for key, values in motion.items():
            values.append(info[key])
        if terminated or truncated:
            end = info["end_reason"] or ("time_limit" if truncated else "")
            break
    record = {
        "states": np.array(states),
        "times": np.array(times),
        "actions": np.array(actions),
        "rewards": np.array(rewards),
        "obstacle_distances": np.array(distances).reshape(len(states), -1),
        **{key: np.array(values) for key, values in motion.items()},
        "act_times": np.array(act_times),
        "fallbacks": np.zeros(len(actions), dtype=bool),
        "end_reason": end,
        "steps": len(actions),
    }
    record.update(
        {key: np.array(values, dtype=STEP_COLUMNS[key]) for key, values in columns.items()}
    )
    return record
