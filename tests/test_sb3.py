"""Stable-Baselines3 beyond its contract (test_conformance_sb3.py: the checker, the VecEnv
adapter, SB3's wrappers and vector envs): a short training run through
`baselines.learning.train`, reloading, `evaluate --sb3`, bad model files, the missing-extra
message, the CleanRL-style PPO example, and `import fishenv` loading none of it. Runs where
SB3 is installed."""

from __future__ import annotations

import importlib
import json
import re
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

from tqdm import TqdmExperimentalWarning  # noqa: E402 - SB3's progress bar needs tqdm

import fishenv.sb3  # noqa: E402
from baselines import evaluate  # noqa: E402
from baselines.harness.policies import sb3_algo, sb3_policy  # noqa: E402
from baselines.learning import train  # noqa: E402
from fishenv.sb3 import FishSB3VecEnv  # noqa: E402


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


# --- the CleanRL-style PPO example ------------------------------------------------------------


@pytest.mark.slow  # a training run in a fresh interpreter (torch, 2,048 steps)
def test_ppo_example_runs_and_logs_episodic_returns():
    pytest.importorskip("torch")
    done = subprocess.run(
        [
            sys.executable,
            "examples/ppo_cleanrl.py",
            *"--total-timesteps 2048 --seed 1".split(),
            "--update-epochs",
            "2",
        ],  # fmt: skip
        capture_output=True,
        text=True,
        timeout=120,
        cwd=Path(__file__).resolve().parents[1],
    )
    assert done.returncode == 0, done.stderr[-2000:]
    returns = re.findall(r"episodic_return=(-?[0-9.]+(?:e[-+]?\d+)?)", done.stdout)
    assert returns, done.stdout[-2000:]
    assert all(np.isfinite(float(r)) for r in returns)
    # One rollout: every episode that ended before its last step masked one autoreset step.
    masked = int(re.search(r"masked_steps=(\d+)", done.stdout).group(1))
    assert 0 < masked <= len(returns)
