"""Several fish: formation tracking with inter-fish avoidance as a PettingZoo env.

Needs PettingZoo (``pip install pettingzoo``); ``import fishenv`` never imports this module.

    >>> from fishenv.multi import parallel_env
    >>> env = parallel_env("fishenv/CircleObstacles-v0", n_fish=5, formation="wedge")
    >>> observations, infos = env.reset(seed=0)
    >>> sorted(observations)[:2], observations["fish_0"].shape
    (['fish_0', 'fish_1'], (44,))

The school's step advances every fish in one Rust call (`SchoolEnvCore`); the rules it
adds to the single-fish env (slots, fish collisions, neighbours, the shared reward term)
are in `docs/environment.md`, "A school of fish". `env(...)` is the AEC form, through
PettingZoo's own conversion.
"""

from __future__ import annotations

import functools
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from fishenv import _core
from fishenv._rules import (
    OwnGenerator,
    checked_options,
    checked_render_mode,
    checked_seed,
    parse_actions,
    reset_seeds,
    unchanged_on_error,
    warn_without_render_mode,
)
from fishenv.envs import ENV_IDS

try:
    from pettingzoo import ParallelEnv
    from pettingzoo.utils.conversions import parallel_to_aec
except ImportError as exc:  # pragma: no cover - depends on the install
    raise ImportError("fishenv.multi needs PettingZoo: pip install pettingzoo") from exc

__all__ = ["FishSchoolEnv", "DistributedController", "env", "parallel_env", "school_keys"]


def school_keys() -> dict[str, dict[str, Any]]:
    """The school's keywords (n_fish, formation, offsets, spacing, the fish distances,
    neighbours, formation_weight), described as `fishenv.config_keys()` describes the
    scenario's: kind, unit, default, doc and the range."""
    return _core.school_keys()


def _preset(scenario: str) -> str:
    if scenario in ENV_IDS:
        return ENV_IDS[scenario]
    if scenario in ENV_IDS.values():
        return scenario
    raise ValueError(
        f"invalid `scenario`: must be one of the ids {sorted(ENV_IDS)} (or their presets), "
        f"got {scenario!r}"
    )


