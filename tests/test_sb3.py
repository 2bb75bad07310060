"""Stable-Baselines3: its env checker on every id, the SB3 VecEnv adapter (bit-equal to
DummyVecEnv over gymnasium.make and to the native vector env's episodes), a short training
run through `baselines.learning.train`, reloading, `evaluate --sb3`, bad model files, the
missing-extra message, and `import fishenv` loading none of it. Runs where SB3 is installed."""

from __future__ import annotations

import doctest
import importlib
import json
import subprocess
import sys
import warnings
import zipfile
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import fishenv

sb3 = pytest.importorskip("stable_baselines3")
env_checker = pytest.importorskip("stable_baselines3.common.env_checker")

from stable_baselines3.common.vec_env import DummyVecEnv, VecCheckNan  # noqa: E402
from stable_baselines3.common.vec_env.base_vec_env import tile_images  # noqa: E402
from tqdm import TqdmExperimentalWarning  # noqa: E402 - SB3's progress bar needs tqdm

import fishenv.sb3  # noqa: E402
from baselines import evaluate  # noqa: E402
from baselines.harness.policies import sb3_algo, sb3_policy  # noqa: E402
from baselines.learning import train  # noqa: E402
from fishenv.sb3 import FishSB3VecEnv  # noqa: E402
from fishenv.vector import FishVectorEnv  # noqa: E402


def test_import_fishenv_does_not_import_sb3_or_torch():
    # Meaningful where SB3 is installed: nothing of it may load with the core.
    code = (
        "import sys, gymnasium as gym, fishenv, fishenv.vector, fishenv.agents\n"
        "import baselines.evaluate, baselines.learning.train\n"
        "gym.make('fishenv/RandomTrack-v0').reset(seed=0)\n"
        "heavy = sorted(m for m in ('stable_baselines3', 'torch', 'tensorboard') "
        "if m in sys.modules)\n"
        "print(heavy)\n"
    )
    # From the repository root, where `baselines` lives (it is not installed).
    done = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        timeout=60,
        check=True,
        cwd=Path(__file__).resolve().parents[1],
    )
    assert done.stdout.strip() == "[]"


#: Short episodes of both kinds: lost track (0.5 m off the path, terminated) and the env's
#: own step limit (truncated), so a few hundred steps cross many episode ends.
SHORT = {"episode_steps": 60, "lose_track_distance": 0.5}


@pytest.mark.parametrize("env_id", list(fishenv.ENV_IDS))
def test_sb3_check_env_passes_without_warnings(env_id):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        env_checker.check_env(gym.make(env_id).unwrapped, warn=True)
    assert [str(w.message) for w in caught] == []


def _random_actions(rng, n):
    # Beyond the box on purpose: the env clips, on both sides alike.
    return rng.uniform(-1.3, 1.3, (n, 2)).astype(np.float32)


