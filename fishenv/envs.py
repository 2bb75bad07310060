"""The Gymnasium environment: a thin shell over the Rust core (`fishenv._core`).

Physics, observation, reward and termination all live in Rust; this module checks nothing
the core does not, and only adapts the calls to Gymnasium's API.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.envs.registration import EnvSpec

from fishenv import _core
from fishenv._rules import (
    checked_options,
    checked_render_mode,
    checked_seed,
    reset_seeds,
    unchanged_on_error,
    warn_without_render_mode,
)

#: Registered ids and the preset each one starts from, from the core's preset registry
#: (`rust/src/scenario/presets.rs`: one entry per id).
ENV_IDS: dict[str, str] = {p["id"]: p["name"] for p in _core.presets()}


#: The largest step limit an env can have (`episode_steps`' upper bound; a derived limit is
#: capped there): the spec's limit of a random track, whose own limit is drawn with it.
STEP_LIMIT_BOUND = int(_core.config_keys()["episode_steps"]["high"])


def config_keys(env_id: str | None = None) -> dict[str, dict[str, Any]]:
    """Every scenario keyword the envs accept, from the Rust core's keyword table.

    Each maps to `kind`, `unit`, `default`, `doc` and, for numbers, the allowed range as
    `low`, `high`, `low_inclusive`, `high_inclusive` (names: `choices`). Defaults are those
    of `env_id` if given (a registered id), else of `Track-v0` (of `RandomTrack-v0` for the
    random-track keywords). With `env_id`, only the keywords that id accepts are listed
    (`fishenv/Track-v0` has no `track_*` or random-obstacle keywords: only random tracks take
    them).
    """
    if env_id is None:
        return _core.config_keys()
    if env_id not in ENV_IDS:
        raise ValueError(f"invalid `env_id`: must be one of {sorted(ENV_IDS)}, got {env_id!r}")
    return _core.config_keys(ENV_IDS[env_id])


def info_columns() -> list[dict[str, str]]:
    """Every `info` key of a step, from the Rust core's schema: `name`, `dtype` (numpy's
    name; "str" for `end_reason`), `width` ("one" or "per_obstacle"), `unit` and `doc`.

    The single env's `info`, the vector env's info arrays (plus their `_key` masks and
    `autoreset`) and every episode record (`run_episode`, the harness) carry these keys.
    """
    return _core.info_columns()


class FishEnv(gym.Env[np.ndarray, np.ndarray]):
    """A planar robotic fish tracking a reference trajectory among circular obstacles.

    ## Description

    The model of Wang et al. (Biomimetics 2023), Eq. 10: state ζ = [u, v, ψ, X, Y] with body
    speeds u (surge) and v (sway) in m/s, heading ψ in rad and position (X, Y) in m;
    u̇ = a_x, v̇ = a_y, ψ̇ = a_y/u − a_x/v, Ẋ = u cos ψ − v sin ψ, Ẏ = u sin ψ + v cos ψ.
    The divisions in the yaw law are regularised as a/b → a·b/(b² + ε²), ε =
    `yaw_regularisation` (default 0.1 m/s), so the paper's start at rest is well defined.
    The model is advanced with forward Euler (the paper's Eq. 21) or RK4 every `dt` seconds.
    The fish must follow a time-indexed reference p_ref(t) moving along a path at `speed`
    (after a ramp from rest at `speed_ramp`), without touching any obstacle.

    ## Action Space

    `Box(-1, 1, (2,), float32)`: the normalised accelerations [a_x, a_y] / `max_acceleration`
    (default 5 m/s², the paper's F_p/m): a numpy array of shape (2,) with a float or integer
    dtype, a list or tuple of 2 real numbers, or any array-like numpy converts to one. Finite
    actions outside the box are clipped to it; non-finite actions, a wrong shape, a bool, str
    or object dtype or component raise `ValueError`, a complex one `TypeError` (naming
    `action`), and change nothing. The vector env, the SB3 adapter and the school read each
    action by the same rules (`fishenv._core.parse_actions`).

    ## Observation Space

    `Box(low, high, (29,), float32)`, every entry clipped to its bound:

    | index | observation                                               | unit | bound          |
    |-------|-----------------------------------------------------------|------|----------------|
    | 0, 1  | surge u, sway v                                           | m/s  | ±5             |
    | 2, 3  | sin, cos of heading error ψ − ψ_path                      | –    | ±1             |
    | 4     | signed cross-track error (> 0: left of the path)          | m    | ±5             |
    | 5     | along-track error s_fish − s_ref(t) (> 0: ahead)          | m    | ±5             |
    | 6–15  | p_ref(t + 0.4 k s), k = 1…5, body frame (x fwd, y left)   | m    | ±10            |
    | 16–27 | 3 nearest obstacles: x, y (body frame), radius, present   | m, – | ±10, [0, 5],   |
    |       | flag; padding (10, 0, 0, 0)                               |      | [0, 1] (flag)  |
    | 28    | progress s_fish / path length                             | –    | [0, 1]         |

    With `observe_obstacle_velocities=True` (`MovingObstacles-v0`, `RandomTrackMoving-v0`),
    6 entries follow: each observed obstacle slot's velocity (vx, vy) in the body frame
    (m/s, ±5; 0 for an empty slot), so the space is (35,); with `observe_current=True`, the 2
    entries of the current at the fish come last.

    ## Rewards

    r = − w_track·e_ref² − w_effort·‖a/a_max‖² − w_obs·Σ_o S_obs (u² + v²)/(d_o² + ζ)
    + w_progress·Δs − 10·[collision] − 10·[lost track] + 5·[goal], with e_ref the distance
    to p_ref(t) (m), d_o the distance to obstacle o's centre (m), Δs the step's progress along
    the path (m); the obstacle term is the paper's Eq. 19. Defaults: w_track = 1 /m²,
    w_effort = 0.01, w_obs = 0.1, S_obs = 1, ζ = 0.01 m², w_progress = 1 /m. Each term is in
    `info` (`reward_tracking`, `reward_effort`, `reward_obstacle`, `reward_progress`,
    `reward_terminal`).

    ## Starting State

    The preset's start state (the paper's: at rest, ψ = π/2), or `start`; for waypoint and
    random tracks, at rest at the first point heading along the path. Only the random-track
    ids draw anything at reset (the track, its obstacles and their motions, the water), from
    the env's own generator. Moving obstacles start where their motion has them at t = 0.

    ## Episode End

    Terminated on a collision (fish centre within an obstacle's radius plus `body_radius`),
    on reaching the end of the reference (within `goal_tolerance` of its arc length; one lap
    on closed paths), or on losing the track (cross-track error above `lose_track_distance`,
    default 3 m). Truncated after `episode_steps` (default 1.5× the reference's duration
    plus 10 s). `info["end_reason"]` says which ("" while running). Entering the safety
    distance is a safety violation, counted in `info["cost"]` and `info["safety_violations"]`,
    not a termination.

    ## Arguments

    `gymnasium.make(id, render_mode=None, **config)`; every keyword in `config_keys()` is
    accepted by every id, and an unknown or out-of-range keyword raises `ValueError` (a wrong
    type `TypeError`) naming it. The main ones: `waypoints` (list of (x, y), m), `closed`,
    `speed` (m/s), `speed_ramp` (m/s²), `obstacles` (list of (x, y, radius), m), `dt` (s),
    `start` ([u, v, ψ, X, Y]), `safety_distance` (m), `max_acceleration` (m/s²),
    `integrator` ("euler" or "rk4"), `episode_steps` (the env's own step limit;
    `gymnasium.make`'s own `max_episode_steps` adds Gymnasium's `TimeLimit` on top, which
    truncates with `info["end_reason"]` still "": `make` keeps that argument from the env).
    `env.spec.max_episode_steps` is the env's own limit (no `TimeLimit` is added for it): the
    derived or given one on a fixed path; on `RandomTrack-v0` without `episode_steps`, whose
    limit is derived from each drawn track, the largest possible one, `STEP_LIMIT_BOUND`.
    `render_mode="human"` where no window can open (Linux without a display, or matplotlib's
    Agg backend) draws nothing and warns once, at the first step. `env.unwrapped.overlay =
    agent` makes every frame draw what the agent intends (its plan: NMPC's prediction, DWA's
    rollout, Pure Pursuit's lookahead point), so `gymnasium.wrappers.RecordVideo` records it.
    The water (default calm: the plant is the model): `current` (a list of components, dicts
    of `kind` "uniform", "vortex", "shear" or "gauss_markov" and their parameters; m/s, m,
    m²/s, s), `damping` ([d1 1/s, d2 1/m]), `actuator_lag` (s), `actuator_gain`,
    `observation_noise` ([position m, heading rad, speeds m/s]) and `max_speed` (m/s, the
    plant's bound on the speed through the water); any of their numbers may be `[low, high]`,
    drawn at each reset and reported in the reset info's `water`. `info["current_x"]`,
    `info["current_y"]` are the current at the fish (m/s); `observe_current=True` appends it
    to the observation in the body frame (2 entries, m/s: a (31,) observation space);
    `RandomTrackCurrents-v0` is `RandomTrack-v0` in randomised water.
    Moving obstacles: an `obstacles` item may be a dict `{"position": [x, y], "radius": r,
    "velocity": [vx, vy]}` (m, m/s; with `"bounds": [x_min, y_min, x_max, y_max]` it bounces
    inside the box) or `{"waypoints": [[x, y], ...], "speed": s, "radius": r, "loop": bool}`
    (a patrol); `obstacle_speed_range` (m/s) makes a random track's obstacles cross it;
    `sensing_range` (m) limits the obstacles the fish senses (observation and agents) to those
    within it. Their `info` adds `obstacle_positions` and `obstacle_velocities` (slots × 2).
    `config_keys()` gives each keyword's kind, unit, default and allowed range;
    `env.unwrapped.config` is the complete configuration of an env, and
    `gymnasium.make(env.spec.id, **env.unwrapped.config)` rebuilds it.

    >>> import gymnasium as gym
    >>> import fishenv
    >>> env = gym.make("fishenv/Track-v0", waypoints=[(0, 0), (4, 1), (8, 0)], speed=0.4)
    >>> obs, info = env.reset(seed=1)
    >>> obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
    >>> round(env.unwrapped.time, 3)
    0.05
    >>> gym.make("fishenv/SCurve-v0", dt=-1.0)
    Traceback (most recent call last):
    ...
    ValueError: invalid `dt`: must be a finite number in [0.0001, 1] s, got -1

    ## Version History

    * v0: initial release. Water keywords, `current_x`/`current_y` and
      `RandomTrackCurrents-v0` were added later, then moving obstacles, `sensing_range`,
      `observe_obstacle_velocities`, `MovingObstacles-v0` and `RandomTrackMoving-v0`; in calm
      water with obstacles at rest (the defaults) every earlier v0 id steps and observes
      exactly as before (golden hashes).
    """

    metadata = {"render_modes": ["rgb_array", "human"], "render_fps": 20}
    #: The keys `reset(options=...)` accepts: none.
    reset_options: tuple[str, ...] = ()
    _overlay: Any = None

    def __init__(self, preset: str = "Track", render_mode: str | None = None, **config: Any):
        checked_render_mode(render_mode, self.metadata["render_modes"])
        self._spec: EnvSpec | None = None
        self._core = _core.FishEnvCore(preset, config)
        self.render_mode = render_mode
        self.metadata = {**self.metadata, "render_fps": max(1, round(1.0 / self._core.dt))}
        self.action_space = spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
        low, high = self._core.observation_bounds()
        self.observation_space = spaces.Box(low, high, dtype=np.float32)
        self._seeded = False
        self._viewer: Any = None
        self._warned_no_window = False
        if render_mode is not None:
            self._core.record_trail(True)

    @property
    def spec(self) -> EnvSpec | None:  # type: ignore[override]
        """The spec `gymnasium.make` gave this env, carrying the env's own step limit."""
        return self.__dict__.get("_spec")

    @spec.setter
    def spec(self, value: EnvSpec | None) -> None:
        # `make` sets a spec without a limit (its TimeLimit, if any, holds that): the env's own
        # limit is the one Gymnasium readers (TimeAwareObservation, spec.max_episode_steps) see.
        if value is not None and value.max_episode_steps is None:
            value = dataclasses.replace(value, max_episode_steps=self._core.step_limit)
        self._spec = value

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Starts an episode: (observation, info).

        `seed` (an int in [0, 2**64)) reseeds the env's generator and Gymnasium's
        `np_random`; None continues the env's own stream, except at the first reset, which
        draws the seed from `np_random` (entropy-seeded), as Gymnasium envs do. `options`
        must be None or a dict of `reset_options` (none: an unknown key is a `ValueError`
        naming it). A rejected reset (bad `seed` or `options`) changes nothing, `np_random`
        included. The rules are `fishenv._rules`', shared by every fishenv shell.
        """
        checked_options(options, self.reset_options)
        seed = None if seed is None else checked_seed(seed)
        # A reset that raises leaves Gymnasium's generator as it was, as it leaves the core.
        with unchanged_on_error(self):
            super().reset(seed=seed)
            (sub_seed,) = reset_seeds(
                seed, 1, first_reset=not self._seeded, np_random=lambda: self.np_random
            )
            result = self._core.reset(sub_seed)
        self._seeded = True
        if self.render_mode == "human":
            self.render()
        return result

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        result = self._core.step(action)
        if self.render_mode == "human":
            self.render()
            from fishenv.rendering import warn_once_without_window

            self._warned_no_window = warn_once_without_window(self._viewer, self._warned_no_window)
        return result

    def render(self) -> np.ndarray | None:
        if self.render_mode is None:
            warn_without_render_mode("render()", "pass render_mode to make()")
            return None
        frame = self._core.render(480, 480, self.current_overlay())
        if self.render_mode == "rgb_array":
            return frame
        from fishenv.rendering import present

        self._viewer = present(self._viewer, frame, self.metadata["render_fps"])
        return None

    @property
    def overlay(self) -> Any:
        """What `render()` draws over the scene: None (the default: the scene alone), a dict
        as `agent.overlay()` returns it, an object with an `overlay()` method (a
        `fishenv.agents` agent: the plan of its last `act`, at every frame), or a callable
        returning such a dict. A frame rendered after `env.step` (as `RecordVideo` renders)
        shows the plan that chose that step's action, made at the state before it. A bad
        dict makes `render()` raise `ValueError`/`TypeError` naming its key. Not copied by
        pickle or deepcopy (a copy draws none)."""
        return self._overlay

    @overlay.setter
    def overlay(self, value: Any) -> None:
        if not (
            value is None
            or isinstance(value, dict)
            or callable(getattr(value, "overlay", None))
            or callable(value)
        ):
            raise TypeError(
                "invalid `overlay`: must be None, a dict (as agent.overlay() returns), an "
                f"agent with an overlay() method or a callable returning a dict, got "
                f"{type(value).__name__}"
            )
        self._overlay = value

    def current_overlay(self) -> dict[str, Any] | None:
        """The dict `render()` draws now, from `overlay` (None: none)."""
        source = self._overlay
        if source is None or isinstance(source, dict):
            return source
        method = getattr(source, "overlay", None)
        return method() if callable(method) else source()

    def __getstate__(self) -> dict[str, Any]:
        # pickle / deepcopy / cloudpickle copy the Rust core exactly (FishEnvCore.__reduce__);
        # a human-mode window belongs to this process, so a copy opens its own. An overlay
        # is an agent of this process's loop: a copy draws none.
        return {**self.__dict__, "_viewer": None, "_overlay": None}

    def close(self) -> None:
        if self._viewer is not None:
            self._viewer.close()
            self._viewer = None

    @property
    def state(self) -> np.ndarray:
        """The true state [u, v, ψ, X, Y] (m/s, m/s, rad, m, m), float64, a copy."""
        return self._core.state

    @property
    def time(self) -> float:
        """Simulation time since reset (s)."""
        return self._core.time

    @property
    def dt(self) -> float:
        """Sampling time (s)."""
        return self._core.dt

    @property
    def config(self) -> dict[str, Any]:
        """The complete configuration: every keyword that applies to this env with its value
        (JSON-serialisable), so `gymnasium.make(env.spec.id, **env.unwrapped.config)` builds
        an env that gives the same rollout for the same seed."""
        return self._core.config()

    @property
    def core(self) -> Any:
        """The Rust environment core (for the reference agents and plots)."""
        return self._core
