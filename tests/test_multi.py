"""The school (fishenv.multi) beyond its PettingZoo contract (test_conformance_pettingzoo.py):
one fish = the single-fish env, the distributed NMPC's targets, fish collisions, neighbours,
errors and `--suite school`."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("pettingzoo")


from fishenv.agents import PurePursuit  # noqa: E402
from fishenv.multi import DistributedController, parallel_env, school_keys  # noqa: E402


def test_one_fish_is_the_single_fish_env_bit_for_bit():
    for env_id, config in [
        ("fishenv/CircleObstacles-v0", {}),
        ("fishenv/RandomTrack-v0", {"observation_noise": [0.01, 0.01, 0.01]}),
    ]:
        single = gym.make(env_id, **config).unwrapped
        school = parallel_env(env_id, n_fish=1, **config)
        agent = PurePursuit()
        for seed in (3, None):
            obs, info = single.reset(seed=seed)
            observations, infos = school.reset(seed=seed)
            np.testing.assert_array_equal(observations["fish_0"], obs)
            agent.reset(single)
            done = False
            while not done:
                action = agent.act(single)
                obs, reward, terminated, truncated, info = single.step(action)
                observations, rewards, terms, truncs, infos = school.step({"fish_0": action})
                np.testing.assert_array_equal(observations["fish_0"], obs)
                assert rewards["fish_0"] == reward
                assert (terms["fish_0"], truncs["fish_0"]) == (terminated, truncated)
                for key, value in info.items():
                    np.testing.assert_array_equal(infos["fish_0"][key], value, err_msg=key)
                done = terminated or truncated
            assert school.agents == []


def run_school(school, kind="nmpc", seed=0, encounter=0.6, **config):
    """One distributed episode: (end reasons, formation RMS outside obstacle encounters,
    nearest fish distance, fish collisions)."""
    controller = DistributedController(kind, school, **config)
    school.reset(seed=seed)
    controller.reset(school)
    errors, nearest, collisions, ends = [], np.inf, 0, {}
    while school.agents:
        _, _, _, _, infos = school.step(controller.act(school))
        obstacles = school.state()[8 * len(school.possible_agents) :].reshape(-1, 3)
        for agent, info in infos.items():
            x, y = school.core.fish_state(int(agent.split("_")[1]))[3:]
            gaps = np.hypot(obstacles[:, 0] - x, obstacles[:, 1] - y) - obstacles[:, 2]
            if np.all(gaps > encounter):
                errors.append(info["formation_error"])
            nearest = min(nearest, info["nearest_fish_distance"])
            collisions += info["fish_collision"]
            if info["end_reason"]:
                ends[agent] = info["end_reason"]
    return ends, float(np.sqrt(np.mean(np.square(errors)))), nearest, collisions


@pytest.mark.slow  # a closed-loop episode of five distributed NMPCs
def test_five_fish_in_a_wedge_round_the_circle_course():
    school = parallel_env("fishenv/CircleObstacles-v0", n_fish=5, formation="wedge")
    ends, rms, nearest, collisions = run_school(school)
    assert set(ends.values()) == {"goal"} and len(ends) == 5, ends
    assert collisions == 0 and nearest > school.core.school_config()["fish_collision_distance"]
    assert rms <= 0.1, rms


def test_a_fish_collision_ends_both_episodes_with_the_penalty():
    school = parallel_env(
        "fishenv/Track-v0", n_fish=2, formation=[[0.0, 0.0], [-0.2, 0.0]], collision_penalty=7.0
    )
    school.reset(seed=0)
    ends = {}
    for _ in range(200):
        # fish_1, 0.2 m behind, speeds up into fish_0.
        _, rewards, terms, _, infos = school.step({"fish_0": [0.0, 0.0], "fish_1": [1.0, 0.0]})
        if any(terms.values()):
            ends = infos
            break
    assert set(ends) == {"fish_0", "fish_1"}
    for info in ends.values():
        assert info["fish_collision"] and info["end_reason"] == "collision"
        assert info["nearest_fish_distance"] < 0.1
        assert info["school_reward"] < -7.0 + 1.0
    assert school.agents == []
    with pytest.raises(gym.error.ResetNeeded):
        school.step({})


def test_neighbours_are_observed_in_the_body_frame():
    school = parallel_env("fishenv/CircleObstacles-v0", n_fish=3, formation="line_abreast")
    observations, _ = school.reset(seed=0)
    # The circle course starts heading +y at (8, 5): fish_0 sits 0.6 m to the left of the
    # path (inside the circle), fish_1 on it, fish_2 0.6 m to the right.
    block = observations["fish_1"][29:].reshape(2, 5)
    np.testing.assert_allclose(sorted(block[:, 2]), [-0.6, 0.6], atol=1e-4)
    np.testing.assert_allclose(block[:, 0], 1.0)
    np.testing.assert_allclose(block[:, 1], 0.0, atol=1e-4)
    far = observations["fish_0"][29:].reshape(2, 5)
    np.testing.assert_allclose(far[:, 2], [-0.6, -1.2], atol=1e-4)
    state = school.state()
    np.testing.assert_allclose(state[3:5], [8.0 - 0.6, 5.0], atol=1e-6)


def test_bad_input_is_refused_by_name_and_changes_nothing():
    with pytest.raises(ValueError, match="formation"):
        parallel_env(formation="diamond")
    with pytest.raises(ValueError, match="offsets"):
        parallel_env(n_fish=3, formation=[[0, 0], [0, 1]])
    with pytest.raises(ValueError, match="max_curvature"):
        parallel_env("fishenv/RandomTrack-v0", n_fish=8)
    with pytest.raises(ValueError, match="n_fish"):
        parallel_env(n_fish=0)
    with pytest.raises(ValueError, match="spacing"):
        parallel_env(spacing=-1.0)
    with pytest.raises(ValueError, match="scenario"):
        parallel_env("fishenv/Nope-v0")
    with pytest.raises(ValueError, match="sped"):
        parallel_env(sped=0.4)
    school = parallel_env(n_fish=2)
    school.reset(seed=0)
    before = school.state()
    with pytest.raises(ValueError, match="fish_1"):
        school.step({"fish_0": [0.0, 0.0], "fish_1": [np.nan, 0.0]})
    with pytest.raises(ValueError, match="no action"):
        school.step({"fish_0": [0.0, 0.0]})
    with pytest.raises(ValueError, match="shape"):
        school.step({"fish_0": [0.0], "fish_1": [0.0, 0.0]})
    np.testing.assert_array_equal(school.state(), before)
    assert set(school_keys()) >= {"n_fish", "formation", "spacing", "fish_collision_distance"}


@pytest.mark.slow  # the harness's school suite: closed-loop episodes and a figure
def test_the_school_suite_writes_its_table_json_and_figure(tmp_path):
    from baselines.evaluate import main

    assert (
        main(
            ["--suite", "school", "--cases", "circle-3", "--agents", "nmpc", "--out", str(tmp_path)]
        )
        == 0
    )
    report = __import__("json").loads((tmp_path / "metrics.json").read_text())
    table = report["cases"]["circle-3"]["agents"]["nmpc"]["aggregate"]
    assert (
        table["goals"] == 3 and table["fish_collisions"] == 0 and table["obstacle_collisions"] == 0
    )
    assert table["formation_rms"] <= 0.1 and table["min_fish_distance"] > 0.1
    assert (tmp_path / report["cases"]["circle-3"]["figure"]).stat().st_size > 10_000
    with pytest.raises(SystemExit):
        main(["--suite", "school", "--cases", "head-on"])


@pytest.mark.slow  # two closed-loop episodes of five distributed NMPCs
def test_offset_free_nmpc_holds_the_formation_in_a_current():
    current = [{"kind": "uniform", "speed": 0.15, "direction": 1.0}]
    rms = {}
    for model in ("none", "estimated"):
        school = parallel_env("fishenv/CircleObstacles-v0", n_fish=5, current=current)
        ends, rms[model], nearest, collisions = run_school(school, current_model=model)
        assert set(ends.values()) == {"goal"} and collisions == 0, (model, ends)
    # The estimated current takes out the offset the calm-water model leaves.
    assert rms["estimated"] <= 0.1 and rms["estimated"] < 0.5 * rms["none"], rms