@pytest.mark.parametrize("env_id", ["fishenv/RandomTrack-v0", "fishenv/CircleObstacles-v0"])
def test_adapter_equals_dummy_vec_env_and_single_envs_bit_for_bit(env_id):
    n, seed = 4, 7
    ours = FishSB3VecEnv(env_id, n, **SHORT)
    theirs = DummyVecEnv([lambda: gym.make(env_id, **SHORT) for _ in range(n)])
    singles = [gym.make(env_id, **SHORT) for _ in range(n)]
    assert ours.seed(seed) == theirs.seed(seed) == [seed + i for i in range(n)]
    obs = ours.reset()
    np.testing.assert_array_equal(obs, theirs.reset())
    for i, env in enumerate(singles):
        np.testing.assert_array_equal(obs[i], env.reset(seed=seed + i)[0])
    for mine, their in zip(ours.reset_infos, theirs.reset_infos, strict=True):
        assert mine.keys() == their.keys()
        for key in their:
            np.testing.assert_array_equal(mine[key], their[key], err_msg=key)
    rng = np.random.default_rng(0)
    ends = {"terminated": 0, "truncated": 0}
    for _ in range(300):
        actions = _random_actions(rng, n)
        obs, rewards, dones, infos = ours.step(actions)
        t_obs, t_rewards, t_dones, t_infos = theirs.step(actions)
        assert obs.dtype == np.float32 and rewards.dtype == np.float64 and dones.dtype == bool
        np.testing.assert_array_equal(obs, t_obs)
        np.testing.assert_array_equal(rewards.astype(np.float32), t_rewards)
        np.testing.assert_array_equal(dones, t_dones)
        for i, env in enumerate(singles):
            s_obs, s_reward, term, trunc, s_info = env.step(actions[i])
            assert rewards[i] == s_reward  # the env's float64, not DummyVecEnv's float32
            assert dones[i] == (term or trunc)
            assert infos[i]["TimeLimit.truncated"] == t_infos[i]["TimeLimit.truncated"]
            assert infos[i]["TimeLimit.truncated"] == (trunc and not term)
            assert set(infos[i]) >= set(s_info)
            for key, value in s_info.items():
                np.testing.assert_array_equal(infos[i][key], value, err_msg=key)
            if dones[i]:
                ends["truncated" if trunc else "terminated"] += 1
                np.testing.assert_array_equal(infos[i]["terminal_observation"], s_obs)
                np.testing.assert_array_equal(
                    infos[i]["terminal_observation"], t_infos[i]["terminal_observation"]
                )
                assert infos[i]["is_success"] == (s_info["end_reason"] == "goal")
                s_obs, _ = env.reset()  # the generator continued: a new track
                assert ours.reset_infos[i] == {}  # the batch reports the ended step's info
            else:
                assert "terminal_observation" not in infos[i]
            np.testing.assert_array_equal(obs[i], s_obs)
    assert ends["terminated"] >= 3 and ends["truncated"] >= 3, ends


def _adapter_episodes(venv, policy, steps):
    """Each sub-env's finished episodes (observation arrays) through the SB3 adapter."""
    obs = venv.reset()
    current, finished = [[o] for o in obs], [[] for _ in obs]
    for _ in range(steps):
        obs, _, dones, infos = venv.step(policy(obs))
        for i, done in enumerate(dones):
            if done:  # same-step autoreset: obs[i] already starts the next episode
                finished[i].append(np.array([*current[i], infos[i]["terminal_observation"]]))
                current[i] = [obs[i]]
            else:
                current[i].append(obs[i])
    return finished


def _native_episodes(envs, policy, steps, seed):
    """The same through FishVectorEnv (next-step autoreset: the reset step ignores actions)."""
    obs, _ = envs.reset(seed=seed)
    current, finished = [[o] for o in obs], [[] for _ in obs]
    for _ in range(steps):
        obs, _, terms, truncs, info = envs.step(policy(obs))
        for i in range(len(obs)):
            if info["autoreset"][i]:
                current[i] = [obs[i]]
            else:
                current[i].append(obs[i])
                if terms[i] or truncs[i]:
                    finished[i].append(np.array(current[i]))
    return finished


def test_adapter_plays_the_native_vector_envs_episodes():
    """Same seeds, same observation-dependent policy: every sub-env plays the same episodes
    through the adapter as through the native vector env (which lags one step per reset)."""
    n, seed = 3, 40
    weights = np.random.default_rng(1).normal(0.0, 0.5, (29, 2))

    def policy(obs):
        return np.tanh(obs @ weights).astype(np.float32)

    ours = FishSB3VecEnv("fishenv/RandomTrack-v0", n, **SHORT)
    ours.seed(seed)
    mine = _adapter_episodes(ours, policy, 400)
    native = _native_episodes(FishVectorEnv(n, preset="RandomTrack", **SHORT), policy, 400, seed)
    assert sum(len(e) for e in native) >= 6
    for a, b in zip(mine, native, strict=True):
        assert len(a) >= len(b) >= 1
        for x, y in zip(a, b, strict=False):
            np.testing.assert_array_equal(x, y)


