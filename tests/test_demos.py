"""Expert demonstrations (baselines.learning.demos) and behaviour cloning on them
(baselines.learning.bc): the recording and loading tests run where the minari extra is
installed, the BC ones where torch is too; the missing-dependency messages are tested
everywhere."""

from __future__ import annotations

import json
import sys

import gymnasium as gym
import numpy as np
import pytest

from baselines import evaluate
from baselines.learning import bc, demos

# Short episodes: the env's own step limit (a keyword, so it is part of the recorded spec).
ENV_KWARGS = {"episode_steps": 40}
DATASET = "fishenv/RandomTrack/nmpc-test-v0"


@pytest.fixture
def minari(tmp_path, monkeypatch):
    module = pytest.importorskip("minari")
    pytest.importorskip("jax")  # minari[create]: DataCollector
    pytest.importorskip("h5py")  # minari[hdf5]: the default storage
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path / "datasets"))
    return module


@pytest.fixture
def recorded(minari):
    demos.record(DATASET, agent="nmpc", seeds=[3, 4], env_kwargs=ENV_KWARGS)
    return minari.load_dataset(DATASET)


def _arrays(episode) -> dict[str, np.ndarray]:
    out = {
        "observations": episode.observations,
        "actions": episode.actions,
        "rewards": episode.rewards,
        "terminations": episode.terminations,
        "truncations": episode.truncations,
    }
    out.update({f"info.{k}": v for k, v in episode.infos.items()})
    return out


def test_two_episodes_are_recorded_under_minari_datasets_path(recorded, tmp_path):
    assert recorded.total_episodes == 2 and recorded.total_steps == 80
    assert (tmp_path / "datasets" / "fishenv" / "RandomTrack" / "nmpc-test-v0").is_dir()
    episodes = list(recorded.iterate_episodes())
    assert [e.id for e in episodes] == [0, 1]
    for episode in episodes:
        assert episode.observations.shape == (41, 29) and episode.actions.shape == (40, 2)
        assert episode.actions.dtype == np.float32 and np.all(np.abs(episode.actions) <= 1)
        assert episode.truncations[-1] and not episode.terminations.any()
    metadata = recorded.storage.metadata
    assert metadata["algorithm_name"] == "fishenv.agents.NMPC"
    assert metadata["author"] == {"fishenv baselines.learning.demos"}
    assert "baselines/learning/demos.py" in metadata["code_permalink"]
    assert '"seeds": [3, 4]' in metadata["description"]
    assert metadata["ref_max_score"] > metadata["ref_min_score"]


def test_recover_environment_gives_the_same_env(recorded):
    env = recorded.recover_environment()
    assert env.spec.id == "fishenv/RandomTrack-v0"
    assert env.spec.kwargs == {"preset": "RandomTrack", **ENV_KWARGS}
    assert env.spec == gym.make("fishenv/RandomTrack-v0", **ENV_KWARGS).spec
    assert recorded.recover_environment(eval_env=True).spec == env.spec
    # Replaying the recorded actions from the recorded seed gives the recorded observations.
    episode = next(recorded.iterate_episodes([1]))
    obs, _ = env.reset(seed=4)
    replayed = [obs]
    for action in episode.actions:
        replayed.append(env.step(action)[0])
    np.testing.assert_array_equal(np.array(replayed), episode.observations)


def test_step_infos_hold_the_solver_status(recorded):
    infos = next(recorded.iterate_episodes()).infos
    status = [demos.as_text(s) for s in infos["solver_status"]]
    # Index 0 is the reset info (a fresh agent's values); index t + 1 describes action t.
    assert status[0] == "not_run"
    assert set(status[1:]) <= {"solved", "partial", "fallback_shifted_plan", "fallback_safe_action"}
    assert "solved" in status
    assert infos["solver_sqp_iterations"][0] == 0 and np.all(
        infos["solver_sqp_iterations"][1:] >= 1
    )
    assert np.all(infos["solver_qp_iterations"][1:] >= 1)
    assert infos["solver_fallback"].dtype == bool and infos["solver_max_slack"].dtype == np.float64
    assert "solver_solve_time" not in infos  # wall-clock: left out, the dataset is reproducible
    assert "tracking_error" in infos and len(infos["tracking_error"]) == 41  # the env's own info


