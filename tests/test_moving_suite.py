"""The moving-obstacles suite (`--suite moving`): its cases with unique labels and their
keywords, the encounters timed on the reference, the tables and figures, its arguments, and
the issue's acceptance criterion: on the head-on and crossing encounters NMPC that predicts
the obstacles has strictly fewer collisions + unsafe episodes than NMPC that assumes them at
rest (DWA beside them).

Kept small: seeds 0-2, four agents (PP, which ignores obstacles, only where it shows the
encounters are on the path)."""

from __future__ import annotations

import json

import gymnasium as gym
import numpy as np
import pytest
from _harness import coasting_policy, read_metrics

import fishenv
from baselines import evaluate
from baselines.harness import suites
from baselines.harness.contestants import AGENT_NAMES
from baselines.harness.suites import SUITES

SEEDS = ["0", "1", "2"]
AGENTS = ["nmpc", "nmpc-static", "dwa", "dwa-static", "pp"]


@pytest.fixture(scope="module")
def suite_run(tmp_path_factory):
    """The whole suite, figures too, as the CLI runs it (about 10 s here)."""
    pytest.importorskip("matplotlib")
    out = tmp_path_factory.mktemp("moving")
    code = evaluate.main(
        ["--suite", "moving", "--seeds", *SEEDS, "--agents", *AGENTS, "--out", str(out)]
    )
    return code, out, read_metrics(out)


@pytest.mark.slow
def test_every_case_is_one_unique_entry_with_its_keywords(suite_run):
    code, _, report = suite_run
    assert code == 0 and report["errors"] == [] and report["suite"] == "moving"
    assert list(report["scenarios"]) == list(suites.MOVING_CASES)
    for label, entry in report["scenarios"].items():
        assert entry["id"] == suites.MOVING_CASES[label] == entry["case"]["id"]
        assert entry["case"]["kind"] == label and list(entry["agents"]) == AGENTS
    scenarios = report["scenarios"]
    # The registered course does not depend on the seed: one episode; the rest, every seed.
    assert scenarios["circle-moving"]["seeds"] == [0]
    assert scenarios["circle-moving"]["agents"]["nmpc"]["aggregate"]["episodes"] == 1
    for label in ("random-moving", "head-on", "crossing"):
        assert scenarios[label]["seeds"] == [0, 1, 2]
    # Each encounter seed has its own obstacle, recorded with what was drawn.
    for label, motion in (("head-on", "waypoints"), ("crossing", "velocity")):
        entry = scenarios[label]
        obstacles = [entry["seed_kwargs"][s]["obstacles"] for s in SEEDS]
        assert all(len(o) == 1 and motion in o[0] for o in obstacles)
        assert all(o[0]["radius"] == suites.ENCOUNTER_RADIUS_M for o in obstacles)
        assert len({json.dumps(o) for o in obstacles}) == 3
        drawn = entry["case"]["encounters"]
        assert set(drawn) == set(SEEDS)
        assert len({d["meet_time_s"] for d in drawn.values()}) == 3
        assert all(0.2 <= d["speed_mps"] <= 0.3 for d in drawn.values())
        # The config the env ran (the first seed's) holds that seed's obstacle.
        assert len(entry["config"]["obstacles"]) == 1


@pytest.mark.slow
def test_the_summary_counts_the_episodes(suite_run):
    _, _, report = suite_run
    summary = report["moving"]["summary"]
    assert list(summary) == list(suites.MOVING_CASES)
    for label, agents in summary.items():
        for agent, cell in agents.items():
            episodes = report["scenarios"][label]["agents"][agent]["episodes"]
            assert cell["episodes"] == len(episodes)
            assert cell["goals"] == sum(e["success"] for e in episodes)
            assert cell["collisions"] == sum(e["collision"] for e in episodes)
            assert cell["unsafe"] == sum(e["safety_violations"] > 0 for e in episodes)
            # Inf where no obstacle was drawn (a random track may draw none).
            closest = min(min(e["min_obstacle_distance_m"], default=np.inf) for e in episodes)
            assert cell["min_obstacle_distance_m"] == closest
            # A closest approach under the safety distance is an unsafe episode.
            assert (closest < 0.3) == (cell["unsafe"] > 0)
            rms = np.mean([e["rms_tracking_m"] for e in episodes])
            assert cell["mean_rms_tracking_m"] == pytest.approx(rms)
            assert cell["collisions"] <= cell["unsafe"] and cell["goals"] <= cell["episodes"]


