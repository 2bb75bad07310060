"""The currents suite (`--suite currents`): unique cases with their water, the speed limit
held, PP's error growing with the current, the figures, and its arguments.

Kept small: the S-curve, currents 0 and 0.3 m/s from one direction, PP and NMPC."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
from _harness import coasting_policy, read_metrics

from baselines import evaluate
from baselines.harness import contestants, suites
from baselines.harness.cli import EvaluationError
from baselines.harness.scenarios import resolve_scenario
from baselines.harness.suites.currents import currents_scenarios
from fishenv.agents import PurePursuit

SMALL = [
    "--suite", "currents", "--scenarios", "scurve", "--current-speeds", "0", "0.3",
    "--directions", "1", "--agents", "pp", "nmpc",
]  # fmt: skip
LABELS = {"scurve/uniform-0", "scurve/uniform-0.3@0.00", "scurve/vortex", "scurve/turbulence"}


@pytest.fixture(scope="module")
def small_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("currents")
    code = evaluate.main([*SMALL, "--out", str(out), "--no-plots"])
    return code, read_metrics(out)


def test_every_case_is_one_unique_entry_with_its_water(small_run):
    code, report = small_run
    assert code == 0 and report["errors"] == [] and report["suite"] == "currents"
    assert set(report["scenarios"]) == LABELS
    for label, entry in report["scenarios"].items():
        assert entry["case"]["base"] == "scurve" and set(entry["agents"]) == {"pp", "nmpc"}
        # Twice the reference speed, in the keywords and in the config the env ran.
        assert entry["kwargs"]["max_speed"] == 2 * entry["config"]["speed"] == 1.0
        assert entry["config"]["max_speed"] == 1.0
        assert entry["kwargs"]["current"] == entry["config"]["current"] or label.endswith("-0")
    turbulence = report["scenarios"]["scurve/turbulence"]["kwargs"]
    assert turbulence["damping"] == [0.1, 0.2] and turbulence["actuator_lag"] == 0.05


def test_the_speed_limit_holds_and_the_current_is_what_was_asked(small_run):
    _, report = small_run
    for entry in report["scenarios"].values():
        for agent in entry["agents"].values():
            for episode in agent["episodes"]:
                assert 0 < episode["peak_speed_mps"] <= entry["kwargs"]["max_speed"] + 1e-9
                assert episode["min_surge_mps"] <= episode["peak_speed_mps"]
    scenarios = report["scenarios"]
    for agent in ("pp", "nmpc"):
        calm = scenarios["scurve/uniform-0"]["agents"][agent]["aggregate"]
        strong = scenarios["scurve/uniform-0.3@0.00"]["agents"][agent]["aggregate"]
        vortex = scenarios["scurve/vortex"]["agents"][agent]["aggregate"]
        assert calm["max_current_mps"] == 0.0
        assert strong["max_current_mps"] == pytest.approx(0.3, abs=1e-12)
        # The path's closest point sees 0.2 m/s; the fish, off the path, about that.
        assert 0.1 < vortex["max_current_mps"] < 0.3


def test_pure_pursuits_error_grows_with_the_current(small_run):
    _, report = small_run
    scenarios = report["scenarios"]
    calm = scenarios["scurve/uniform-0"]["agents"]["pp"]["aggregate"]["max_cross_track_m"]
    strong = scenarios["scurve/uniform-0.3@0.00"]["agents"]["pp"]["aggregate"]
    assert strong["max_cross_track_m"] > calm
    summary = report["currents"]["summary"]["scurve"]["pp"]
    assert summary["uniform-0.3"]["worst_case"] == "scurve/uniform-0.3@0.00"
    assert summary["uniform-0.3"]["mean_max_cross_track_m"] == strong["max_cross_track_m"]
    assert set(summary) == {"uniform-0", "uniform-0.3", "vortex", "turbulence"}


def test_figures_are_written(tmp_path):
    pytest.importorskip("matplotlib")
    code = evaluate.main([*SMALL[:-1], "--out", str(tmp_path)])  # PP alone: faster
    assert code == 0
    names = {p.name for p in tmp_path.glob("*.png")}
    assert names == {
        "currents_error_vs_speed.png",
        "scurve_uniform_currents.png",
        "scurve_vortex_currents.png",
    }
    assert all((tmp_path / n).stat().st_size > 10_000 for n in names)
    assert len(read_metrics(tmp_path)["currents"]["figures"]) == 3
    table = (tmp_path / "currents.md").read_text()  # the docs' tables
    assert "| agent | uniform-0 | uniform-0.3 | vortex | turbulence |" in table
    assert table.count("| pp |") == 2


def test_the_drawn_field_is_the_envs():
    # The figures' field (the core's current_at) is the one the fish met at every step.
    env = gym.make("fishenv/SCurve-v0")
    env.reset(seed=0)
    vortex = suites.place_vortex(env.unwrapped.core.path_positions())
    current = [vortex, {"kind": "uniform", "speed": 0.1, "direction": 1.0}]
    record = PurePursuit().run_episode(gym.make("fishenv/SCurve-v0", current=current), seed=0)
    x, y = record["states"][:, 3], record["states"][:, 4]
    u, v = suites.current_field(current, x, y)
    # Each step's current is the one at the state it started from or ended in.
    for shift in (0, 1):
        if np.allclose(record["current_x"], u[shift : shift + record["steps"]], atol=1e-9):
            np.testing.assert_allclose(
                record["current_y"], v[shift : shift + record["steps"]], atol=1e-9
            )
            break
    else:
        pytest.fail("the env's current at the fish is not the drawn field")


def test_the_vortex_is_placed_beside_the_path():
    line = np.column_stack([np.linspace(0, 10, 1001), np.zeros(1001)])
    vortex = suites.place_vortex(line)
    assert vortex["center"] == pytest.approx([5.0, 1.0])
    # The path's closest point, (5, 0), is 1 m from the centre: the swirl there is the target.
    u, v = suites.current_field([vortex], np.array([5.0]), np.array([0.0]))
    assert float(np.hypot(u, v)[0]) == pytest.approx(suites.VORTEX_SPEED_MPS)
    cases = suites.currents_cases("line", line, 1.0, [0.0, 0.1, 0.2], 4)
    labels = [c.label for c in cases]
    assert len(labels) == len(set(labels)) == 1 + 2 * 4 + 2
    assert "line/uniform-0.1@4.71" in labels
    assert [c.label for c in cases if c.seeded] == ["line/turbulence"]
    assert all(c.kwargs["max_speed"] == 2.0 for c in cases)  # twice the 1.0 m/s given
    assert suites.directions(4) == pytest.approx([0, math.pi / 2, math.pi, 3 * math.pi / 2])
    # Many directions, speeds that round alike: still one label each, one group per speed.
    many = suites.currents_cases("line", line, 1.0, [0.1, 0.1000001], 1000)
    assert len({c.label for c in many}) == len(many) == 2002
    assert len({suites.group_of(c.case) for c in many}) == 4


@pytest.mark.parametrize(
    "args, message",
    [
        (["--suite", "currents", "--directions", "0"], "--directions: must be an integer in [1"),
        (["--suite", "currents", "--current-speeds", "-0.1"], "--current-speeds: must be"),
        (["--suite", "currents", "--current-speeds", "nan"], "--current-speeds: must be"),
        (["--directions", "4"], "--directions: only with --suite currents"),
        (["--suite", "waves"], "--suite: invalid choice"),
    ],
)
def test_bad_arguments_exit_2_naming_the_argument(tmp_path, capsys, args, message):
    with pytest.raises(SystemExit) as exc:
        evaluate.main([*args, "--out", str(tmp_path)])
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert message in err[-1]


def test_an_agent_variant_this_build_lacks_is_one_named_error(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(contestants.AGENT_NAMES, "pp-bogus", ("pp", {"no_such_keyword": 1.0}))
    code = evaluate.main(
        ["--agents", "pp-bogus", "pp", "--scenarios", "circle", "--out", str(tmp_path),
         "--no-plots"]
    )  # fmt: skip
    assert code == 1
    lines = [ln for ln in capsys.readouterr().err.splitlines() if ln.startswith("error: ")]
    assert len(lines) == 1 and lines[0].startswith("error: agent 'pp-bogus': ValueError")
    assert set(read_metrics(tmp_path)["scenarios"]["circle"]["agents"]) == {"pp"}


def test_only_turbulence_repeats_over_seeds_unless_the_base_depends_on_them():
    fixed = currents_scenarios(resolve_scenario("scurve"), [0, 1], [0.1], 2)
    assert [s.label for s in fixed if not s.first_seed_only] == ["scurve/turbulence"]
    # A random track differs per seed, and so does every one of its cases.
    track = resolve_scenario("fishenv/RandomTrack-v0")
    assert not any(s.first_seed_only for s in currents_scenarios(track, [0, 1], [0.1], 1))
    assert all(s.first_seed_only for s in currents_scenarios(track, [0], [0.1], 1)[:-1])


def test_learned_policies_run_the_suite_too(tmp_path, monkeypatch):
    policy = coasting_policy(tmp_path, monkeypatch)
    out = tmp_path / "out"
    code = evaluate.main(
        ["--suite", "currents", "--scenarios", "circle", "--current-speeds", "0.3",
         "--directions", "1", "--agents", "--policy", policy, "--out", str(out),
         "--no-plots"]
    )  # fmt: skip
    assert code == 0
    report = read_metrics(out)
    coast = report["scenarios"]["circle/uniform-0.3@0.00"]["agents"]["coast"]["aggregate"]
    # A Python policy gets the same record: the current at the fish is in it.
    assert coast["max_current_mps"] == pytest.approx(0.3, abs=1e-12)
    assert set(report["currents"]["summary"]["circle"]["coast"]) == {
        "uniform-0.3", "vortex", "turbulence"
    }  # fmt: skip


def test_the_summary_pools_directions_and_seeds():
    def episode(seed, error, goal=True):
        return {"seed": seed, "max_cross_track_m": error, "success": goal, "collision": not goal,
                "peak_speed_mps": 0.5 + error, "min_surge_mps": -error}  # fmt: skip

    cases = [
        {"label": "a/uniform-0.1@0.00", "base": "a", "kind": "uniform", "speed": 0.1},
        {"label": "a/uniform-0.1@3.14", "base": "a", "kind": "uniform", "speed": 0.1},
        {"label": "a/turbulence", "base": "a", "kind": "turbulence", "speed": 0.1},
    ]
    results = {
        "a/uniform-0.1@0.00": {"pp": {"episodes": [episode(0, 0.2)]}},
        "a/uniform-0.1@3.14": {"pp": {"episodes": [episode(0, 0.4, goal=False)]}},
        "a/turbulence": {"pp": {"episodes": [episode(0, 0.1), episode(1, 0.3)]}},
    }
    summary = suites.currents_summary(cases, results)["a"]["pp"]
    uniform, turbulence = summary["uniform-0.1"], summary["turbulence"]
    assert uniform["mean_max_cross_track_m"] == pytest.approx(0.3)
    assert uniform["worst_max_cross_track_m"] == 0.4
    assert uniform["worst_case"] == "a/uniform-0.1@3.14"
    assert (uniform["goals"], uniform["collisions"], uniform["episodes"]) == (1, 1, 2)
    assert turbulence["worst_seed"] == 1 and turbulence["mean_max_cross_track_m"] == 0.2
    assert turbulence["peak_speed_mps"] == 0.8 and turbulence["min_surge_mps"] == -0.3


def _variants_built() -> bool:
    try:
        for name in contestants.AGENT_VARIANTS:
            contestants.agent_contestant(name)
    except EvaluationError:
        return False
    return True


@pytest.mark.skipif(not _variants_built(), reason="this build's agents lack `current_model`")
@pytest.mark.slow
def test_the_agent_variants_run_the_suite(tmp_path):
    out = tmp_path / "out"
    code = evaluate.main(
        ["--suite", "currents", "--scenarios", "scurve", "--current-speeds", "0.3",
         "--directions", "1", "--agents", "nmpc", *contestants.AGENT_VARIANTS, "--out", str(out),
         "--no-plots"]
    )  # fmt: skip
    assert code == 0
    report = read_metrics(out)
    strong = report["scenarios"]["scurve/uniform-0.3@0.00"]["agents"]
    assert set(strong) == {"nmpc", *contestants.AGENT_VARIANTS}
    for entry in report["scenarios"].values():
        for agent in entry["agents"].values():
            assert agent["aggregate"]["peak_speed_mps"] <= entry["kwargs"]["max_speed"] + 1e-9
