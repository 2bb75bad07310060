"""The extension points' registries (presets/ids, agents, current kinds, the per-obstacle info
block) and what follows from each: every interface reads the one table, so they agree."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import fishenv
from fishenv import _core, agents

PRESETS = _core.presets()
KINDS = agents.agent_kinds()


def test_env_ids_and_registration_follow_the_preset_registry():
    assert fishenv.ENV_IDS == {p["id"]: p["name"] for p in PRESETS}
    for p in PRESETS:
        assert p["id"] == f"fishenv/{p['name']}-v{p['version']}"
        spec = gym.spec(p["id"])
        assert spec.kwargs["preset"] == p["name"]
        env = gym.make(p["id"])
        assert env.unwrapped.core.dt == pytest.approx(p["dt"])
        env.close()


def test_an_unknown_preset_lists_the_registered_ones():
    with pytest.raises(ValueError) as caught:
        _core.FishEnvCore("Nowhere")
    for p in PRESETS:
        assert p["name"] in str(caught.value)


@pytest.mark.parametrize("env_id", sorted(fishenv.ENV_IDS))
def test_config_keys_of_an_id_are_what_it_accepts(env_id):
    """Each listed keyword, set to its listed default, makes; each unlisted one is refused
    naming it (a random-track keyword on a fixed path)."""
    listed = fishenv.config_keys(env_id)
    every = fishenv.config_keys()
    assert set(listed) <= set(every)
    for name, spec in listed.items():
        # A default of None where None is not a value (`waypoints` on a preset path): the
        # value of the first preset it is set in.
        value = spec["default"] if spec["default"] is not None else every[name]["default"]
        gym.make(env_id, **{name: value}).close()
    for name in sorted(set(every) - set(listed)):
        default = every[name]["default"]
        with pytest.raises(ValueError, match=name):
            gym.make(env_id, **{name: default if default is not None else 1})


def test_track_v0_offers_no_random_track_keywords():
    keys = fishenv.config_keys("fishenv/Track-v0")
    random_only = {"obstacle_count", "obstacle_radius_range", "obstacle_speed_range", "num_tracks"}
    assert not [k for k in keys if k.startswith("track_") or k in random_only]
    assert "waypoints" in keys and "closed" in keys
    random = fishenv.config_keys("fishenv/RandomTrack-v0")
    assert {"track_extent", "obstacle_count", "num_tracks", "waypoints"} <= set(random)


def test_every_registered_agent_kind_has_a_class_keys_and_a_core():
    assert [k["kind"] for k in KINDS] == ["nmpc", "pure_pursuit", "dwa", "mlp"]
    for k in KINDS:
        cls = getattr(agents, k["class"])
        assert cls._kind == k["kind"]
        keys = agents.agent_keys(k["kind"])
        assert keys == _core.agent_keys(k["kind"]) and keys, k
        for name, spec in keys.items():
            assert {"kind", "unit", "default", "doc"} <= set(spec), name
        agent = cls()
        assert agent._core.kind == k["kind"]
        assert type(agent).__module__ == "fishenv.agents"
    # The old names are the same tables.
    assert agents.nmpc_keys() == agents.agent_keys("nmpc")
    assert agents.pure_pursuit_keys() == agents.agent_keys("pure_pursuit")
    assert agents.dwa_keys() == agents.agent_keys("dwa")
    assert agents.mlp_keys() == agents.agent_keys("mlp")


def test_an_unknown_agent_kind_is_refused_listing_the_registered_ones():
    for call in (lambda: agents.agent_keys("pp"), lambda: _core.AgentCore("pp", {})):
        with pytest.raises(ValueError) as caught:
            call()
        assert "unknown agent kind 'pp'" in str(caught.value) or '"pp"' in str(caught.value)
        for k in KINDS:
            assert k["kind"] in str(caught.value)


def test_only_a_learned_kind_takes_weights():
    with pytest.raises(ValueError, match='`weights` must be given for kind "mlp"'):
        _core.AgentCore("nmpc", {}, agents.load_weights()[0])
    with pytest.raises(ValueError, match="`weights` must be given"):
        _core.AgentCore("mlp", {})


@pytest.mark.parametrize("kind", [k["kind"] for k in KINDS])
def test_each_kind_reports_the_common_last_solve_keys(kind):
    env = gym.make("fishenv/CircleObstacles-v0")
    env.reset(seed=0)
    agent = getattr(agents, next(k["class"] for k in KINDS if k["kind"] == kind))()
    agent.reset(env)
    agent.act(env)
    solve = agent.last_solve
    assert {"status", "iterations", "solve_time", "fallback"} <= set(solve)
    assert solve["status"] != "not_run" and solve["iterations"] >= 1
    assert np.isfinite(solve["solve_time"]) and solve["solve_time"] >= 0


def test_the_school_takes_every_kind_built_from_keywords_alone():
    for k in KINDS:
        if k["takes_weights"]:
            with pytest.raises(ValueError, match="invalid `kind`"):
                _core.SchoolControllerCore(k["kind"], 2)
        else:
            assert _core.SchoolControllerCore(k["kind"], 2).kind == k["kind"]


def test_current_kinds_drive_the_keyword_its_errors_and_the_reset_info():
    kinds = _core.current_kinds()
    assert [k["kind"] for k in kinds] == ["uniform", "vortex", "shear", "gauss_markov"]
    with pytest.raises(ValueError) as caught:
        gym.make("fishenv/Track-v0", current=[{"kind": "whirl"}])
    for k in kinds:
        assert k["kind"] in str(caught.value)
    for k in kinds:
        # Every parameter at the middle of its range (a position near the path).
        component = {"kind": k["kind"]}
        for p in k["params"]:
            low, high = max(p["low"], -1.0), min(p["high"], 1.0)
            mid = (low + high) / 2 if low < high else low
            component[p["name"]] = [3.0, 0.5] if p["len"] == 2 else max(mid, 0.01)
        env = gym.make("fishenv/Track-v0", current=[component])
        _, info = env.reset(seed=0)
        drawn = info["water"]["current"][0]
        assert drawn["kind"] == k["kind"]
        for p in k["params"]:
            assert p["name"] in drawn, (k["kind"], p["name"], drawn)
        # A parameter out of its range is refused naming it.
        bad = dict(component)
        first = k["params"][-1]
        bad[first["name"]] = first["high"] * 10 + 1
        with pytest.raises(ValueError, match=f"current\\[0\\]\\.{first['name']}"):
            gym.make("fishenv/Track-v0", current=[bad])
        env.close()


def test_the_obstacle_block_layout_is_what_info_carries():
    block = _core.obstacle_block()
    names = [name for name, _, _ in block]
    columns = {c["name"] for c in fishenv.info_columns()}
    assert set(names) <= columns
    assert [o for _, o, _ in block] == [0, 1, 3] and [n for _, _, n in block] == [1, 2, 2]
    env = gym.make("fishenv/MovingObstacles-v0")
    env.reset(seed=0)
    _, _, _, _, info = env.step(env.action_space.sample())
    slots = len(info["obstacle_distances"])
    for name, _, length in block[1:]:
        assert info[name].shape == (slots, length)
    envs = gym.make_vec(
        "fishenv/MovingObstacles-v0", num_envs=2, vectorization_mode="vector_entry_point"
    )
    envs.reset(seed=0)
    _, _, _, _, vinfo = envs.step(np.zeros((2, 2), dtype=np.float32))
    for name, _, length in block[1:]:
        assert vinfo[name].shape == (2, slots, length)
    envs.close()