class FishSchoolEnv(OwnGenerator, ParallelEnv):
    """A school of robotic fish tracking one reference in formation (PettingZoo parallel API).

    ## Description

    Every fish is the single-fish env of `scenario` (every scenario keyword applies to each
    fish alike; the episode's random track, obstacles and water are drawn once and shared).
    Fish `i` tracks its formation slot: the reference shifted by its (along, across) offset
    in the path frame, a virtual structure that bends with the path.

    ## Agents

    `fish_0` … `fish_{n-1}`. A fish whose episode ends leaves `agents`; it stays in the
    water where it stopped, a still obstacle to the others.

    ## Action Space

    Per fish, the single-fish action: `Box(-1, 1, (2,), float32)`, the normalised body
    accelerations (a_x, a_y) = action × max_acceleration (m/s²), read by the single env's
    rules (`FishEnv`'s Action Space); a bad one raises naming `actions['fish_0']` and
    changes nothing. `step` takes a dict with an action for every live fish.

    ## Observation Space

    Per fish, the single-fish observation (29 entries, more with the observation keywords),
    then its `neighbours` nearest other fish, nearest first, 5 entries each: present (0/1),
    relative position (x, y) in the body frame (m, ±10), relative ground velocity (vx, vy)
    in the body frame (m/s, ±5); (0, 10, 0, 0, 0) for an empty slot.

    ## Rewards

    The single-fish reward (Eq. 19, towards the fish's slot), minus `formation_weight` × the
    mean formation error (m) of the other fish that swam this step, minus the scenario's
    `collision_penalty` when another fish comes within `fish_collision_distance` (that
    penalty is then the terminal term, replacing the single-fish one). The reward is the sum
    of its terms in `info`: `reward_tracking + reward_effort + reward_obstacle +
    reward_progress + reward_terminal + formation_reward`, in that order, exactly.

    ## Starting State

    Each fish starts in its slot: the scenario's start carried along with the slot's offset.
    No two fish start within `fish_collision_distance` (world distance: a bend brings slots
    closer than their offsets say): on a fixed path such a formation is refused at
    construction (a `ValueError` naming `offsets`, or `spacing` and `formation`); a random
    track on which it would happen is redrawn (settings under which more than half of 16
    probe tracks would are refused at construction). Every fish swims after `reset`.

    ## Episode End

    A fish's episode ends by the single-fish rules (goal, obstacle collision, lost track,
    divergence: terminated; the step limit: truncated) or when another fish comes within
    `fish_collision_distance` (m, centre to centre): both fish terminate, with end reason
    "collision" and `fish_collision` true.

    ## Information

    Per fish, the single-fish info, plus `formation_error` (m), `nearest_fish_distance` (m),
    `fish_collision`, `fish_safety_violation` (another fish within `fish_safety_distance`),
    `fish_safety_violations` (count), `formation_reward`, `school_reward` (this step's reward)
    and `end_reason`; at `reset` in disturbed water, `water` (the numbers the episode's water
    was drawn with), as the single env reports it.

    ## Arguments

    `parallel_env(scenario="fishenv/CircleObstacles-v0", n_fish=5, formation="wedge",
    render_mode=None, **config)`: `formation` a name ("line_abreast", "column", "wedge") or a
    list of (along, across) offsets (m), one per fish; the school's other keywords
    (`school_keys()`) and the scenario's (`fishenv.config_keys()`) in `config`.
    `reset(seed, options)`: the single env's seeding (the first unseeded reset draws from
    the school's own `np_random`); no reset options (see `reset`).
    """

    metadata = {
        "name": "fishenv_school_v0",
        "render_modes": ["rgb_array", "human"],
        "render_fps": 20,
        "is_parallelizable": True,
    }
    #: The keys `reset(options=...)` accepts: none.
    reset_options: tuple[str, ...] = ()
    #: Keys `reset` ignores: PettingZoo's API tests pass `options={"options": 1}` only to see
    #: that `reset` takes the argument.
    ignored_options: tuple[str, ...] = ("options",)
    _seeded = False

    def __init__(
        self,
        scenario: str = "fishenv/CircleObstacles-v0",
        n_fish: int = 5,
        formation: str | list[Any] | np.ndarray = "wedge",
        render_mode: str | None = None,
        **config: Any,
    ):
        checked_render_mode(render_mode, self.metadata["render_modes"])
        own = set(_core.school_keys())
        school = {k: v for k, v in config.items() if k in own}
        rest = {k: v for k, v in config.items() if k not in own}
        school["n_fish"] = n_fish
        if isinstance(formation, str):
            school["formation"] = formation
        else:
            school["offsets"] = np.asarray(formation, dtype=np.float64).tolist()
        self.scenario = scenario
        self._core = _core.SchoolEnvCore(_preset(scenario), school, rest)
        self.render_mode = render_mode
        self.metadata = {**self.metadata, "render_fps": max(1, round(1.0 / self._core.dt))}
        n = self._core.n_fish
        self.possible_agents = [f"fish_{i}" for i in range(n)]
        self.agents: list[str] = []
        self._index = {name: i for i, name in enumerate(self.possible_agents)}
        # How action messages name each fish's action (`actions['fish_0']`).
        self._action_names = [f"actions[{name!r}]" for name in self.possible_agents]
        low, high = self._core.observation_bounds()
        self._observation_space = spaces.Box(low, high, dtype=np.float32)
        self._observation_spaces = {a: self._observation_space for a in self.possible_agents}
        self._action_spaces = {
            a: spaces.Box(-1.0, 1.0, (2,), dtype=np.float32) for a in self.possible_agents
        }
        self.state_space = spaces.Box(-np.inf, np.inf, (self._core.state_dim,), dtype=np.float64)
        self._viewer: Any = None
        self._warned_no_window = False
        if render_mode is not None:
            self._core.record_trail(True)

    @functools.cache  # noqa: B019 - one space object per agent, as PettingZoo asks
    def observation_space(self, agent: str) -> spaces.Box:
        return self._observation_spaces[agent]

    @functools.cache  # noqa: B019
    def action_space(self, agent: str) -> spaces.Box:
        return self._action_spaces[agent]

    @property
    def core(self) -> _core.SchoolEnvCore:
        """The Rust school (for the distributed controllers)."""
        return self._core

    def reset(
        self, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, dict[str, Any]]]:
        """Starts every fish's episode: (observations, infos), keyed by agent.

        `seed` (an int in [0, 2**64)) reseeds the school's generator (the episode's track,
        obstacles and water, drawn once for every fish) and `np_random`; None continues the
        school's own stream, except at the first reset, which draws the seed from
        `np_random` (entropy-seeded), as the single env does. `options` must be None or a
        dict; the school accepts no option (an unknown key is a `ValueError` naming it;
        `"options"`, PettingZoo's API-test probe, is ignored). A rejected reset changes
        nothing. The rules are `fishenv._rules`', shared by every fishenv shell.
        """
        checked_options(options, self.reset_options, self.ignored_options)
        seed = None if seed is None else checked_seed(seed)
        with unchanged_on_error(self):
            if seed is not None:
                self.reseed(seed)
            (school_seed,) = reset_seeds(
                seed, 1, first_reset=not self._seeded, np_random=lambda: self.np_random
            )
            obs, infos = self._core.reset(school_seed)
        self._seeded = True
        self.agents = self._swimming(self.possible_agents)
        if self.render_mode == "human":
            self.render()
        return (
            {a: obs[i] for i, a in enumerate(self.possible_agents)},
            {a: infos[i] for i, a in enumerate(self.possible_agents)},
        )

    def _actions(self, actions: dict[str, Any]) -> np.ndarray:
        """The (n_fish, 2) float64 actions of a step: one for every live fish, each read by
        the single env's rules (`fishenv._rules.parse_actions`), naming `actions['fish_i']`;
        a finished fish's row is zero (the core ignores it)."""
        if not isinstance(actions, dict):
            raise TypeError(f"`actions` must be a dict of agent -> action, got {type(actions)}")
        unknown = [a for a in actions if a not in self.agents]
        if unknown:
            raise ValueError(
                f"invalid `actions`: {unknown} are not live agents; live: {self.agents}"
            )
        missing = [a for a in self.agents if a not in actions]
        if missing:
            raise ValueError(f"invalid `actions`: no action for the live agents {missing}")
        rows = [actions.get(agent, (0.0, 0.0)) for agent in self.possible_agents]
        return parse_actions(rows, len(rows), float32=False, names=self._action_names)

    def step(self, actions: dict[str, Any]) -> tuple[dict, dict, dict, dict, dict]:
        if not self.agents:
            raise gym.error.ResetNeeded("every fish's episode has ended: call reset()")
        live = list(self.agents)
        batch = self._actions(actions)
        try:
            obs, rewards, terminated, truncated, infos = self._core.step(batch)
        except ValueError as exc:
            # The core names actions[i]; the agent's name is what a caller wrote.
            message = str(exc)
            for i in reversed(range(len(self.possible_agents))):
                message = message.replace(f"actions[{i}]", f"actions['fish_{i}']")
            raise ValueError(message) from None
        idx = [self._index[a] for a in live]
        result = (
            {a: obs[i] for a, i in zip(live, idx, strict=True)},
            {a: float(rewards[i]) for a, i in zip(live, idx, strict=True)},
            {a: bool(terminated[i]) for a, i in zip(live, idx, strict=True)},
            {a: bool(truncated[i]) for a, i in zip(live, idx, strict=True)},
            {a: infos[i] for a, i in zip(live, idx, strict=True)},
        )
        self.agents = self._swimming(live)
        if self.render_mode == "human":
            self.render()
            from fishenv.rendering import warn_once_without_window

            self._warned_no_window = warn_once_without_window(self._viewer, self._warned_no_window)
        return result

    def _swimming(self, agents: list[str]) -> list[str]:
        """Those of `agents` the core lets swim: `agents` never disagrees with it."""
        swimming = self._core.swimming
        return [a for a in agents if swimming[self._index[a]]]

    def state(self) -> np.ndarray:
        """The global state: per fish u, v, ψ, X, Y (m/s, m/s, rad, m, m), its slot's point
        (m) and whether it swims; then each obstacle slot's centre and radius (m).
        `ResetNeeded` before the first reset, as `step` and `render`."""
        return self._core.state()

    def render(self) -> np.ndarray | None:
        if self.render_mode is None:
            warn_without_render_mode("render()", "pass render_mode to parallel_env()")
            return None
        frame = self._core.render(480, 480)
        if self.render_mode == "rgb_array":
            return frame
        from fishenv.rendering import present

        self._viewer = present(self._viewer, frame, self.metadata["render_fps"])
        return None

    def close(self) -> None:
        if self._viewer is not None:
            self._viewer.close()
            self._viewer = None

    def __getstate__(self) -> dict[str, Any]:
        # The Rust school pickles itself (SchoolEnvCore.__reduce__); a window does not.
        return {**self.__dict__, "_viewer": None}


