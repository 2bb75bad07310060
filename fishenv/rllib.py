"""Ray RLlib support (optional extra: ``pip install "fishenv[rllib]"``).

RLlib builds its envs from a registered *env creator* that receives one ``env_config`` dict
(an ``EnvContext``, which also carries the worker and vector indices). This module gives it
one for every fishenv id, registers it with Ray, and returns a minimal PPO configuration:

    >>> from fishenv.rllib import env_creator
    >>> env = env_creator({"id": "fishenv/CircleObstacles-v0", "speed": 0.4})
    >>> env.observation_space.shape
    (29,)
    >>> env_creator({"id": "fishenv/SCurve-v0", "sped": 0.4})  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    ValueError: unknown env_config key 'sped'; allowed: 'id', 'seed', 'num_envs', ...

Training (needs Ray; ``python -m baselines.learning.rllib_train`` is the command-line version)::

    import ray
    from fishenv.rllib import ppo_config

    ray.init(address="local", num_cpus=2, include_dashboard=False)  # a cluster: "auto"
    algo = ppo_config({"id": "fishenv/RandomTrack-v0", "seed": 0}).build_algo()
    result = algo.train()

``env_creator`` needs nothing beyond fishenv; ``register`` and ``ppo_config`` import Ray when
called and, where it is missing, raise ``ImportError`` with one line saying what to install.
``import fishenv`` never imports this module.
"""

from __future__ import annotations

import inspect
import itertools
import threading
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import gymnasium as gym
import numpy as np

import fishenv
from fishenv.envs import checked_seed, config_keys

if TYPE_CHECKING:  # only for the annotations; Ray is optional
    from ray.rllib.algorithms.ppo import PPOConfig

#: The line printed or raised when Ray RLlib (or torch, its learner backend) is missing.
INSTALL_HINT = 'fishenv.rllib needs Ray RLlib and torch: pip install "fishenv[rllib]"'

#: The id `env_creator` makes when `env_config` names none.
DEFAULT_ID = "fishenv/RandomTrack-v0"

#: The name `register` and `ppo_config` register the creator under by default.
DEFAULT_NAME = "fishenv"

# Keys of env_config that are not scenario keywords. `num_envs` is what RLlib adds itself
# in `gym_env_vectorize_mode="vector_entry_point"` (the native Rust batch).
_OWN_KEYS = ("id", "seed", "num_envs", "num_threads", "render_mode")

# How many envs this process made per (seed, worker, vector index): RLlib's synchronous
# vector env builds all sub-envs of a runner from one EnvContext, so the creation number is
# what tells them apart. Counted under a lock: env runners may create envs from threads.
_instances: dict[tuple[int, int, int], itertools.count] = {}
_instances_lock = threading.Lock()


def require_ray() -> None:
    """Import Ray RLlib and torch, or raise ImportError with the one-line install hint."""
    try:
        import ray.rllib  # noqa: F401
        import ray.tune.registry  # noqa: F401
        import torch  # noqa: F401
    except ImportError:
        raise ImportError(INSTALL_HINT) from None


def allowed_keys() -> tuple[str, ...]:
    """Every key `env_creator` accepts: its own, then the scenario keywords."""
    return (*_OWN_KEYS, *config_keys())


def worker_seed(seed: int, worker_index: int = 0, vector_index: int = 0, instance: int = 0) -> int:
    """The seed of one env: `seed` spread by NumPy's `SeedSequence` over the worker index, the
    vector index and the creation number, so every env gets its own reproducible stream and
    no two collide (unlike `seed + index`, where worker 1's env 0 meets worker 0's env 1)."""
    sequence = np.random.SeedSequence(
        checked_seed(seed), spawn_key=(int(worker_index), int(vector_index), int(instance))
    )
    # 63 bits: the native vector env seeds sub-env i with seed + i, which must stay < 2**64.
    return int(sequence.generate_state(1, dtype=np.uint64)[0]) & (2**63 - 1)


def _next_instance(key: tuple[int, int, int]) -> int:
    with _instances_lock:
        return next(_instances.setdefault(key, itertools.count()))