def test_vec_check_nan_accepts_the_adapter_and_catches_bad_actions():
    venv = VecCheckNan(FishSB3VecEnv("fishenv/RandomTrack-v0", 3, **SHORT), raise_exception=True)
    venv.seed(0)
    venv.reset()
    rng = np.random.default_rng(2)
    for _ in range(150):  # through episode ends: reset observations are checked too
        obs, rewards, dones, _ = venv.step(_random_actions(rng, 3))
        assert np.isfinite(obs).all() and np.isfinite(rewards).all()
    with pytest.raises(ValueError, match="nan"):
        venv.step(np.full((3, 2), np.nan, dtype=np.float32))


def test_module_doctests_run():
    result = doctest.testmod(fishenv.sb3, verbose=False, report=True, raise_on_error=False)
    assert result.failed == 0 and result.attempted >= 3


def test_adapter_bad_input_names_the_argument():
    with pytest.raises(ValueError, match="`num_envs`.*got 0"):
        FishSB3VecEnv("fishenv/SCurve-v0", 0)
    with pytest.raises(TypeError, match="`num_envs`"):
        FishSB3VecEnv("fishenv/SCurve-v0", 2.0)
    with pytest.raises(ValueError, match="`env_id`.*CartPole"):
        FishSB3VecEnv("CartPole-v1", 1)
    with pytest.raises(ValueError, match="`dt`"):
        FishSB3VecEnv("fishenv/SCurve-v0", 1, dt=-1.0)
    venv = FishSB3VecEnv("fishenv/SCurve-v0", 2)
    venv.reset()
    with pytest.raises(ValueError, match=r"`actions`.*\(2, 2\)"):
        venv.step_async(np.zeros((3, 2), dtype=np.float32))
    with pytest.raises(ValueError, match="`actions`.*bool"):
        venv.step_async(np.zeros((2, 2), dtype=bool))
    with pytest.raises(ValueError, match="`actions`.*finite"):
        venv.step(np.array([[0.5, 0.5], [np.inf, 0.0]], dtype=np.float32))
    # The rejected step moved no sub-env: the next one equals a fresh adapter's first step.
    fresh = FishSB3VecEnv("fishenv/SCurve-v0", 2)
    fresh.reset()
    actions = np.full((2, 2), 0.5, dtype=np.float32)
    np.testing.assert_array_equal(venv.step(actions)[0], fresh.step(actions)[0])
    with pytest.raises(RuntimeError, match="step_async"):
        venv.step_wait()


def test_adapter_attributes_methods_and_images():
    venv = FishSB3VecEnv("fishenv/CircleObstacles-v0", 2, render_mode="rgb_array")
    venv.reset()
    assert venv.get_attr("dt") == [0.05, 0.05]
    assert venv.get_attr("render_mode", indices=1) == ["rgb_array"]
    assert venv.get_attr("spec", indices=[0])[0].id == "fishenv/CircleObstacles-v0"
    with pytest.raises(AttributeError, match="`attr_name`.*'state'"):
        venv.get_attr("state")
    with pytest.raises(AttributeError, match="read-only.*'dt'"):
        venv.set_attr("dt", 0.1)
    with pytest.raises(IndexError, match="`indices`.*got 2"):
        venv.get_attr("dt", indices=[2])
    frames = venv.env_method("render", indices=[1])
    assert len(frames) == 1 and frames[0].shape == (480, 480, 3)
    with pytest.raises(AttributeError, match="`method_name`.*'reset'"):
        venv.env_method("reset")
    assert venv.env_is_wrapped(gym.wrappers.TimeLimit) == [False, False]
    images = venv.get_images()
    assert len(images) == 2 and images[0].shape == (480, 480, 3) and images[0].dtype == np.uint8
    np.testing.assert_array_equal(images[1], frames[0])
    np.testing.assert_array_equal(venv.render(mode="rgb_array"), tile_images(images))
    venv.close()
    with pytest.raises(ValueError, match="`render_mode`"):
        FishSB3VecEnv("fishenv/SCurve-v0", 1, render_mode="human")


def test_max_episode_steps_is_the_envs_own_limit():
    venv = FishSB3VecEnv("fishenv/SCurve-v0", 2, max_episode_steps=5)
    venv.reset()
    for step in range(1, 6):
        _, _, dones, infos = venv.step(np.zeros((2, 2), dtype=np.float32))
        assert dones.all() == (step == 5)
    assert infos[0]["end_reason"] == "time_limit" and infos[0]["TimeLimit.truncated"]
    assert infos[0]["time"] == pytest.approx(5 * 0.02)  # the ended step's info


