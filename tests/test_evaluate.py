"""The evaluation harness: the paper's orderings, JSON and figures, bad input, and the same
numbers from a Rust episode and from the same agent stepped through gymnasium.make."""

from __future__ import annotations

import json
import math

import gymnasium as gym
import numpy as np
import pytest

from baselines import evaluate
from baselines.harness.episodes import record_policy_episode
from baselines.harness.metrics import episode_metrics
from fishenv.agents import DWA, NMPC, PurePursuit


@pytest.fixture(scope="module")
def default_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("results")
    code = evaluate.main(["--out", str(out), "--no-plots"])
    return code, json.loads((out / "metrics.json").read_text())


def _agg(report, scenario, agent):
    return report["scenarios"][scenario]["agents"][agent]["aggregate"]


def test_default_evaluation_succeeds_and_records_its_context(default_run):
    code, report = default_run
    assert code == 0 and report["errors"] == []
    assert set(report["scenarios"]) == {"scurve", "cloverleaf", "circle"}
    assert report["seeds"] == [0] and report["fishenv_version"]
    assert report["suite"] == "paper"
    for entry in report["scenarios"].values():
        assert set(entry["agents"]) == {"nmpc", "pp", "dwa", "mlp"}
        assert entry["config"]["dt"] in (0.02, 0.05)
        assert "case" not in entry and entry["kwargs"] == {}
        for agent in entry["agents"].values():
            # Calm water, no speed limit: the speeds are the agents' own.
            a = agent["aggregate"]
            assert a["max_current_mps"] == 0.0 and 0.5 < a["peak_speed_mps"] < 3.0
            assert a["min_surge_mps"] <= a["peak_speed_mps"]
    assert report["elapsed_s"] < 30


def test_the_papers_orderings_hold(default_run):
    _, report = default_run
    for scenario in ("scurve", "cloverleaf"):
        nmpc, pp = _agg(report, scenario, "nmpc"), _agg(report, scenario, "pp")
        assert nmpc["max_cross_track_m"] < pp["max_cross_track_m"]
        assert nmpc["rms_cross_track_m"] < pp["rms_cross_track_m"]
        assert nmpc["max_tracking_m"] < pp["max_tracking_m"]
    nmpc, dwa, pp = (_agg(report, "circle", a) for a in ("nmpc", "dwa", "pp"))
    assert nmpc["collisions"] == dwa["collisions"] == 0
    assert nmpc["success_rate"] == dwa["success_rate"] == 1.0
    assert nmpc["max_deviation_m"] < dwa["max_deviation_m"]
    assert all(0.3 <= d <= 0.4 for d in nmpc["min_obstacle_distance_m"])
    assert all(d >= 0.3 for d in dwa["min_obstacle_distance_m"])
    # PP has no obstacle handling: reported as it is.
    assert pp["collisions"] == 1 and pp["success_rate"] == 0.0
    assert min(pp["min_obstacle_distance_m"]) < 0.2


def test_rust_and_python_paths_give_the_same_numbers():
    for cls, env_id in [
        (NMPC, "fishenv/CircleObstacles-v0"),
        (PurePursuit, "fishenv/SCurve-v0"),
        (DWA, "fishenv/CircleObstacles-v0"),
    ]:
        rust = cls().run_episode(gym.make(env_id), seed=0)
        agent = cls()
        env = gym.make(env_id)
        env.reset(seed=0)
        agent.reset(env)
        python = record_policy_episode(env, lambda _obs, e, agent=agent: agent.act(e), seed=0)
        for key in ("states", "actions", "rewards", "cross_track_error", "obstacle_distances"):
            np.testing.assert_array_equal(rust[key], python[key], err_msg=f"{cls.__name__} {key}")
        core = env.unwrapped.core
        a, b = (
            episode_metrics(r, core.obstacles(), core.max_acceleration, core.dt)
            for r in (rust, python)
        )
        for key in ("max_cross_track_m", "rms_tracking_m", "min_obstacle_distance_m", "steps"):
            assert a[key] == b[key]
        assert a["end_reason"] == b["end_reason"] == "goal"


def test_unknown_names_fail_loudly_but_the_rest_is_written(tmp_path, capsys):
    code = evaluate.main(
        [
            "--agents",
            "pp",
            "mpc",
            "--scenarios",
            "scurve",
            "nowhere",
            "--out",
            str(tmp_path),
            "--no-plots",
        ]
    )
    assert code == 1
    err = capsys.readouterr().err
    assert "unknown agent 'mpc'" in err and "nmpc, pp, dwa" in err
    assert "unknown scenario 'nowhere'" in err
    report = json.loads((tmp_path / "metrics.json").read_text())
    assert set(report["scenarios"]["scurve"]["agents"]) == {"pp"}
    assert len(report["errors"]) == 2


def test_scenario_files(tmp_path):
    good = tmp_path / "zigzag.json"
    good.write_text(
        json.dumps(
            {
                "waypoints": [[0, 0], [3, 1], [6, -1], [9, 0]],
                "speed": 0.4,
                "obstacles": [[4.5, 0.0, 0.15]],
            }
        )
    )
    bad_json = tmp_path / "broken.json"
    bad_json.write_text("{not json")
    bad_key = tmp_path / "typo.json"
    bad_key.write_text(json.dumps({"waypoint": [[0, 0], [1, 1]]}))
    out = tmp_path / "out"
    code = evaluate.main(
        [
            "--agents",
            "nmpc",
            "--scenarios",
            str(good),
            str(bad_json),
            str(bad_key),
            "--out",
            str(out),
            "--no-plots",
        ]
    )
    assert code == 1
    report = json.loads((out / "metrics.json").read_text())
    errors = " ".join(report["errors"])
    assert "broken.json" in errors and "typo.json" in errors and "`waypoint`" in errors
    entry = report["scenarios"]["zigzag"]
    assert entry["config"]["speed"] == 0.4
    assert entry["agents"]["nmpc"]["aggregate"]["collisions"] == 0