def _split(env_config: Mapping[str, Any] | None) -> tuple[str, dict[str, Any], dict[str, Any]]:
    """(id, own keys, scenario keywords) of `env_config`, or a ValueError naming a bad key."""
    if env_config is None:
        env_config = {}
    if not isinstance(env_config, Mapping):
        raise TypeError(f"`env_config` must be a dict, got {type(env_config).__name__}")
    known = allowed_keys()
    for key in env_config:
        if key not in known:
            allowed = ", ".join(repr(k) for k in _OWN_KEYS)
            raise ValueError(
                f"unknown env_config key {key!r}; allowed: {allowed} and the scenario "
                f"keywords of fishenv.config_keys()"
            )
    env_id = env_config.get("id", DEFAULT_ID)
    if env_id not in fishenv.ENV_IDS:
        raise ValueError(
            f"invalid env_config 'id': must be one of {', '.join(fishenv.ENV_IDS)}, got {env_id!r}"
        )
    own = {k: env_config[k] for k in _OWN_KEYS if k in env_config and k != "id"}
    if own.get("seed") is not None:
        own["seed"] = checked_seed(own["seed"])
    if "num_threads" in own and "num_envs" not in own:
        raise ValueError(
            "env_config 'num_threads' applies to the native vector env only: set it together "
            "with 'num_envs' (RLlib adds 'num_envs' in gym_env_vectorize_mode="
            "'vector_entry_point')"
        )
    scenario = {k: v for k, v in env_config.items() if k not in _OWN_KEYS}
    return env_id, own, scenario


def env_creator(env_config: Mapping[str, Any] | None = None) -> gym.Env | gym.vector.VectorEnv:
    """The env RLlib asks for: `gymnasium.make(env_config["id"], **scenario keywords)`.

    Keys: `id` (default "fishenv/RandomTrack-v0"), `seed` (optional), `render_mode`, and
    every scenario keyword of `fishenv.config_keys()`. With `num_envs` (which RLlib adds in
    `gym_env_vectorize_mode="vector_entry_point"`) it returns the native Rust batch
    `FishVectorEnv` of that many sub-envs (`num_threads` threads). An unknown key raises
    `ValueError` naming it; a bad value raises the env's own error, naming the keyword.

    With a `seed`, the env is reset once here with `worker_seed(seed, worker_index,
    vector_index, n)` — indices from RLlib's `EnvContext` (0 for a plain dict), n counting
    the envs this process made for that (seed, worker, vector index) — and its action space
    seeded with it, so later unseeded resets continue a stream of tracks that is distinct
    per env and reproducible run to run. RLlib's own `config.debugging(seed=...)` reseeds
    the envs at the first reset and then takes precedence. Note that RLlib passes a plain
    dict without the worker index to the native vector env: there, use
    `debugging(seed=...)` to tell the workers apart.
    """
    env_id, own, scenario = _split(env_config)
    worker_index = int(getattr(env_config, "worker_index", 0) or 0)
    vector_index = int(getattr(env_config, "vector_index", 0) or 0)
    render_mode = own.get("render_mode")
    if "num_envs" in own:
        env: Any = gym.make_vec(
            env_id,
            num_envs=own["num_envs"],
            vectorization_mode="vector_entry_point",
            num_threads=own.get("num_threads", 1),
            render_mode=render_mode,
            **scenario,
        )
    else:
        env = gym.make(env_id, render_mode=render_mode, **scenario)
    seed = own.get("seed")
    if seed is not None:
        key = (seed, worker_index, vector_index)
        derived = worker_seed(seed, worker_index, vector_index, _next_instance(key))
        env.reset(seed=derived)
        env.action_space.seed(derived)
    return env


def register(name: str = DEFAULT_NAME) -> str:
    """Register `env_creator` with Ray's registry under `name` (for `config.environment(name)`
    and Tune); returns `name`. The registry lives in the Ray cluster, so workers on other
    nodes find it, as long as fishenv is installed there too."""
    require_ray()
    from ray.tune.registry import register_env

    if not isinstance(name, str) or not name:
        raise ValueError(f"invalid `name`: must be a non-empty string, got {name!r}")
    register_env(name, env_creator)
    return name


#: The name `register_school` registers the school's creator under by default.
SCHOOL_NAME = "fishenv-school"


def school_env_creator(env_config: Mapping[str, Any] | None = None) -> Any:
    """The school (`fishenv.multi.parallel_env`) as an RLlib `MultiAgentEnv`, through Ray's
    own `ParallelPettingZooEnv` wrapper.

    Keys: `scenario` (an id, default "fishenv/CircleObstacles-v0"), `n_fish`, `formation`,
    `seed` (optional: the school is reset once with `worker_seed(seed, worker_index,
    vector_index, n)`, as `env_creator` does), and the school's (`fishenv.multi.school_keys()`)
    and the scenario's keywords. Needs Ray (`ImportError` with one line saying what to
    install otherwise) and PettingZoo.
    """
    require_ray()
    from ray.rllib.env.wrappers.pettingzoo_env import ParallelPettingZooEnv

    from fishenv.multi import parallel_env

    if env_config is not None and not isinstance(env_config, Mapping):
        raise TypeError(f"`env_config` must be a dict, got {type(env_config).__name__}")
    config = dict(env_config or {})
    seed = config.pop("seed", None)
    school = parallel_env(**config)
    if seed is not None:
        seed = checked_seed(seed)
        worker_index = int(getattr(env_config, "worker_index", 0) or 0)
        vector_index = int(getattr(env_config, "vector_index", 0) or 0)
        key = (seed, worker_index, vector_index)
        school.reset(seed=worker_seed(seed, worker_index, vector_index, _next_instance(key)))
    return ParallelPettingZooEnv(school)