@pytest.mark.slow
def test_prediction_beats_the_static_assumption_on_the_encounters(suite_run):
    _, _, report = suite_run
    summary = report["moving"]["summary"]

    def bad(case, agent):
        cell = summary[case][agent]
        return cell["collisions"] + cell["unsafe"]

    for case in ("head-on", "crossing"):
        nmpc, static = summary[case]["nmpc"], summary[case]["nmpc-static"]
        assert bad(case, "nmpc") < bad(case, "nmpc-static"), (nmpc, static)
        # Measured: predicting NMPC reaches every goal and keeps the safety distance; the
        # static one is hit on every seed.
        assert (nmpc["goals"], nmpc["collisions"], nmpc["unsafe"]) == (3, 0, 0)
        assert nmpc["min_obstacle_distance_m"] >= 0.3 - 0.005
        assert static["collisions"] == static["unsafe"] == 3
        # DWA beside them, on the same encounters (reported, not ranked).
        assert summary[case]["dwa"]["episodes"] == summary[case]["dwa-static"]["episodes"] == 3
        # Pure Pursuit tracks the path and ignores obstacles: each encounter is on the path
        # when the fish gets there.
        assert summary[case]["pp"]["collisions"] == 3
    assert sum(bad(c, "nmpc") for c in ("head-on", "crossing")) == 0


@pytest.mark.slow
def test_tables_and_figures_are_written(suite_run):
    _, out, report = suite_run
    table = (out / "moving.md").read_text()
    header = "| agent | episodes | goals | collisions | unsafe | min d_obs (m) |"
    assert table.count(header) == 4
    for label in suites.MOVING_CASES:
        assert f"**{label} (" in table
    assert table.count("| nmpc-static |") == 4
    names = {p.name for p in out.glob("*.png")}
    assert names == {
        f"{label}_{kind}.png"
        for label in suites.MOVING_CASES
        for kind in ("moving_trajectories", "obstacle_distance")
    }
    assert all((out / n).stat().st_size > 10_000 for n in names)
    assert all(len(e["figures"]) == 2 for e in report["scenarios"].values())


@pytest.mark.parametrize("kind", ["head-on", "crossing"])
def test_each_encounter_meets_the_reference_on_time(kind):
    env = gym.make("fishenv/SCurve-v0")
    env.reset(seed=0)
    length = env.unwrapped.core.path_info()[0]
    for seed in range(5):
        drawn = suites.encounter(kind, seed)
        assert drawn["meet_arc_length_m"] / length == pytest.approx(0.5, abs=0.1)
        env = gym.make("fishenv/SCurve-v0", obstacles=[drawn["obstacle"]])
        env.reset(seed=seed)
        core = env.unwrapped.core
        # The ramp's formula agrees with the env's reference.
        x, y, s = core.reference(drawn["meet_time_s"])
        assert s == pytest.approx(drawn["meet_arc_length_m"], abs=1e-9)
        assert [x, y] == pytest.approx(drawn["meet_point"])
        # Step (no thrust: the fish stays out of the way) to the meeting time: the obstacle's
        # centre is where the reference is, within one step's travel of either.
        for _ in range(round(drawn["meet_time_s"] / core.dt)):
            _, _, terminated, truncated, info = env.step(np.zeros(2, np.float32))
            assert not (terminated or truncated)
        gap = np.linalg.norm(info["obstacle_positions"][0] - core.reference(core.time)[:2])
        assert gap < 0.6 * core.dt
        # Across the path there (at right angles), or down it (against the reference).
        (_, _), along = core.reference_state(drawn["meet_time_s"])
        along = np.asarray(along) / np.linalg.norm(along)
        velocity = info["obstacle_velocities"][0]
        assert np.linalg.norm(velocity) == pytest.approx(drawn["speed_mps"])
        expected = 0.0 if kind == "crossing" else -drawn["speed_mps"]
        assert np.dot(along, velocity) == pytest.approx(expected, abs=0.01 * drawn["speed_mps"])