def test_two_threads_equal_one_thread():
    """Above 64 sub-envs per thread the batch splits over the pool: same results."""
    n, rng = 130, np.random.default_rng(5)
    one = FishSB3VecEnv("fishenv/RandomTrack-v0", n, **SHORT)
    two = FishSB3VecEnv("fishenv/RandomTrack-v0", n, num_threads=2, **SHORT)
    one.seed(3), two.seed(3)
    np.testing.assert_array_equal(one.reset(), two.reset())
    ended = 0
    for _ in range(120):
        actions = _random_actions(rng, n)
        (o1, r1, d1, i1), (o2, r2, d2, i2) = one.step(actions), two.step(actions)
        np.testing.assert_array_equal(o1, o2)
        np.testing.assert_array_equal(r1, r2)
        np.testing.assert_array_equal(d1, d2)
        for i in np.flatnonzero(d1):
            np.testing.assert_array_equal(
                i1[i]["terminal_observation"], i2[i]["terminal_observation"]
            )
        ended += int(d1.sum())
    assert ended > n


# --- training, reloading, evaluation --------------------------------------------------------

TRAIN_ARGS = [
    "--num-envs", "4", "--timesteps", "2048", "--eval-freq", "1024",
    "--eval-seeds", "100", "101", "--seed", "3",
    "--hp", "n_steps=256", "--hp", "batch_size=256", "--hp", "n_epochs=2",
]  # fmt: skip


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    out = tmp_path_factory.mktemp("ppo")
    with warnings.catch_warnings():
        # SB3 silences tqdm's "rich is experimental" for its progress bar when imported;
        # pytest's `filterwarnings = error` turns it back on for each test.
        warnings.filterwarnings("ignore", category=TqdmExperimentalWarning)
        code = train.main([*TRAIN_ARGS, "--out", str(out)])
    assert code == 0
    return out


def test_short_training_writes_model_config_curve_and_logs(trained):
    config = json.loads((trained / "config.json").read_text())
    assert config["algo"] == "ppo" and config["env_id"] == "fishenv/RandomTrack-v0"
    assert config["timesteps"] >= 2048 and config["num_envs"] == 4
    assert config["hyperparameters"]["n_steps"] == 256  # the override
    assert config["hyperparameters"]["gae_lambda"] == train.HYPERPARAMETERS["ppo"]["gae_lambda"]
    assert config["training_seeds"] == [3, 6] and config["eval_seeds"] == [100, 101]
    assert config["device"] == "cpu" and " ".join(TRAIN_ARGS) in config["command"]
    versions = config["versions"]
    assert versions["fishenv"] == fishenv.__version__
    assert versions["stable_baselines3"] == sb3.__version__ and versions["torch"]
    curve = json.loads((trained / "eval.json").read_text())
    assert [row["timesteps"] for row in curve] == [0, 1024, 2048]
    assert curve[-1] == config["final_eval"]
    for row in curve:
        assert 0.0 <= row["success_rate"] <= 1.0 and row["mean_length"] >= 1
        assert np.isfinite(row["mean_return"]) and row["rms_tracking_m"] >= 0.0
    assert (trained / "eval.csv").read_text().splitlines()[0].startswith("timesteps,wall_s,")
    assert list((trained / "tb").rglob("events.out.tfevents.*"))
    assert zipfile.is_zipfile(trained / "model.zip")