def register_school(name: str = SCHOOL_NAME) -> str:
    """Register `school_env_creator` with Ray's registry under `name`; returns `name`."""
    require_ray()
    from ray.tune.registry import register_env

    if not isinstance(name, str) or not name:
        raise ValueError(f"invalid `name`: must be a non-empty string, got {name!r}")
    register_env(name, school_env_creator)
    return name


# The AlgorithmConfig methods whose keyword arguments `ppo_config` accepts as overrides, in
# the order a name is looked up (a few names, e.g. `lr`, exist in one section only).
_SECTIONS = (
    "env_runners",
    "training",
    "learners",
    "rl_module",
    "debugging",
    "evaluation",
    "reporting",
    "checkpointing",
    "fault_tolerance",
    "resources",
    "framework",
    "environment",
)


def _section_keywords(cls: type, section: str) -> set[str]:
    """The named keywords of `cls.section` and of the base-class methods it forwards its
    `**kwargs` to (PPOConfig.training passes on to AlgorithmConfig.training)."""
    names: set[str] = set()
    for base in cls.__mro__:
        method = base.__dict__.get(section)
        if method is not None:
            names.update(
                name
                for name, p in inspect.signature(method).parameters.items()
                if p.kind in (p.KEYWORD_ONLY, p.POSITIONAL_OR_KEYWORD) and name != "self"
            )
    return names


def _apply_overrides(config: Any, overrides: Mapping[str, Any]) -> None:
    """Route each override to the config method that takes it (`num_env_runners` to
    `env_runners(...)`, `lr` to `training(...)`, `seed` to `debugging(...)`, ...)."""
    calls: dict[str, dict[str, Any]] = {}
    for key, value in overrides.items():
        if key in ("env", "env_config"):
            raise ValueError(
                f"invalid override {key!r}: pass the env keywords as `env_config` (the first "
                f"argument of ppo_config); the env is always fishenv's creator"
            )
        for section in _SECTIONS:
            if key in _section_keywords(type(config), section):
                calls.setdefault(section, {})[key] = value
                break
        else:
            raise ValueError(
                f"unknown PPOConfig setting {key!r} in `overrides`; use a keyword of "
                f"PPOConfig.{'/'.join(_SECTIONS)}(...), e.g. num_env_runners, "
                f"num_envs_per_env_runner, train_batch_size_per_learner, minibatch_size, "
                f"num_epochs, lr, gamma, seed"
            )
    for section, kwargs in calls.items():
        getattr(config, section)(**kwargs)


def ppo_config(env_config: Mapping[str, Any] | None = None, **overrides: Any) -> PPOConfig:
    """A minimal PPO configuration (RLlib's new API stack, torch) on fishenv.

    `env_config` goes to `env_creator` (checked here, so a bad key fails now, not inside a
    worker); default `{"id": "fishenv/RandomTrack-v0"}`. Defaults: the local env runner only
    (`num_env_runners=0`), one env per runner, batches of 4000 steps in minibatches of 500,
    10 epochs, lr 3e-4, γ 0.99, λ 0.95, a 64×64 tanh MLP with a separate value network.
    `overrides` are keywords of the config's sections (`env_runners`, `training`, `learners`,
    `rl_module`, `debugging`, ...), each passed to the section that takes it:
    `num_env_runners=4`, `train_batch_size_per_learner=256`, `lr=1e-3`, `seed=0`, ...; an
    unknown name raises `ValueError`. The result is an ordinary `PPOConfig`: chain
    `.training(...)` etc. for more.
    """
    require_ray()
    from ray.rllib.algorithms.ppo import PPOConfig
    from ray.rllib.core.rl_module.default_model_config import DefaultModelConfig

    env_config = dict(env_config) if env_config is not None else {"id": DEFAULT_ID}
    env_id, own, scenario = _split(env_config)
    # Build one env now: a bad keyword value raises here, naming the keyword.
    gym.make(env_id, **scenario).close()
    config = (
        PPOConfig()
        .environment(env=register(), env_config=env_config)
        .framework("torch")
        .env_runners(num_env_runners=0, num_envs_per_env_runner=1)
        .training(
            train_batch_size_per_learner=4000,
            minibatch_size=500,
            num_epochs=10,
            lr=3e-4,
            gamma=0.99,
            lambda_=0.95,
        )
        .rl_module(
            model_config=DefaultModelConfig(
                fcnet_hiddens=[64, 64], fcnet_activation="tanh", vf_share_layers=False
            )
        )
    )
    _apply_overrides(config, overrides)
    return config