def test_time_to_cover_the_ramp_and_the_cruise():
    # The S-curve's reference: from rest at 0.5 m/s² up to 0.5 m/s.
    env = fishenv.FishEnv("SCurve")
    env.reset(seed=0)
    core = env.core
    assert core.time_to_cover(0.0) == 0.0
    assert core.time_to_cover(0.16) == pytest.approx(0.8)  # sqrt(2 s / a)
    assert core.time_to_cover(0.25) == pytest.approx(1.0)  # the ramp's end
    assert core.time_to_cover(1.25) == pytest.approx(3.0)  # then 1 m at 0.5 m/s
    for t in (0.3, 2.0, 7.5):
        assert core.time_to_cover(core.reference(t)[2]) == pytest.approx(t)


def test_the_core_projects_a_point_onto_the_path():
    # What the head-on encounter splits its patrol by: arc length and signed lateral distance.
    env = fishenv.FishEnv("SCurve")
    with pytest.raises(gym.error.ResetNeeded):
        env.core.project(0.0, 0.0)
    env.reset(seed=0)
    core = env.core
    length, _ = core.path_info()
    for t in (0.5, 4.0, 12.0):
        (x, y), (vx, vy) = core.reference_state(t)
        s = core.reference(t)[2]
        assert core.project(x, y) == pytest.approx((s, 0.0), abs=1e-9)
        left = np.array([-vy, vx]) / np.hypot(vx, vy)  # of the direction of travel
        for side in (1.0, -1.0):
            at, lateral = core.project(*(np.array([x, y]) + side * 0.05 * left))
            assert at == pytest.approx(s, abs=1e-3) and lateral == pytest.approx(side * 0.05)
    # Beyond either end (along its tangent): the end, as far away as the point is from it.
    path = core.path_positions()
    for end, outward, arc in (
        (path[0], path[0] - path[1], 0.0),
        (path[-1], path[-1] - path[-2], length),
    ):
        at, lateral = core.project(*(end + 0.2 * outward / np.linalg.norm(outward)))
        assert at == pytest.approx(arc, abs=1e-12) and abs(lateral) == pytest.approx(0.2)


@pytest.mark.parametrize(
    "args, message",
    [
        (["--suite", "moving", "--directions", "4"], "--directions: only with --suite currents"),
        (["--suite", "moving", "--current-speeds", "0.1"],
         "--current-speeds: only with --suite currents"),
        (["--suite", "moving", "--scenarios", "scurve"], "--scenarios: not with --suite moving"),
        (["--suite", "moving", "--cases", "sideways"], "--cases: invalid choice"),
        (["--cases", "crossing"], "--cases: only with --suite moving"),
        (["--suite", "currents", "--cases", "crossing"], "--cases: only with --suite moving"),
    ],
)  # fmt: skip
def test_flags_of_other_suites_exit_2_with_one_line(tmp_path, capsys, args, message):
    with pytest.raises(SystemExit) as exc:
        evaluate.main([*args, "--out", str(tmp_path)])
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    errors = [line for line in err if "error:" in line]
    assert len(errors) == 1 and message in errors[0] and errors[0] == err[-1]
    assert not (tmp_path / "metrics.json").exists()


def test_the_suites_agents_and_variants():
    assert SUITES["moving"].agents == AGENTS
    assert SUITES["currents"].agents == [
        "nmpc", "pp", "dwa", "mlp", "nmpc-offset-free", "nmpc-oracle", "dwa-offset-free"
    ]  # fmt: skip
    assert AGENT_NAMES["nmpc-static"] == ("nmpc", {"predict_obstacles": False})
    assert AGENT_NAMES["dwa-static"] == ("dwa", {"predict_obstacles": False})


def test_learned_policies_run_the_suite_too(tmp_path, monkeypatch):
    policy = coasting_policy(tmp_path, monkeypatch)
    out = tmp_path / "out"
    code = evaluate.main(
        ["--suite", "moving", "--cases", "head-on", "--seeds", "0", "1", "--agents",
         "--policy", policy, "--out", str(out), "--no-plots"]
    )  # fmt: skip
    assert code == 0
    report = read_metrics(out)
    assert list(report["scenarios"]) == ["head-on"]
    episodes = report["scenarios"]["head-on"]["agents"]["coast"]["episodes"]
    # The fish drifts at rest at the start; each seed's patrol comes back along the path to
    # it (the closest approach differs per seed: each ran its own obstacle).
    assert [e["seed"] for e in episodes] == [0, 1]
    closest = [e["min_obstacle_distance_m"][0] for e in episodes]
    assert closest[0] != closest[1]
    assert report["moving"]["summary"]["head-on"]["coast"]["episodes"] == 2
    assert (out / "moving.md").read_text().count("| coast |") == 1
