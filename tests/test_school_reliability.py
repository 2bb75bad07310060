"""The school's reliability (issue 30): slots that would start in collision, the reward as
the sum of its terms on a fish collision, the reset info's `water`, seeding and options, the
state before a reset, the distributed controller's arguments and pickling; and the property
that any school config fails at make naming a keyword, or resets and steps with `agents`
equal to the fish the core lets swim, the reward the sum of its terms and finite
observations."""

from __future__ import annotations

import copy
import pickle

import gymnasium as gym
import numpy as np
import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

pytest.importorskip("pettingzoo")

import fishenv  # noqa: E402
from fishenv.multi import DistributedController, parallel_env, school_keys  # noqa: E402
from fishenv.vector import FishVectorEnv  # noqa: E402

TERMS = [
    "reward_tracking",
    "reward_effort",
    "reward_obstacle",
    "reward_progress",
    "reward_terminal",
    "formation_reward",
]


def reward_terms_sum(info):
    """The terms in `info`, summed in their order (the core's order: the sum is exact)."""
    total = 0.0
    for term in TERMS:
        total += info[term]
    return total


def swimming(school):
    return [a for a, s in zip(school.possible_agents, school.core.swimming, strict=True) if s]


# ------------------------------------------------------------ 1. slots that start in collision


def test_slots_that_would_start_in_collision_on_a_fixed_path_are_refused_by_name():
    # 0.12 m apart in the path frame, 1.2 m inside the circle course's bend (radius 3 m):
    # the inner arc shrinks to 0.6 of it, so they would start 0.072 m apart.
    with pytest.raises(ValueError, match="`offsets`.*0.072 m apart"):
        parallel_env(
            "fishenv/CircleObstacles-v0",
            n_fish=2,
            formation=[[0.0, 1.2], [-0.12, 1.2]],
            fish_collision_distance=0.1,
            fish_safety_distance=0.1,
        )
    # A wedge's first pair, spacing * sqrt(2) = 0.509 m apart in the path frame, 0.49 m in
    # the water: the named formation's keywords are named.
    with pytest.raises(ValueError, match="`spacing`") as caught:
        parallel_env(
            "fishenv/CircleObstacles-v0",
            n_fish=3,
            spacing=0.36,
            fish_collision_distance=0.5,
            fish_safety_distance=0.5,
        )
    assert "`formation`" in str(caught.value)
    # The same slots on a straight start are fine.
    school = parallel_env(
        "fishenv/Track-v0",
        n_fish=2,
        formation=[[0.0, 1.2], [-0.12, 1.2]],
        fish_collision_distance=0.1,
        fish_safety_distance=0.1,
    )
    school.reset(seed=0)
    assert school.agents == ["fish_0", "fish_1"]


def test_a_random_track_on_which_slots_would_start_in_collision_is_redrawn():
    # 3 m ahead of the reference, 0.5 m to its left, 0.12 m apart: about one track in five
    # bends there enough to bring them within 0.1 m (the first draw of seed 0 does).
    config = {
        "n_fish": 2,
        "formation": [[3.0, 0.5], [2.88, 0.5]],
        "fish_collision_distance": 0.1,
        "fish_safety_distance": 0.1,
    }
    school = parallel_env("fishenv/RandomTrack-v0", **config)
    twin = parallel_env("fishenv/RandomTrack-v0", **config)
    for seed in range(30):
        observations, infos = school.reset(seed=seed)
        assert school.agents == swimming(school) == ["fish_0", "fish_1"], seed
        for info in infos.values():
            assert info["nearest_fish_distance"] >= 0.1 and info["end_reason"] == ""
            assert not info["fish_collision"]
        # The redraw continues the seeded stream: the same seed, the same episode.
        again, _ = twin.reset(seed=seed)
        for a in observations:
            np.testing.assert_array_equal(observations[a], again[a])
        school.step({a: [0.0, 0.0] for a in school.agents})
    # Settings under which most tracks would are refused, naming the keywords.
    with pytest.raises(ValueError, match="`offsets`.*probe tracks") as caught:
        parallel_env(
            "fishenv/RandomTrack-v0", **{**config, "formation": [[10.0, 0.53], [9.8999, 0.53]]}
        )
    assert "track_max_curvature" in str(caught.value)


# ------------------------------------------------ 2. the reward is the sum of its terms


