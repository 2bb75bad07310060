"""Bad inputs are refused naming what is wrong (issue 30, items 7, 9–12): MLP weights files,
patrol waypoints, a drawable `max_speed`, `current_at`'s points, and numbers in messages."""

from __future__ import annotations

import json
import re
import zipfile

import gymnasium as gym
import numpy as np
import pytest

import fishenv
from fishenv.agents import MLP, load_weights


def _arrays() -> dict[str, np.ndarray]:
    """The shipped policy's arrays, as `numpy.load` gives them."""
    from importlib import resources

    with resources.as_file(resources.files("fishenv.policies") / "dagger_nmpc.npz") as path:
        with np.load(path, allow_pickle=False) as data:
            return dict(data)


def _refused(weights, error=ValueError, *needles: str):
    with pytest.raises(error) as caught:
        MLP(weights)
    text = str(caught.value)
    assert "`weights" in text, text
    for needle in needles:
        assert needle in text, text
    return text


# --- 7: weights files ------------------------------------------------------------------------


def test_a_weights_directory_or_unreadable_file_is_a_value_error_naming_weights(tmp_path):
    _refused(tmp_path, ValueError, "is a directory")
    garbage = tmp_path / "garbage.npz"
    garbage.write_bytes(b"\x00\x01 this is no zip archive at all" * 10)
    _refused(garbage, ValueError, "not a readable .npz file")
    empty = tmp_path / "empty.npz"
    empty.write_bytes(b"")
    _refused(empty, ValueError, "not a readable .npz file")
    # A real archive cut short.
    good = tmp_path / "good.npz"
    np.savez(good, **_arrays())
    truncated = tmp_path / "truncated.npz"
    truncated.write_bytes(good.read_bytes()[: good.stat().st_size // 2])
    _refused(truncated, ValueError, "weights")
    # A zip whose members are not arrays, and one with no members.
    not_arrays = tmp_path / "not_arrays.npz"
    with zipfile.ZipFile(not_arrays, "w") as z:
        z.writestr("readme.txt", "hello")
    _refused(not_arrays, ValueError, "readme")
    no_members = tmp_path / "no_members.npz"
    with zipfile.ZipFile(no_members, "w"):
        pass
    _refused(no_members, ValueError, "holds no arrays")
    # A single .npy array is not an archive.
    single = tmp_path / "single.npy"
    np.save(single, np.zeros(3))
    _refused(single, ValueError, ".npy")
    with pytest.raises(FileNotFoundError, match="`weights`"):
        MLP(tmp_path / "missing.npz")
    with pytest.raises(TypeError, match="`weights`"):
        MLP(3.5)


def test_pickled_object_arrays_are_refused_not_loaded(tmp_path):
    path = tmp_path / "pickled.npz"
    np.savez(path, **{**_arrays(), "feature_mean": np.array([object()] * 60, dtype=object)})
    _refused(path, ValueError, "feature_mean", "pickled")
    # An object array handed in a mapping is a TypeError naming the array.
    _refused(
        {**_arrays(), "feature_mean": np.array([1.0] * 60, dtype=object)},
        TypeError,
        "feature_mean",
    )


def test_bad_metadata_and_output_frame_name_the_array(tmp_path):
    _refused({**_arrays(), "metadata": np.array("{not json")}, ValueError, "`metadata`", "JSON")
    _refused({**_arrays(), "metadata": np.array(json.dumps([1, 2]))}, ValueError, "`metadata`")
    _refused({**_arrays(), "metadata": np.zeros(3)}, ValueError, "`metadata`")
    _refused({**_arrays(), "output_frame": np.zeros(2)}, ValueError, "output_frame")
    _refused({**_arrays(), "output_frame": np.array("world")}, ValueError, "output_frame")
    _refused({**_arrays(), "layer_7_bias": np.zeros(2)}, ValueError, "layer_7_bias")
    # Written to a file, the same.
    path = tmp_path / "bad_metadata.npz"
    np.savez(path, **{**_arrays(), "metadata": np.array("{")})
    _refused(path, ValueError, "`metadata`")


def test_complex_arrays_are_type_errors_not_truncated():
    arrays = _arrays()
    for key in ("layer_0_weight", "layer_1_bias", "feature_mean", "feature_scale"):
        complex_ = arrays[key].astype(np.complex128) + 1j
        _refused({**arrays, key: complex_}, TypeError, key, "complex")
    # The core itself refuses a complex bias instead of dropping its imaginary part.
    (layers, mean, scale, frame), _ = load_weights()
    bad = [(w, b) for w, b in layers]
    bad[0] = (bad[0][0], bad[0][1].astype(np.complex64))
    with pytest.raises(TypeError, match=r"weights\.layers\[0\]\.bias"):
        fishenv._core.AgentCore("mlp", {}, (bad, mean, scale, frame))
    with pytest.raises(TypeError, match=r"weights\.feature_mean"):
        fishenv._core.AgentCore("mlp", {}, (layers, mean.astype(np.complex64), scale, frame))


def test_non_finite_numbers_and_wrong_shapes_name_the_array():
    arrays = _arrays()
    bias = arrays["layer_2_bias"].copy()
    bias[1] = np.nan
    text = _refused({**arrays, "layer_2_bias": bias}, ValueError, "weights.layers[2].bias")
    assert "weight`" not in text
    weight = arrays["layer_1_weight"].copy()
    weight[3, 4] = np.inf
    _refused({**arrays, "layer_1_weight": weight}, ValueError, "weights.layers[1].weight", "finite")
    huge = arrays["feature_mean"].astype(np.float64)
    huge[0] = 1e300  # beyond float32: inf, refused as such
    _refused({**arrays, "feature_mean": huge}, ValueError, "weights.feature_mean", "finite")
    _refused({**arrays, "layer_0_weight": arrays["layer_0_weight"][0]}, ValueError, "2-d")
    _refused({**arrays, "layer_0_bias": arrays["layer_0_bias"][:, None]}, ValueError, "1-d")
    _refused({**arrays, "feature_scale": arrays["feature_scale"][:10]}, ValueError, "60")
    _refused({**arrays, "layer_0_weight": [[1.0, 2.0], [3.0]]}, ValueError, "layer_0_weight")
    # Integer arrays are real numbers: accepted (then checked by shape like any other).
    ints = {**arrays, "feature_scale": np.ones(60, np.int64)}
    MLP(ints)


# --- 9: patrol waypoints ---------------------------------------------------------------------


@pytest.mark.parametrize(
    ("waypoints", "needle"),
    [
        ([], "at least 2 points"),
        ([[0.0, 0.0]], "at least 2 points"),
        ([[0.0, 0.0], [float("nan"), 1.0]], "point 1 must be finite"),
        ([[float("nan"), 0.0], [1.0, 1.0]], "point 0 must be finite"),
        ([[0.0, 0.0], [1e5, 0.0]], "point 1"),
        ([[1.0, 1.0], [1.0, 1.0]], "the same point"),
    ],
)
def test_a_bad_patrol_names_its_waypoints(waypoints, needle):
    with pytest.raises(ValueError) as caught:
        gym.make(
            "fishenv/SCurve-v0",
            obstacles=[[5.0, 5.0, 0.1], {"waypoints": waypoints, "speed": 0.1, "radius": 0.2}],
        )
    text = str(caught.value)
    assert "`obstacles[1].waypoints`" in text and needle in text, text
    assert "centre" not in text, text


# --- 10: a drawable max_speed ----------------------------------------------------------------


def test_max_speed_may_be_a_range_drawn_at_reset_and_reported():
    env = gym.make("fishenv/SCurve-v0", max_speed=[0.5, 1.0])
    assert env.unwrapped.core.config()["max_speed"] == [0.5, 1.0]
    drawn = set()
    for seed in range(5):
        _, info = env.reset(seed=seed)
        limit = info["water"]["max_speed"]
        assert 0.5 <= limit < 1.0
        drawn.add(limit)
        for _ in range(50):
            env.step(np.ones(2, np.float32))
        u, v = env.unwrapped.core.state[:2]
        assert np.hypot(u, v) <= limit * (1 + 1e-12)
    assert len(drawn) == 5
    _, again = env.reset(seed=3)
    assert again["water"]["max_speed"] in drawn  # the seed fixes the draw
    with pytest.raises(ValueError, match="`max_speed`.*low <= high"):
        gym.make("fishenv/SCurve-v0", max_speed=[1.0, 0.5])
    with pytest.raises(ValueError, match="`max_speed`"):
        gym.make("fishenv/SCurve-v0", max_speed=[0.0, 0.5])
    with pytest.raises(TypeError, match="`max_speed`"):
        gym.make("fishenv/SCurve-v0", max_speed="fast")
    # None stays unbounded; a fixed number is reported as it is.
    _, info = gym.make("fishenv/MovingObstacles-v0", max_speed=None).reset(seed=0)
    assert "water" not in info or info["water"]["max_speed"] is None
    _, info = gym.make("fishenv/SCurve-v0", max_speed=0.7).reset(seed=0)
    assert info["water"]["max_speed"] == 0.7
    assert fishenv.config_keys()["max_speed"]["kind"] == "real, [low, high] or None"


def test_a_drawn_max_speed_keeps_the_other_water_draws():
    current = [{"kind": "uniform", "speed": [0.0, 0.3], "direction": [-3.0, 3.0]}]
    fixed = gym.make("fishenv/SCurve-v0", current=current, max_speed=1.0)
    ranged = gym.make("fishenv/SCurve-v0", current=current, max_speed=[0.9, 1.1])
    _, a = fixed.reset(seed=4)
    _, b = ranged.reset(seed=4)
    assert a["water"]["current"] == b["water"]["current"]


# --- 11: current_at's points -----------------------------------------------------------------


def test_current_at_reads_points_as_world_to_pixel_does():
    env = fishenv.FishEnv("SCurve", current=[{"kind": "uniform", "speed": 0.2, "direction": 0}])
    env.reset(seed=0)
    core = env.core
    want = core.current_at(np.array([[0.0, 0.0], [1.0, 2.0]]))
    for points in (
        [[0, 0], [1, 2]],
        ((0.0, 0.0), (1.0, 2.0)),
        np.array([[0, 0], [1, 2]], np.float32),
        np.array([[0, 0], [1, 2]], np.int64),
    ):
        np.testing.assert_array_equal(core.current_at(points), want)
    assert core.current_at([]).shape == (0, 2)
    for bad in ([1.0, 2.0], np.zeros((2, 3)), np.zeros((2, 2, 2))):
        with pytest.raises(ValueError, match="`points`"):
            core.current_at(bad)
    for bad in ("ab", [[1j, 0.0]], None):
        with pytest.raises((TypeError, ValueError), match="`points`"):
            core.current_at(bad)


# --- 12: numbers in messages -----------------------------------------------------------------


def _long_number(text: str) -> str | None:
    match = re.search(r"\d[\d.]{24,}", text)
    return match.group(0) if match else None


@pytest.mark.parametrize(
    ("env_id", "keywords", "needle"),
    [
        ("fishenv/RandomTrack-v0", {"track_max_curvature": 5e-324}, "5e-324"),
        ("fishenv/SCurve-v0", {"dt": 1e300}, "1e300"),
        ("fishenv/SCurve-v0", {"speed": 5e-324}, "5e-324"),
        ("fishenv/SCurve-v0", {"max_speed": [1e300, 2e300]}, "1e300"),
        ("fishenv/SCurve-v0", {"damping": [[0.5, 1e-30], 0.0]}, "1e-30"),
        ("fishenv/SCurve-v0", {"obstacles": [[0.0, 0.0, 1e200]]}, "1e200"),
    ],
)
def test_numbers_in_errors_are_printed_readably(env_id, keywords, needle):
    with pytest.raises(ValueError) as caught:
        gym.make(env_id, **keywords)
    text = str(caught.value)
    assert _long_number(text) is None, text
    assert needle in text, text


def test_ranges_in_errors_print_large_bounds_readably():
    with pytest.raises(ValueError) as caught:
        fishenv.agents.NMPC(slack_weight=-1.0)
    assert "[0, 1e12]" in str(caught.value)  # not [0, 1000000000000]


@pytest.mark.parametrize(
    "keyword", ["obstacle_count", "obstacle_radius_range", "obstacle_speed_range"]
)
def test_random_obstacle_keywords_on_a_fixed_path_name_the_keyword_given(keyword):
    """Issue 30 item 8: the refusal names what the caller wrote, not obstacle_count."""
    value = [1, 2] if keyword == "obstacle_count" else [0.1, 0.2]
    with pytest.raises(ValueError) as caught:
        gym.make("fishenv/Track-v0", **{keyword: value})
    assert str(caught.value).startswith(f"invalid `{keyword}`: only random tracks"), caught.value


@pytest.mark.parametrize("size", [(-1, 64), (64, -480), (2**40, 64)])
def test_a_negative_or_huge_frame_size_names_width_and_height(size):
    env = gym.make("fishenv/SCurve-v0")
    env.reset(seed=0)
    with pytest.raises(ValueError, match="`width`/`height`: must be in \\[16, 4096\\]"):
        env.unwrapped.core.render(*size)