def test_recordings_with_the_same_seeds_are_equal(minari):
    demos.record("fishenv/RandomTrack/a-v0", agent="nmpc", seeds=[5, 6], env_kwargs=ENV_KWARGS)
    demos.record("fishenv/RandomTrack/b-v0", agent="nmpc", seeds=[5, 6], env_kwargs=ENV_KWARGS)
    demos.record("fishenv/RandomTrack/c-v0", agent="nmpc", seeds=[5, 7], env_kwargs=ENV_KWARGS)
    a, b, c = (minari.load_dataset(f"fishenv/RandomTrack/{n}-v0") for n in "abc")
    for ep_a, ep_b in zip(a.iterate_episodes(), b.iterate_episodes(), strict=True):
        arrays_a, arrays_b = _arrays(ep_a), _arrays(ep_b)
        assert arrays_a.keys() == arrays_b.keys()
        for key in arrays_a:
            assert np.array_equal(arrays_a[key], arrays_b[key]), key
    # A different seed is a different track: the check above can tell episodes apart.
    last_a, last_c = list(a.iterate_episodes())[1], list(c.iterate_episodes())[1]
    assert not np.array_equal(last_a.observations, last_c.observations)


def test_other_agents_and_policies_record_too(minari, tmp_path, monkeypatch):
    demos.record("fishenv/SCurve/pp-test-v0", agent="pp", env_id="fishenv/SCurve-v0",
                 seeds=[0], env_kwargs=ENV_KWARGS)  # fmt: skip
    infos = next(minari.load_dataset("fishenv/SCurve/pp-test-v0").iterate_episodes()).infos
    assert infos["solver_lookahead_point"].shape == (41, 2)
    assert demos.as_text(infos["solver_status"][1]) == "ok"
    (tmp_path / "straight.py").write_text(
        "import numpy as np\ndef act(obs):\n    return np.array([0.3, 0.0])\n"
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    demos.record("fishenv/SCurve/straight-v0", agent="straight:act", env_id="fishenv/SCurve-v0",
                 seeds=[0], env_kwargs=ENV_KWARGS)  # fmt: skip
    episode = next(minari.load_dataset("fishenv/SCurve/straight-v0").iterate_episodes())
    assert np.all(episode.actions == np.float32([0.3, 0.0]))
    assert not any(k.startswith("solver_") for k in episode.infos)


def test_cli_records_and_refuses_to_overwrite(minari, tmp_path, capsys):
    out = tmp_path / "elsewhere"
    args = ["--agent", "nmpc", "--episodes", "2", "--seeds", "10", "--env-kwargs",
            json.dumps(ENV_KWARGS), "--dataset-id", "fishenv/RandomTrack/cli-v0",
            "--out", str(out)]  # fmt: skip
    assert demos.main(args) == 0
    assert "2 episodes, 80 steps" in capsys.readouterr().out
    assert (out / "fishenv" / "RandomTrack" / "cli-v0").is_dir()
    assert demos.main(args) == 1  # exists: refused (the message: the next test)
    assert demos.main([*args, "--overwrite"]) == 0
    capsys.readouterr()
    assert demos.main([*args[:-2], "--agent", "mpc", "--out", str(out)]) == 1
    assert "unknown --agent 'mpc'; use one of nmpc, pp, dwa" in capsys.readouterr().err
    assert demos.main(["--env-id", "CartPole-v1", "--out", str(out)]) == 1
    assert "unknown --env-id 'CartPole-v1'" in capsys.readouterr().err


def test_a_failing_expert_stops_the_recording_cleanly(minari, tmp_path, monkeypatch):
    (tmp_path / "bad.py").write_text(
        "import numpy as np\nn = [0]\ndef act(obs):\n    n[0] += 1\n"
        "    return np.array([0.1, np.nan if n[0] > 5 else 0.0])\n"
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    with pytest.raises(ValueError, match="--agent bad:act: returned .* not 2 finite numbers"):
        demos.record("fishenv/SCurve/bad-v0", agent="bad:act", env_id="fishenv/SCurve-v0")
    assert "fishenv/SCurve/bad-v0" not in minari.list_local_datasets()
    # The collector's temporary folders are gone (no "Implicitly cleaning up" either).
    assert not list((tmp_path / "datasets").glob("tmp*"))


def test_cli_refusal_names_the_dataset(minari, tmp_path, capsys):
    args = ["--seeds", "1", "--env-kwargs", json.dumps(ENV_KWARGS), "--out", str(tmp_path)]
    assert demos.main(args) == 0
    capsys.readouterr()
    assert demos.main(args) == 1
    err = capsys.readouterr().err
    assert "dataset 'fishenv/RandomTrack/nmpc-v0' exists" in err and "--overwrite" in err


def test_episode_seeds():
    assert demos.episode_seeds([5], 3) == [5, 6, 7]
    assert demos.episode_seeds([5], None) == [5]
    assert demos.episode_seeds([9, 2], None) == [9, 2]
    with pytest.raises(ValueError, match="--episodes 3 does not match the 2 seeds"):
        demos.episode_seeds([9, 2], 3)
    with pytest.raises(ValueError, match="--episodes must be >= 1"):
        demos.episode_seeds([0], 0)
    with pytest.raises(ValueError, match="invalid `seed`"):
        demos.episode_seeds([-1], None)


def test_missing_minari_gives_one_line_saying_what_to_install(monkeypatch, capsys, tmp_path):
    monkeypatch.setitem(sys.modules, "minari", None)  # import minari -> ImportError
    with pytest.raises(
        ImportError, match=r'^baselines.learning.demos needs Minari: pip install "fishenv'
    ):
        demos.require_minari()
    assert demos.main(["--seeds", "0", "--out", str(tmp_path)]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and 'pip install "fishenv[minari]"' in err
    assert bc.main(["--out", str(tmp_path)]) == 1
    assert 'pip install "fishenv[bc]"' in capsys.readouterr().err


def test_missing_torch_gives_one_line_saying_what_to_install(monkeypatch, capsys, tmp_path):
    monkeypatch.setitem(sys.modules, "torch", None)
    with pytest.raises(
        ImportError, match=r"^baselines.learning.bc needs torch and Minari: pip install"
    ):
        bc.load_policy(tmp_path / "bc_policy.pt")
    assert bc.main(["--out", str(tmp_path)]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and 'pip install "fishenv[bc]"' in err


# --- behaviour cloning --------------------------------------------------------------------


@pytest.mark.slow  # the BC command's training run (torch); bc.train's own test stays fast
def test_bc_trains_and_its_policy_acts_in_the_box(recorded, tmp_path, monkeypatch, capsys):
    torch = pytest.importorskip("torch")
    obs, act = bc.load_transitions(recorded)
    assert obs.shape == (80, 29) and act.shape == (80, 2)
    out = tmp_path / "bc"
    code = bc.main(["--dataset-id", DATASET, "--out", str(out), "--epochs", "1"])
    assert code == 0 and "trained on 80 transitions" in capsys.readouterr().out
    info = json.loads((out / "bc_policy.json").read_text())
    assert info["transitions"] == 80 and len(info["loss_per_epoch"]) == 1
    policy = bc.load_policy(out / "bc_policy.pt")
    env = gym.make("fishenv/CircleObstacles-v0")
    o, _ = env.reset(seed=0)
    for _ in range(20):
        action = policy(o)
        assert action.shape == (2,) and action.dtype == np.float32
        assert np.all(np.isfinite(action)) and np.all(np.abs(action) <= 1)
        o, *_ = env.step(action)
    # The NumPy forward pass is the torch model's.
    checkpoint = torch.load(out / "bc_policy.pt", weights_only=True)
    model = bc.build_mlp(torch, 29, checkpoint["hidden"])
    model.load_state_dict(checkpoint["state_dict"])
    x = (torch.from_numpy(o) - checkpoint["obs_mean"]) / checkpoint["obs_std"]
    np.testing.assert_allclose(policy(o), model(x).detach().numpy(), atol=1e-5)
    # The harness entry point reads the weights path from the environment.
    monkeypatch.setenv(bc.MODEL_ENV_VAR, str(out / "bc_policy.pt"))
    np.testing.assert_array_equal(bc.policy(o), policy(o))


def test_bc_training_is_deterministic_and_learns(recorded):
    pytest.importorskip("torch")
    obs, act = bc.load_transitions(recorded)
    first, losses = bc.train(obs, act, epochs=40, seed=1)
    second, _ = bc.train(obs, act, epochs=40, seed=1)
    for key, value in first["state_dict"].items():
        assert np.array_equal(value.numpy(), second["state_dict"][key].numpy()), key
    assert losses[-1] < 0.5 * losses[0]
    with pytest.raises(ValueError, match="invalid `epochs`"):
        bc.train(obs, act, epochs=0)


def test_the_harness_evaluates_the_bc_policy(recorded, tmp_path, monkeypatch):
    pytest.importorskip("torch")
    out = tmp_path / "bc"
    assert bc.main(["--dataset-id", DATASET, "--out", str(out), "--epochs", "1"]) == 0
    monkeypatch.setenv(bc.MODEL_ENV_VAR, str(out / "bc_policy.pt"))
    code = evaluate.main(
        ["--agents", "--policy", "baselines.learning.bc:policy", "--scenarios", "circle",
         "--out", str(tmp_path / "eval"), "--no-plots"]
    )  # fmt: skip
    assert code == 0
    report = json.loads((tmp_path / "eval" / "metrics.json").read_text())
    assert report["scenarios"]["circle"]["agents"]["policy"]["aggregate"]["steps"] > 0


def test_bc_policy_without_weights_names_the_variable(tmp_path, monkeypatch):
    pytest.importorskip("torch")
    monkeypatch.setenv(bc.MODEL_ENV_VAR, str(tmp_path / "none.pt"))
    with pytest.raises(FileNotFoundError, match="FISHENV_BC_MODEL"):
        bc.policy(np.zeros(29, dtype=np.float32))