def test_a_fish_collision_s_penalty_is_the_terminal_term():
    school = parallel_env(
        "fishenv/Track-v0", n_fish=2, formation=[[0.0, 0.0], [-0.2, 0.0]], collision_penalty=7.0
    )
    _, infos = school.reset(seed=0)
    for info in infos.values():
        assert info["reward_terminal"] == 0.0 and reward_terms_sum(info) == 0.0
    for _ in range(200):
        _, rewards, terms, _, infos = school.step({"fish_0": [0.0, 0.0], "fish_1": [1.0, 0.0]})
        for agent, info in infos.items():
            assert rewards[agent] == info["school_reward"] == reward_terms_sum(info)
        if any(terms.values()):
            break
    for info in infos.values():
        assert info["fish_collision"] and info["end_reason"] == "collision"
        assert info["reward_terminal"] == -7.0


# ------------------------------------------------------- 3. water in the reset info


@pytest.mark.parametrize(
    ("env_id", "config"),
    [
        ("fishenv/RandomTrackCurrents-v0", {}),
        ("fishenv/MovingObstacles-v0", {}),
        ("fishenv/CircleObstacles-v0", {"observation_noise": [0.01, 0.01, 0.01]}),
        ("fishenv/Track-v0", {"max_speed": 0.5}),
    ],
)
def test_one_fish_s_reset_info_is_the_single_env_s_water_included(env_id, config):
    single = gym.make(env_id, **config).unwrapped
    school = parallel_env(env_id, n_fish=1, **config)
    for seed in (4, None):
        _, info = single.reset(seed=seed)
        _, infos = school.reset(seed=seed)
        assert set(info) <= set(infos["fish_0"])
        for key, value in info.items():
            if key == "water":
                assert infos["fish_0"]["water"] == value
            else:
                np.testing.assert_array_equal(infos["fish_0"][key], value, err_msg=key)
        assert "water" in info
    calm = parallel_env("fishenv/CircleObstacles-v0", n_fish=2)
    _, infos = calm.reset(seed=0)
    assert "water" not in infos["fish_0"]
    _, infos = school.reset(seed=1)
    assert ("water" in infos["fish_0"]) and "water" not in school.step({"fish_0": [0, 0]})[4][
        "fish_0"
    ]


# ------------------------------------------------------------ 4. seeding and options


def test_unseeded_first_resets_of_fresh_schools_differ_and_unknown_options_are_refused():
    first = parallel_env("fishenv/RandomTrack-v0", n_fish=2, spacing=0.4)
    second = parallel_env("fishenv/RandomTrack-v0", n_fish=2, spacing=0.4)
    a, _ = first.reset()
    b, _ = second.reset()
    assert not np.array_equal(a["fish_0"], b["fish_0"])
    with pytest.raises(ValueError, match="bogus"):
        first.reset(seed=0, options={"bogus": 1})
    first.reset(seed=0, options={"options": 1})  # PettingZoo's API-test probe


# ----------------------------------------------------------- 5. state before a reset


def test_state_before_the_first_reset_is_reset_needed():
    school = parallel_env(n_fish=3)
    with pytest.raises(gym.error.ResetNeeded):
        school.state()
    with pytest.raises(gym.error.ResetNeeded):
        school.core.render(480, 480)
    school.reset(seed=0)
    state = school.state()
    assert np.isfinite(state[: 8 * 3]).all() and school.state_space.contains(state)


# ------------------------------------------------------ 6. the distributed controller


def test_the_controller_refuses_bad_arguments_by_name():
    single = gym.make("fishenv/CircleObstacles-v0")
    with pytest.raises(TypeError, match="`school`"):
        DistributedController("pure_pursuit", single)
    school = parallel_env(n_fish=3)
    controller = DistributedController("pure_pursuit", school)
    school.reset(seed=0)
    with pytest.raises(TypeError, match="`school`"):
        controller.reset(single)
    controller.reset(school)
    with pytest.raises(TypeError, match="`school`"):
        controller.act(single.unwrapped)
    for bad in (7, 3, -1, 2**70):
        with pytest.raises(ValueError, match=r"`i`: must be in \[0, 3\)"):
            controller.plan(bad)
        with pytest.raises(ValueError, match=r"`i`: must be in \[0, 3\)"):
            school.core.fish_state(bad)
    assert controller.plan(2).shape[1] == 2
    with pytest.raises(TypeError, match="`i`"):
        controller.plan("0")
    with pytest.raises(ValueError, match="`width`/`height`"):
        school.core.render(-1, 480)
    vector = FishVectorEnv(num_envs=2, preset="RandomTrackCurrents")
    vector.reset(seed=0)
    for bad in (-1, 2):
        with pytest.raises(ValueError, match=r"`index`: must be in \[0, 2\)"):
            vector._core.water(bad)
        with pytest.raises(ValueError, match=r"`index`: must be in \[0, 2\)"):
            vector._core.render(bad)
    with pytest.raises(ValueError, match="`width`/`height`"):
        vector._core.render(0, -5, 480)


