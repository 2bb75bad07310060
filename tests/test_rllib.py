"""RLlib support: the env creator and its errors always; registration and a PPO smoke run
only where the rllib extra (Ray RLlib and torch) is installed."""

from __future__ import annotations

import doctest
import json
import subprocess
import sys
import textwrap

import gymnasium as gym
import numpy as np
import pytest

import fishenv
import fishenv.rllib as rllib
from baselines.learning import rllib_train

# Every algorithm RLlib builds re-registers its env under one gymnasium id, and gymnasium
# warns from the second on: expected in a test process that builds several. (Ray 2.61's
# deprecation notices go to its logger, not to `warnings`, so nothing else needs filtering.)
pytestmark = pytest.mark.filterwarnings(
    "ignore:.*Overriding environment rllib-single-agent-env-v0 already in registry:UserWarning"
)


class Context(dict):
    """RLlib's EnvContext in shape: the env_config dict plus the worker and vector indices
    (the real one is used where Ray is installed, see test_real_env_context_is_accepted)."""

    def __init__(self, config: dict, worker_index: int = 0, vector_index: int = 0):
        super().__init__(config)
        self.worker_index, self.vector_index = worker_index, vector_index


def _track(env) -> np.ndarray:
    env.reset()
    return env.unwrapped.core.path_positions()