def test_ppo_default_env_kwargs_are_recorded_and_can_be_overridden(trained, tmp_path):
    config = json.loads((trained / "config.json").read_text())
    defaults = train.ENV_KWARGS["ppo"]
    assert config["env_kwargs"] == defaults and config["env_kwargs_given"] == {}
    # Reward-only keywords, and the training tracks' obstacle count: the held-out curve keeps
    # the env's own tracks, the ones `evaluate --sb3` draws.
    reward = {"collision_penalty", "lost_track_penalty", "goal_bonus", "obstacle_gain"}
    reward |= {"obstacle_zeta"} | {k for k in fishenv.config_keys() if k.startswith("reward_")}
    assert set(defaults) <= reward | set(train.TRACK_DISTRIBUTION)
    assert config["eval_env_kwargs"] == {
        k: v for k, v in defaults.items() if k not in train.TRACK_DISTRIBUTION
    }
    out = tmp_path / "override"
    given = {"collision_penalty": 10.0, "obstacle_count": [0, 2]}
    args = [
        "--num-envs", "2", "--timesteps", "64", "--eval-freq", "64", "--eval-seeds", "100",
        "--hp", "n_steps=32", "--hp", "batch_size=64", "--hp", "n_epochs=1",
        "--env-kwargs", json.dumps(given), "--out", str(out), "--no-progress",
    ]  # fmt: skip
    assert train.main(args) == 0
    config = json.loads((out / "config.json").read_text())
    assert config["env_kwargs"] == config["eval_env_kwargs"] == {**defaults, **given}
    assert config["env_kwargs_given"] == given
    sac = train.parse_args(["--algo", "sac"])
    assert sac.env_kwargs == sac.eval_env_kwargs == train.ENV_KWARGS["sac"] == {}


def test_reloaded_model_acts_identically(trained):
    """The final held-out evaluation ran with the in-memory model at the end of training;
    the reloaded model replays it bit for bit (every deterministic action the same)."""
    config = json.loads((trained / "config.json").read_text())
    model = sb3.PPO.load(trained / "model.zip", device="cpu")
    env_kwargs = config["eval_env_kwargs"]  # the curve's returns are in the training's rewards
    again = train.evaluate_held_out(model, config["env_id"], env_kwargs, config["eval_seeds"])
    final = {k: v for k, v in config["final_eval"].items() if k not in ("timesteps", "wall_s")}
    assert again == final
    obs = FishSB3VecEnv(config["env_id"], 8).reset()
    first = model.predict(obs, deterministic=True)[0]
    second = sb3.PPO.load(trained / "model.zip", device="cpu").predict(obs, deterministic=True)
    np.testing.assert_array_equal(first, second[0])


def test_evaluate_sb3_runs_the_trained_model(trained, tmp_path):
    out = tmp_path / "eval"
    code = evaluate.main(
        ["--agents", "pp", "--sb3", str(trained / "model.zip"), "--scenarios", "scurve",
         "fishenv/RandomTrack-v0", "--seeds", "100", "--out", str(out), "--no-plots"]
    )  # fmt: skip
    report = json.loads((out / "metrics.json").read_text())
    assert code == 0, report["errors"]
    name = trained.name  # model.zip is named after its folder
    for label in ("scurve", "RandomTrack-v0"):
        agents = report["scenarios"][label]["agents"]
        assert set(agents) == {"pp", name}
        assert agents[name]["aggregate"]["steps"] >= 1


def test_training_bad_arguments_name_the_argument(tmp_path, capsys):
    with pytest.raises(SystemExit):
        train.main(["--eval-seeds", "0", "1", "--out", str(tmp_path)])
    assert "--eval-seeds must be held out" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        train.main(["--num-envs", "0"])
    assert "--num-envs must be >= 1" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        train.main(["--algo", "dqn"])
    assert "--algo" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        train.main(["--env-kwargs", "[1]"])
    assert "--env-kwargs: must be a JSON object" in capsys.readouterr().err
    assert train.main(["--hp", "n_stepz=3", "--out", str(tmp_path), "--no-progress"]) == 2
    assert "invalid --hp 'n_stepz'" in capsys.readouterr().err
    code = train.main(["--env-kwargs", '{"dt": -1}', "--out", str(tmp_path), "--no-progress"])
    assert code == 2 and "--env-kwargs: invalid `dt`" in capsys.readouterr().err
    code = train.main(["--hp", "n_steps=-4", "--out", str(tmp_path / "x"), "--no-progress"])
    assert code == 2 and "--hp" in capsys.readouterr().err
    assert not (tmp_path / "x").exists()  # nothing written for a run that could not start


# --- incompatible model files ---------------------------------------------------------------