@pytest.mark.parametrize("kind", ["nmpc", "dwa"])
def test_a_pickled_controller_continues_bit_for_bit(kind):
    cloudpickle = pytest.importorskip("cloudpickle")
    school = parallel_env("fishenv/CircleObstacles-v0", n_fish=3)
    controller = DistributedController(kind, school)
    # Before a reset too.
    assert pickle.loads(pickle.dumps(controller)).kind == kind
    school.reset(seed=0)
    controller.reset(school)
    for _ in range(5):
        school.step(controller.act(school))
    copies = [
        pickle.loads(pickle.dumps((school, controller))),
        copy.deepcopy((school, controller)),
        cloudpickle.loads(cloudpickle.dumps((school, controller))),
    ]
    for i in range(3):
        np.testing.assert_array_equal(copies[0][1].plan(i), controller.plan(i), err_msg=f"plan {i}")
    for _ in range(15):
        actions = controller.act(school)
        out = school.step(actions)
        for other_school, other in copies:
            other_actions = other.act(other_school)
            for a in actions:
                np.testing.assert_array_equal(other_actions[a], actions[a])
            other_out = other_school.step(other_actions)
            for a in out[0]:
                np.testing.assert_array_equal(other_out[0][a], out[0][a])
        if not school.agents:
            break
    assert copies[0][1].kind == kind
    with pytest.raises(ValueError, match="state"):
        fishenv._core._restore_school_controller(b"nonsense")


# -------------------------------------------------------------------- the property

IDS = [
    "fishenv/CircleObstacles-v0",
    "fishenv/Track-v0",
    "fishenv/SCurve-v0",
    "fishenv/MovingObstacles-v0",
    "fishenv/RandomTrack-v0",
    "fishenv/RandomTrackCurrents-v0",
]
KEYWORDS = set(school_keys()) | set(fishenv.config_keys())


@st.composite
def school_configs(draw):
    n = draw(st.integers(1, 5))
    config = {"n_fish": n, "scenario": draw(st.sampled_from(IDS))}
    if draw(st.booleans()):
        config["formation"] = draw(st.sampled_from(["line_abreast", "column", "wedge"]))
        config["spacing"] = draw(st.floats(0.02, 1.0))
    else:
        # Close slots: fish that start near each other, some soon colliding.
        coordinate = st.floats(-0.8, 0.8)
        config["formation"] = draw(
            st.lists(st.tuples(coordinate, coordinate), min_size=n, max_size=n)
        )
    collide = draw(st.floats(0.0, 0.5))
    config["fish_collision_distance"] = collide
    config["fish_safety_distance"] = collide + draw(st.floats(0.0, 0.3))
    return config


@settings(max_examples=80, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    config=school_configs(),
    controller=st.sampled_from([None, "pure_pursuit", "dwa", "nmpc"]),
    seed=st.integers(0, 2**32),
)
def test_any_school_fails_at_make_by_name_or_swims_by_the_rules(config, controller, seed):
    try:
        school = parallel_env(**config)
    except ValueError as exc:
        named = {k for k in KEYWORDS if f"`{k}`" in str(exc)}
        assert named, str(exc)
        event("refused at make")
        return
    event("made")
    observations, infos = school.reset(seed=seed)
    assert school.agents == swimming(school) == school.possible_agents
    assert all(np.isfinite(o).all() for o in observations.values())
    agents = DistributedController(controller, school) if controller else None
    if agents:
        agents.reset(school)
    rng = np.random.default_rng(seed)
    for _ in range(10):
        if not school.agents:
            with pytest.raises(gym.error.ResetNeeded):
                school.step({})
            break
        if agents:
            actions = agents.act(school)
        else:
            actions = {a: rng.uniform(-1, 1, 2) for a in school.agents}
        observations, rewards, terminated, truncated, infos = school.step(actions)
        assert school.agents == swimming(school)
        for agent, info in infos.items():
            assert np.isfinite(observations[agent]).all()
            assert rewards[agent] == reward_terms_sum(info), (agent, info)
            ended = terminated[agent] or truncated[agent]
            assert ended == (info["end_reason"] != "") == (agent not in school.agents)