def _school(school: Any) -> FishSchoolEnv:
    """The fishenv school behind `school` (itself, or a PettingZoo wrapper's `unwrapped`);
    a `TypeError` naming `school` for anything else (a single-fish env, say)."""
    target = getattr(school, "unwrapped", school)
    if not isinstance(target, FishSchoolEnv):
        raise TypeError(
            "invalid `school`: must be a fishenv school (fishenv.multi.parallel_env(...)), "
            f"got {type(school).__name__}"
        )
    return target


class DistributedController:
    """One agent of `kind` ("nmpc", "dwa", "pure_pursuit") per fish, each solving on its own
    with the other fish as moving obstacles along their communicated plans (NMPC's predicted
    trajectories, a step old; a straight line for agents without one). `config` takes the
    kind's keywords (`fishenv.agents.agent_keys(kind)`). `school` is a fishenv school (a
    `TypeError` naming `school` otherwise).

    The controller survives `pickle`, `copy.deepcopy` and `cloudpickle` (its agents, their
    warm starts and last plans), and the copy continues bit for bit, so a distributed rollout
    can be checkpointed with its school.

        >>> school = parallel_env("fishenv/CircleObstacles-v0", n_fish=3)
        >>> controller = DistributedController("nmpc", school)
        >>> observations, infos = school.reset(seed=0)
        >>> controller.reset(school)
        >>> actions = controller.act(school)   # {"fish_0": array([a_x, a_y]), ...}
        >>> _ = school.step(actions)
    """

    def __init__(self, kind: str, school: FishSchoolEnv, **config: Any):
        n_fish = len(_school(school).possible_agents)
        self.kind = kind
        self._core = _core.SchoolControllerCore(kind, n_fish, config)

    def reset(self, school: FishSchoolEnv) -> None:
        """Resets every fish's agent (after the school's reset)."""
        self._core.reset(_school(school).core)

    def act(self, school: FishSchoolEnv) -> dict[str, np.ndarray]:
        """The live fish's actions, from one distributed step (the GIL released)."""
        school = _school(school)
        actions = self._core.act(school.core)
        return {a: actions[school._index[a]] for a in school.agents}

    def plan(self, i: int) -> np.ndarray:
        """Fish `i`'s last communicated plan: (k, 2) positions (m); `i` in [0, n_fish), else
        a `ValueError` naming `i`."""
        return self._core.plan(i)

    def reports(self) -> list[tuple[float, int, bool]]:
        """Each fish's last act: (solve time in s, iterations, fallback)."""
        return self._core.reports()


def parallel_env(
    scenario: str = "fishenv/CircleObstacles-v0",
    n_fish: int = 5,
    formation: str | list[Any] | np.ndarray = "wedge",
    render_mode: str | None = None,
    **config: Any,
) -> FishSchoolEnv:
    """The school as a PettingZoo `ParallelEnv` (see `FishSchoolEnv`)."""
    return FishSchoolEnv(scenario, n_fish, formation, render_mode, **config)


def env(**kwargs: Any):
    """The school as a PettingZoo AEC env, through PettingZoo's own conversion."""
    return parallel_to_aec(parallel_env(**kwargs))