def test_policies_go_through_the_same_env_and_metrics(tmp_path, monkeypatch):
    (tmp_path / "my_policies.py").write_text(
        "import numpy as np\n"
        "def forward(obs):\n    return np.array([0.1, 0.0], dtype=np.float32)\n"
        "def wrong_shape(obs):\n    return np.zeros(3, dtype=np.float32)\n"
        "def nan(obs):\n    return np.array([np.nan, 0.0], dtype=np.float32)\n"
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    out = tmp_path / "out"
    code = evaluate.main(
        [
            "--agents", "pp",
            "--policy", "my_policies:forward",
            "--policy", "my_policies:wrong_shape",
            "--policy", "my_policies:nan",
            "--policy", "no_such_module:f",
            "--scenarios", "scurve",
            "--out", str(out),
            "--no-plots",
        ]
    )  # fmt: skip
    assert code == 1
    report = json.loads((out / "metrics.json").read_text())
    agents = report["scenarios"]["scurve"]["agents"]
    assert set(agents) == {"pp", "forward"}
    forward = agents["forward"]["aggregate"]
    assert forward["success_rate"] == 0.0 and forward["steps"] > 10
    errors = " ".join(report["errors"])
    assert "wrong_shape" in errors and "shape (2,)" in errors
    assert "nan on scurve" in errors and "finite" in errors
    assert "no_such_module" in errors


def test_sb3_without_the_extra_says_what_to_install(tmp_path, capsys):
    try:
        import stable_baselines3  # noqa: F401
    except ImportError:
        code = evaluate.main(
            ["--agents", "--sb3", "model.zip", "--out", str(tmp_path), "--no-plots"]
        )
        assert code == 1
        assert "pip install" in capsys.readouterr().err
    else:  # pragma: no cover - with the extra installed the missing file is named instead
        code = evaluate.main(
            ["--agents", "--sb3", "missing.zip", "--out", str(tmp_path), "--no-plots"]
        )
        assert code == 1


def test_figures_are_written(tmp_path):
    pytest.importorskip("matplotlib")
    code = evaluate.main(["--agents", "pp", "dwa", "--scenarios", "circle", "--out", str(tmp_path)])
    assert code == 0
    names = {p.name for p in tmp_path.glob("*.png")}
    assert names == {
        "circle_trajectories.png",
        "circle_tracking_error.png",
        "circle_heading.png",
        "circle_obstacle_distance.png",
    }
    assert all((tmp_path / n).stat().st_size > 10_000 for n in names)


def test_metrics_of_a_known_record():
    record = {
        "cross_track_error": np.array([0.1, -0.3, 0.2]),
        # [u, v, psi, X, Y] of the 4 states around the 3 steps.
        "states": np.array(
            [[0.5, 0.0, 0, 0, 0], [1.0, 0.5, 0, 0, 0], [-0.2, 0.1, 0, 0, 0], [0.3, -0.4, 0, 0, 0]]
        ),
        "current_x": np.array([0.0, 0.3, 0.0]),
        "current_y": np.array([0.0, 0.4, -0.1]),
        "tracking_error": np.array([0.2, 0.4, 0.0]),
        "obstacle_distances": np.array([[1.0, 2.0], [0.5, 3.0], [0.8, 0.9], [2.0, 2.0]]),
        "actions": np.array([[1.0, 0.0], [0.0, -0.5], [0.0, 0.0]]),
        "act_times": np.array([1e-6, 2e-6, 3e-6]),
        "safety_violation": np.array([False, True, False]),
        "fallbacks": np.zeros(3, dtype=bool),
        "end_reason": "goal",
        "steps": 3,
    }
    m = episode_metrics(record, np.array([[0, 0, 0.25], [1, 1, 0.3]]), a_max=2.0, dt=0.1)
    assert m["max_cross_track_m"] == 0.3
    assert m["rms_cross_track_m"] == pytest.approx(math.sqrt((0.01 + 0.09 + 0.04) / 3))
    assert m["min_obstacle_distance_m"] == [0.5, 0.9]
    assert m["min_obstacle_distance_radii"] == pytest.approx([2.0, 3.0])
    assert m["control_effort"] == pytest.approx((4.0 + 1.0) * 0.1)
    assert m["step_time_median_us"] == pytest.approx(2.0)
    assert m["safety_violations"] == 1 and m["success"]
    assert m["peak_speed_mps"] == pytest.approx(math.sqrt(1.25))
    assert m["min_surge_mps"] == -0.2
    assert m["max_current_mps"] == pytest.approx(0.5)


def test_harness_failure_modes(tmp_path, capsys, monkeypatch):
    with pytest.raises(SystemExit) as exc:
        evaluate.main(["--seeds", "-1", "--out", str(tmp_path)])
    assert exc.value.code == 2 and "seeds must be in" in capsys.readouterr().err
    assert evaluate.main(["--agents", "--out", str(tmp_path), "--no-plots"]) == 1
    assert "nothing to evaluate" in capsys.readouterr().err
    (tmp_path / "exploding.py").write_text("raise RuntimeError('boom')\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    out = tmp_path / "out"
    code = evaluate.main(
        [
            "--agents",
            "pp",
            "--policy",
            "exploding:f",
            "--scenarios",
            "scurve",
            "--out",
            str(out),
            "--no-plots",
        ]
    )
    assert code == 1
    report = json.loads((out / "metrics.json").read_text())
    assert "RuntimeError: boom" in " ".join(report["errors"])
    assert "pp" in report["scenarios"]["scurve"]["agents"]