def test_import_fishenv_imports_neither_ray_nor_the_extras():
    code = (
        "import sys, fishenv, gymnasium as gym; gym.make('fishenv/SCurve-v0'); "
        "print(sorted(m for m in ('ray', 'fishenv.rllib', 'minari', 'torch', "
        "'baselines.learning.demos') if m in sys.modules))"
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == "[]"


def test_docstring_examples_run():
    result = doctest.testmod(rllib, report=False)
    assert result.failed == 0 and result.attempted >= 3


def test_env_creator_makes_the_id_with_its_keywords():
    env = rllib.env_creator({"id": "fishenv/Track-v0", "waypoints": [[0, 0], [4, 1], [8, 0]]})
    assert env.spec.id == "fishenv/Track-v0"
    assert env.spec.kwargs["waypoints"] == [[0, 0], [4, 1], [8, 0]]
    assert env.observation_space.shape == (29,) and env.action_space.shape == (2,)
    default = rllib.env_creator({})
    assert default.spec.id == rllib.DEFAULT_ID == "fishenv/RandomTrack-v0"
    assert rllib.env_creator(None).spec.id == rllib.DEFAULT_ID


def test_env_creator_rejects_unknown_keys_and_values_naming_them():
    with pytest.raises(ValueError, match="unknown env_config key 'sped'.*'id', 'seed'"):
        rllib.env_creator({"sped": 0.5})
    with pytest.raises(ValueError, match="env_config 'id'.*fishenv/SCurve-v0.*got 'CartPole-v1'"):
        rllib.env_creator({"id": "CartPole-v1"})
    with pytest.raises(ValueError, match="invalid `speed`"):
        rllib.env_creator({"speed": -1.0})
    with pytest.raises(ValueError, match="invalid `seed`"):
        rllib.env_creator({"seed": -3})
    with pytest.raises(ValueError, match="'num_threads'.*'num_envs'"):
        rllib.env_creator({"num_threads": 2})
    with pytest.raises(TypeError, match="`env_config` must be a dict, got list"):
        rllib.env_creator([("id", "fishenv/SCurve-v0")])
    assert set(fishenv.config_keys()) < set(rllib.allowed_keys())


def test_seeded_envs_differ_per_worker_and_vector_index():
    tracks = [
        _track(rllib.env_creator(Context({"seed": 7}, worker_index=w, vector_index=v)))
        for w, v in [(0, 0), (1, 0), (0, 1), (2, 3)]
    ]
    for i in range(len(tracks)):
        for j in range(i + 1, len(tracks)):
            assert tracks[i].shape != tracks[j].shape or not np.array_equal(tracks[i], tracks[j])
    # Two sub-envs built from one context (RLlib's synchronous vector env) differ too.
    a = _track(rllib.env_creator(Context({"seed": 8}, worker_index=4)))
    b = _track(rllib.env_creator(Context({"seed": 8}, worker_index=4)))
    assert a.shape != b.shape or not np.array_equal(a, b)


def test_seeded_envs_are_reproducible_across_processes():
    # A fresh process makes the same sequence of envs, so a restarted run sees the same tracks.
    script = textwrap.dedent(
        """
        import json, fishenv.rllib as r
        class C(dict):
            def __init__(self, d, w):
                super().__init__(d); self.worker_index, self.vector_index = w, 0
        out = []
        for w in (0, 0, 1):
            env = r.env_creator(C({"seed": 11}, w))
            env.reset()
            out.append(env.unwrapped.core.path_positions()[:5].round(9).tolist())
        print(json.dumps(out))
        """
    )
    runs = [
        json.loads(subprocess.run([sys.executable, "-c", script], capture_output=True,
                                  text=True, check=True).stdout)
        for _ in range(2)
    ]  # fmt: skip
    assert runs[0] == runs[1]
    # All three envs differ pairwise (a chained `!=` would never compare the first and last).
    assert len({json.dumps(track) for track in runs[0]}) == 3, runs[0]


def test_worker_seed_is_a_spread_not_an_offset():
    seeds = {rllib.worker_seed(0, w, v) for w in range(8) for v in range(8)}
    assert len(seeds) == 64 and all(0 <= s < 2**63 for s in seeds)
    # Distinct over base seed, worker, vector index and creation number together, where
    # `seed + index` would collide (worker 1's env 0 = worker 0's env 1 = base seed 1's env 0).
    grid = [(s, w, v, i) for s in range(3) for w in range(4) for v in range(4) for i in range(4)]
    assert len({rllib.worker_seed(*key) for key in grid}) == len(grid)
    # The documented derivation (SeedSequence over the indices, 63 bits), pinned as a literal
    # too: a restarted run must meet the same tracks, across releases.
    documented = np.random.SeedSequence(5, spawn_key=(1, 2, 3)).generate_state(1, np.uint64)
    assert rllib.worker_seed(5, 1, 2, 3) == int(documented[0]) & (2**63 - 1)
    assert rllib.worker_seed(5, 1, 2, 3) == 7370926490392741681
    assert rllib.worker_seed(0) == rllib.worker_seed(0, 0, 0, 0) == 4189226428916626942
    with pytest.raises(ValueError, match="invalid `seed`"):
        rllib.worker_seed(-1)


def test_num_envs_gives_the_native_vector_env():
    envs = rllib.env_creator({"id": "fishenv/CircleObstacles-v0", "num_envs": 3, "seed": 1})
    assert isinstance(envs, gym.vector.VectorEnv) and envs.num_envs == 3
    obs, _ = envs.reset()
    assert obs.shape == (3, 29)


def test_missing_ray_gives_one_line_saying_what_to_install(monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "ray", None)  # import ray -> ImportError
    monkeypatch.setitem(sys.modules, "ray.rllib", None)
    with pytest.raises(
        ImportError, match=r'^fishenv.rllib needs .*pip install "fishenv\[rllib\]"$'
    ):
        rllib.ppo_config()
    with pytest.raises(ImportError, match=r"pip install"):
        rllib.register()
    with pytest.raises(ImportError, match=r"pip install"):
        rllib.school_env_creator({"n_fish": 3})
    assert rllib_train.main(["--iterations", "1"]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and 'pip install "fishenv[rllib]"' in err
    # The env creator itself needs no Ray.
    assert rllib.env_creator({"id": "fishenv/SCurve-v0"}).spec.id == "fishenv/SCurve-v0"


# --- with Ray RLlib installed -------------------------------------------------------------


@pytest.fixture(scope="module")
def ray_session():
    ray = pytest.importorskip("ray")
    pytest.importorskip("ray.rllib")
    pytest.importorskip("torch")
    started = not ray.is_initialized()
    if started:
        # One CPU and no dashboard: small and quick on a shared 2-core machine.
        # address="local": a fresh instance, never a cluster `ray start` left on the machine.
        ray.init(address="local", num_cpus=1, include_dashboard=False, log_to_driver=False)
    yield ray
    if started:
        ray.shutdown()


def test_real_env_context_is_accepted(ray_session):
    from ray.rllib.env.env_context import EnvContext

    ctx = EnvContext({"id": "fishenv/SCurve-v0", "seed": 3}, worker_index=2, vector_index=1)
    env = rllib.env_creator(ctx)
    assert env.spec.id == "fishenv/SCurve-v0"


def test_school_creator_gives_a_multi_agent_env(ray_session):
    from ray.rllib.env.multi_agent_env import MultiAgentEnv

    env = rllib.school_env_creator({"n_fish": 3, "seed": 1, "speed": 0.4})
    assert isinstance(env, MultiAgentEnv)
    obs, infos = env.reset(seed=0)
    assert sorted(obs) == ["fish_0", "fish_1", "fish_2"]
    obs, rewards, terminated, truncated, infos = env.step({a: [0.2, 0.0] for a in obs})
    assert set(rewards) == {"fish_0", "fish_1", "fish_2"} and not terminated["__all__"]
    with pytest.raises(ValueError, match="formation"):
        rllib.school_env_creator({"formation": "diamond"})
    assert rllib.register_school("fishenv-school-test") == "fishenv-school-test"


def test_register_puts_the_creator_in_rays_registry(ray_session):
    from ray.tune.registry import ENV_CREATOR, _global_registry

    assert rllib.register("fishenv-test") == "fishenv-test"
    assert _global_registry.contains(ENV_CREATOR, "fishenv-test")
    creator = _global_registry.get(ENV_CREATOR, "fishenv-test")
    assert creator({"id": "fishenv/Cloverleaf-v0"}).spec.id == "fishenv/Cloverleaf-v0"
    with pytest.raises(ValueError, match="`name`"):
        rllib.register("")


def test_ppo_config_checks_its_arguments(ray_session):
    from ray.rllib.algorithms.ppo import PPOConfig

    config = rllib.ppo_config({"id": "fishenv/SCurve-v0"}, lr=1e-3, num_env_runners=0, seed=4)
    assert isinstance(config, PPOConfig)
    assert config.env == "fishenv" and config.env_config == {"id": "fishenv/SCurve-v0"}
    assert (config.lr, config.num_env_runners, config.seed) == (1e-3, 0, 4)
    assert config.enable_rl_module_and_learner  # the new API stack
    assert rllib.ppo_config().env_config == {"id": rllib.DEFAULT_ID}
    with pytest.raises(ValueError, match="unknown PPOConfig setting 'learning_rate'"):
        rllib.ppo_config(learning_rate=1e-3)
    with pytest.raises(ValueError, match="invalid override 'env'"):
        rllib.ppo_config(env="CartPole-v1")
    with pytest.raises(ValueError, match="unknown env_config key 'sped'"):
        rllib.ppo_config({"sped": 1.0})
    with pytest.raises(ValueError, match="invalid `dt`"):
        rllib.ppo_config({"dt": 0.0})


def _train(iterations: int, seed: int = 0) -> tuple[list[dict], dict, object]:
    config = rllib.ppo_config(
        {"id": "fishenv/CircleObstacles-v0"},
        train_batch_size_per_learner=256,
        minibatch_size=128,
        num_epochs=1,
        seed=seed,
    )
    algo = config.build_algo()
    try:
        results = [algo.train() for _ in range(iterations)]
        weights = {k: np.array(v) for k, v in algo.get_module().get_state().items()}
        env = algo.env_runner.env
    finally:
        algo.stop()
    return results, weights, env


def test_ppo_trains_two_iterations_in_local_mode(ray_session):
    results, weights, env = _train(2)
    assert results[-1]["num_env_steps_sampled_lifetime"] >= 512
    returns = [r["env_runners"].get("episode_return_mean") for r in results]
    # Early, nearly random actions end episodes within 256 steps on the obstacle circle.
    assert any(r is not None and np.isfinite(r) for r in returns)
    assert env.single_observation_space.shape == (29,) and env.num_envs == 1
    # The same seed trains the same policy; another seed does not.
    again, weights_again, _ = _train(2)
    assert [r["env_runners"].get("episode_return_mean") for r in again] == returns
    assert all(np.array_equal(weights[k], weights_again[k]) for k in weights)
    _, other, _ = _train(2, seed=1)
    assert any(not np.array_equal(weights[k], other[k]) for k in weights)


def test_rllib_train_cli_runs_and_writes_progress(ray_session, tmp_path, capsys):
    code = rllib_train.main(
        ["--env-id", "fishenv/CircleObstacles-v0", "--iterations", "1", "--batch", "128",
         "--minibatch", "64", "--epochs", "1", "--out", str(tmp_path)]
    )  # fmt: skip
    assert code == 0
    assert "iteration    1" in capsys.readouterr().out
    rows = json.loads((tmp_path / "progress.json").read_text())
    assert rows[0]["iteration"] == 1 and rows[0]["env_steps"] >= 128
    assert (tmp_path / "checkpoint").is_dir()
    assert rllib_train.main(["--env-config", '{"sped": 1}', "--out", str(tmp_path)]) == 1
    assert "unknown env_config key 'sped'" in capsys.readouterr().err