class _ThreeActions(gym.Env):
    """fishenv's observation space with a third action: an incompatible model."""

    def __init__(self):
        fish = gym.make("fishenv/SCurve-v0")
        self.observation_space = fish.observation_space
        self.action_space = gym.spaces.Box(-1.0, 1.0, (3,), np.float32)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        return np.zeros(29, np.float32), {}

    def step(self, action):
        return np.zeros(29, np.float32), 0.0, True, False, {}


def _sb3_error(path) -> str:
    with pytest.raises(ValueError) as caught:
        sb3_policy(str(path))
    return str(caught.value)


def test_incompatible_model_files_are_named(tmp_path, trained):
    text = tmp_path / "notes.zip"
    text.write_text("not a zip")
    assert "not a Stable-Baselines3 model file" in _sb3_error(text)
    other = tmp_path / "other.zip"
    with zipfile.ZipFile(other, "w") as archive:
        archive.writestr("readme.txt", "hello")
    assert "not a Stable-Baselines3 model file" in _sb3_error(other)
    assert "no such file" in _sb3_error(tmp_path / "missing.zip")

    pendulum = tmp_path / "pendulum.zip"
    sb3.PPO("MlpPolicy", gym.make("Pendulum-v1"), n_steps=64, batch_size=64).save(pendulum)
    message = _sb3_error(pendulum)
    assert "observation space" in message and "(3,)" in message and "(29,)" in message

    three = tmp_path / "three.zip"
    sb3.PPO("MlpPolicy", _ThreeActions(), n_steps=64, batch_size=64).save(three)
    message = _sb3_error(three)
    assert "action space" in message and "(3,)" in message and "(2,)" in message

    # A config.json beside the file that names another algorithm than the file holds.
    folder = tmp_path / "mismatch"
    folder.mkdir()
    (folder / "model.zip").write_bytes((trained / "model.zip").read_bytes())
    (folder / "config.json").write_text(json.dumps({"algo": "sac"}))
    message = _sb3_error(folder / "model.zip")
    assert "says algo 'sac'" in message and "ppo" in message
    (folder / "config.json").write_text(json.dumps({"algo": "dqn"}))
    assert "says algo 'dqn'" in _sb3_error(folder / "model.zip")
    (folder / "config.json").write_text("{")
    assert "no readable 'algo'" in _sb3_error(folder / "model.zip")

    # Without config.json the policy class decides: a SAC file loads as SAC.
    sac = tmp_path / "sac.zip"
    sb3.SAC("MlpPolicy", gym.make("fishenv/SCurve-v0"), buffer_size=100).save(sac)
    assert sb3_algo(sac)[0] == "sac"
    assert sb3_policy(str(sac)).name == "sac"
    assert sb3_algo(trained / "model.zip")[0] == "ppo"


# --- the missing extra ----------------------------------------------------------------------


def test_missing_sb3_says_what_to_install_in_one_line(monkeypatch, tmp_path, capsys):
    for name in [m for m in sys.modules if m.split(".")[0] == "stable_baselines3"]:
        monkeypatch.setitem(sys.modules, name, None)  # importing it now raises ImportError
    monkeypatch.delitem(sys.modules, "fishenv.sb3", raising=False)
    with pytest.raises(ImportError) as caught:
        importlib.import_module("fishenv.sb3")
    message = str(caught.value)
    assert message.count("\n") == 0 and 'pip install "fishenv[sb3]"' in message
    assert train.main(["--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "stable_baselines3" in err
    assert 'pip install "fishenv[sb3]"' in err
    assert not (tmp_path / "model.zip").exists()
    assert "stable_baselines3" in train.missing_dependencies(progress=False)
    with pytest.raises(ValueError, match=r'pip install "fishenv\[sb3\]"'):
        sb3_policy("model.zip")


@pytest.mark.parametrize("bad", [np.inf, -np.inf, np.nan])
def test_adapter_rejects_non_finite_wide_float_actions(bad):
    venv = FishSB3VecEnv("fishenv/SCurve-v0", 2)
    venv.reset()
    with pytest.raises(ValueError, match="`actions`.*finite"):
        venv.step(np.array([[0.5, 0.5], [bad, 0.0]], dtype=np.float64))
