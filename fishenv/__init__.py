"""fishenv: a robotic fish that tracks a reference trajectory and avoids obstacles.

The simulation of Wang et al., "Trajectory Tracking and Obstacle Avoidance of Robotic Fish
Based on NMPC" (Biomimetics 2023, 8, 529), with a Rust core behind the Gymnasium API.

>>> import gymnasium as gym
>>> import fishenv
>>> env = gym.make("fishenv/SCurve-v0")
>>> obs, info = env.reset(seed=0)
>>> obs.shape
(29,)
"""

from __future__ import annotations

from gymnasium.envs.registration import register

from fishenv._core import FishenvError, InternalError, __version__
from fishenv.envs import ENV_IDS, FishEnv, config_keys, info_columns

__all__ = [
    "ENV_IDS",
    "FishEnv",
    "FishenvError",
    "InternalError",
    "__version__",
    "config_keys",
    "info_columns",
]


def _register() -> None:
    # No max_episode_steps: a fixed TimeLimit per id would cut the episodes of keywords that
    # derive a longer limit (dt, speed, waypoints, episode_steps). A made env's spec carries
    # its own limit instead (FishEnv.spec), so spec readers and TimeAwareObservation see it.
    for env_id, preset in ENV_IDS.items():
        register(
            id=env_id,
            entry_point="fishenv.envs:FishEnv",
            vector_entry_point="fishenv.vector:FishVectorEnv",
            kwargs={"preset": preset},
        )


_register()
