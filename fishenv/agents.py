"""Reference agents, written in Rust, acting through the env's normalised action space: NMPC,
Pure Pursuit and DWA, and MLP, a learned policy (DAgger from NMPC) with shipped weights.

Every agent has the same API, so the evaluation harness treats it like a learned policy:

* `agent.reset(env)`: size the work memory for `env` (after `env.reset()`), adopt defaults;
* `agent.act(env)`: the action (float32, shape (2,)) for the env's current situation;
* `agent.run_episode(env, seed=None)`: reset `env` and the agent and run one closed-loop
  episode entirely in Rust (no Python per step); returns a dict of numpy arrays.

`env` is what `gymnasium.make` returned, or its `unwrapped`.
"""

from __future__ import annotations

import json
import operator
import os
from collections.abc import Mapping
from importlib import resources
from typing import Any

import numpy as np

from fishenv import _core
from fishenv.envs import FishEnv


def _env_core(env: Any) -> Any:
    unwrapped = getattr(env, "unwrapped", env)
    if not isinstance(unwrapped, FishEnv):
        raise TypeError(
            f"`env` must be a fishenv environment (from gymnasium.make('fishenv/...')), "
            f"got {type(env).__name__}"
        )
    return unwrapped.core


def agent_kinds() -> list[dict[str, Any]]:
    """Every registered agent kind (the Rust registry, `rust/src/agents/registry.rs`), in
    order: `kind` (the one spelling `agent_keys` and the core take), `class` (its class in
    this module), `summary` and `takes_weights` (a learned policy, built from weights)."""
    return _core.agent_kinds()


def agent_keys(kind: str) -> dict[str, dict[str, Any]]:
    """Every keyword of the agent `kind` ("nmpc", "pure_pursuit", "dwa", "mlp", or any
    registered kind: `agent_kinds()`): `kind`, `unit`, `default`, `doc` and, for numbers, the
    allowed range (`low`, `high`, `low_inclusive`, `high_inclusive`), from the Rust table that
    also parses and validates them. An unknown kind is a `ValueError` listing the registered
    ones."""
    return _core.agent_keys(kind)


def nmpc_keys() -> dict[str, dict[str, Any]]:
    """`agent_keys("nmpc")` (kept as a name; prefer `agent_keys`)."""
    return agent_keys("nmpc")


def pure_pursuit_keys() -> dict[str, dict[str, Any]]:
    """`agent_keys("pure_pursuit")` (kept as a name; prefer `agent_keys`)."""
    return agent_keys("pure_pursuit")


def dwa_keys() -> dict[str, dict[str, Any]]:
    """`agent_keys("dwa")` (kept as a name; prefer `agent_keys`)."""
    return agent_keys("dwa")


def mlp_keys() -> dict[str, dict[str, Any]]:
    """`agent_keys("mlp")` (kept as a name; prefer `agent_keys`)."""
    return agent_keys("mlp")


class _RustAgent:
    """The shared shell over a Rust agent (`fishenv._core.AgentCore`)."""

    _kind = ""

    def __init__(self, **config: Any):
        self._core = _core.AgentCore(self._kind, config)

    def reset(self, env: Any) -> None:
        """Prepare for an episode on `env` (call after `env.reset()`)."""
        self._core.reset(_env_core(env))

    def act(self, env: Any) -> np.ndarray:
        """The normalised action (float32, shape (2,)) for the env's current situation."""
        return self._core.act(_env_core(env))

    def run_episode(
        self, env: Any, seed: int | None = None, max_steps: int | None = None
    ) -> dict[str, Any]:
        """Reset `env` (through its wrappers, as `env.reset(seed=seed)`) and the agent, run one
        closed-loop episode in Rust, return its record (a dict of numpy arrays)."""
        core = _env_core(env)
        if max_steps is not None:
            max_steps = operator.index(max_steps)
            if max_steps < 1:
                raise ValueError(f"invalid `max_steps`: must be >= 1 or None, got {max_steps}")
        env.reset(seed=seed)
        return self._core.run_episode(core, None, max_steps, False)

    def overlay(self, candidates: bool = False) -> dict[str, Any]:
        """What the last `act` intends, for `env.render()` (set `env.unwrapped.overlay =
        agent`) or `env.unwrapped.core.render(width, height, overlay)`: a dict of world-frame
        arrays (m), `plans` (a list of (N, 2): NMPC's predicted positions p_0 … p_Np, DWA's
        applied rollout), `candidates` (a list of (N, 2): with `candidates=True`, DWA's
        admissible rollouts, drawn faded; else empty), `markers` ((K, 2): Pure Pursuit's
        lookahead point) and `highlighted` ((M, 3) x, y, radius: the obstacles NMPC
        constrained, where it saw them). All empty before the first `act` after a reset, and
        for the MLP."""
        return self._core.overlay(bool(candidates))

    @property
    def last_solve(self) -> dict[str, Any]:
        """What the last `act` did: `status`, `iterations`, `solve_time` (s), `fallback`, and
        details. `iterations` is the agent's work: NMPC's SQP iterations, DWA's samples, Pure
        Pursuit's 1 (0 before the first `act`)."""
        return self._core.last_solve

    def __repr__(self) -> str:
        return f"{type(self).__name__}()"


class NMPC(_RustAgent):
    """Nonlinear MPC of the paper (Eq. 19–22), solved by SQP with clarabel for each QP.

    Minimises Σ_k Q‖p_k − p_ref‖² + W‖ṗ_k − ṗ_ref‖² + R‖a_k‖² + J_obs,k (Eq. 19–20) over Nc
    inputs held after Nc, predicted Np steps with the env's own model, subject to the
    acceleration bounds (Eq. 22) and a softened clearance constraint (fish centre to obstacle
    centre ≥ safety distance + margin). With no keywords, `reset` adopts the paper's settings
    for the scenario: Np = 5, Nc = 3 without obstacles, Np = 10, Nc = 3 with them, and the env's
    dt. `nmpc_keys()` describes every keyword (kind, unit, default, range).

    After each `act`, `last_solve` says what happened: `status` ("solved", "partial",
    "fallback_shifted_plan", "fallback_safe_action"), `qp_status` (clarabel's), SQP and QP
    iterations, `solve_time` (s), `max_slack` (m), `speed_slack` (m/s), `fallback`, and the
    disturbance predicted with: `current_estimate` (world frame, m/s) and `bias` (body frame,
    m/s²). A failed QP never becomes the action: the agent falls back to the shifted previous
    plan, then to braking.

    Water currents: `current_model="none"` (default) predicts with the model alone, the
    paper's controller; `"oracle"` adds the true current at the fish to Ẋ, Ẏ over the horizon;
    `"estimated"` is offset-free NMPC: a Kalman filter estimates a constant current (added to
    Ẋ, Ẏ) and body-acceleration bias (added to u̇, v̇; it absorbs damping and actuator
    mismatch) from the innovation of each measured state against its one-step prediction.
    Its noise model is `estimator_current_noise`, `estimator_bias_noise` (random-walk
    intensities) and `estimator_position_noise`, `estimator_speed_noise` (measurement standard
    deviations). When the scenario sets `max_speed`, the predicted speed through the water is
    kept below it by a soft constraint (one slack, priced like the clearance's).

    >>> import gymnasium as gym
    >>> import fishenv
    >>> from fishenv.agents import NMPC
    >>> env = gym.make("fishenv/SCurve-v0")
    >>> _ = env.reset(seed=0)
    >>> agent = NMPC()
    >>> agent.reset(env)
    >>> agent.horizons
    (5, 3, 0.02)
    >>> action = agent.act(env)
    >>> agent.last_solve["status"]
    'solved'
    """

    _kind = "nmpc"

    @property
    def predicted_trajectory(self) -> np.ndarray:
        """Predicted states [u, v, ψ, X, Y] of the last plan, shape (Np + 1, 5)."""
        return self._core.predicted_trajectory

    @property
    def horizons(self) -> tuple[int, int, float] | None:
        """(Np, Nc, T in s) in use, after `reset`."""
        return self._core.horizons

    @property
    def current_estimate(self) -> tuple[float, float]:
        """The world-frame current (c_x, c_y) in m/s the last `act` predicted with: the
        estimate for `current_model="estimated"`, the true current for "oracle", (0.0, 0.0)
        for "none" and before the first `act` (a reset clears it)."""
        return self._core.current_estimate


class PurePursuit(_RustAgent):
    """Pure Pursuit, the paper's tracking baseline; it knows nothing of obstacles.

    Lookahead L = k·V + L0 (paper: k = 0.1 s, L0 = 1 m) along the path from the fish's
    projection; pursuit-arc curvature κ = 2 sin α / L_d; desired world acceleration V²κ
    normal to the motion plus k_v (V_cmd − V) along it, V_cmd the reference speed plus k_s
    times the lag behind the time-indexed reference; the two body accelerations that give it
    are solved from the model. `pure_pursuit_keys()` describes the keywords.

    >>> import gymnasium as gym
    >>> import fishenv
    >>> from fishenv.agents import PurePursuit
    >>> episode = PurePursuit().run_episode(gym.make("fishenv/SCurve-v0"), seed=0)
    >>> episode["end_reason"]
    'goal'
    """

    _kind = "pure_pursuit"


class DWA(_RustAgent):
    """Dynamic Window Approach: sampled accelerations, simulated with the env's model.

    n × n accelerations (default 21 × 21) over the box |a| ≤ a_max, each held for the
    horizon (1 s) and simulated every `rollout_dt` (0.1 s); samples that come within the
    required clearance of an obstacle are discarded, the rest scored on distance to the
    time-indexed reference at t + T, heading, clearance and speed. When the fish stalls in
    front of an obstacle, the goal moves sideways for a while (the escape). `dwa_keys()`
    describes the keywords and the Rust docs give the cost. `current_model` ("none",
    "estimated" or "oracle", as NMPC's) lets the rollouts drift with a current.

    >>> import gymnasium as gym
    >>> import fishenv
    >>> from fishenv.agents import DWA
    >>> episode = DWA().run_episode(gym.make("fishenv/CircleObstacles-v0"), seed=0)
    >>> episode["end_reason"]
    'goal'
    """

    _kind = "dwa"

    @property
    def current_estimate(self) -> tuple[float, float]:
        """The world-frame current (m/s) the last `act`'s rollouts drifted with (see NMPC's)."""
        return self._core.current_estimate


#: The shipped learned policy: DAgger from NMPC (`python -m baselines.learning.dagger --ship`).
DEFAULT_POLICY = "dagger_nmpc.npz"


def load_weights(
    source: str | os.PathLike[str] | Mapping[str, Any] | None = None,
) -> tuple[tuple[list[tuple[np.ndarray, np.ndarray]], np.ndarray, np.ndarray, str], dict[str, Any]]:
    """((layers, feature_mean, feature_scale, output_frame), metadata) of an MLP policy file.

    `source`: a `.npz` path, the mapping `numpy.load` returns, or None for the shipped
    policy. The file holds `layer_{i}_weight` (out, in), `layer_{i}_bias` (out,) for
    i = 0, 1, …, `feature_mean`, `feature_scale` (real arrays, read as float32),
    `output_frame` ("body": the outputs are the normalised body accelerations; "path": √2 ×
    the outputs are the normalised acceleration in the path frame, turned into the body frame
    by the agent) and `metadata` (a JSON object: how it was made). Loaded with
    `allow_pickle=False`: no code runs.

    Errors name `weights`: a missing file is a `FileNotFoundError`; a file that is not an
    `.npz` archive of plain arrays (a directory, a truncated or garbage file, pickled object
    arrays), a missing or unknown array, a wrong shape or bad metadata JSON is a `ValueError`;
    an array of the wrong type (complex, object, strings) is a `TypeError`. The numbers
    themselves (finite, shapes that chain) are checked by the core, naming the array."""
    if source is None:
        with resources.as_file(resources.files("fishenv.policies") / DEFAULT_POLICY) as path:
            return load_weights(_read_npz(path))
    if not isinstance(source, Mapping):
        try:
            path = os.fspath(source)
        except TypeError:
            raise TypeError(
                "invalid `weights`: must be a path to a .npz file, a mapping of arrays or None, "
                f"got {type(source).__name__}"
            ) from None
        if not os.path.exists(path):
            raise FileNotFoundError(f"no MLP policy at {path!r} (`weights` must be a .npz file)")
        return load_weights(_read_npz(path))
    layers = []
    while f"layer_{len(layers)}_weight" in source:
        i = len(layers)
        if f"layer_{i}_bias" not in source:
            raise ValueError(f"invalid `weights`: layer_{i}_weight has no layer_{i}_bias")
        layers.append(
            (
                _real_array(source, f"layer_{i}_weight", 2),
                _real_array(source, f"layer_{i}_bias", 1),
            )
        )
    for key in ("feature_mean", "feature_scale"):
        if key not in source:
            raise ValueError(f"invalid `weights`: no `{key}` array")
    if not layers:
        raise ValueError("invalid `weights`: no `layer_0_weight` array")
    known = {f"layer_{i}_{part}" for i in range(len(layers)) for part in ("weight", "bias")}
    known |= {"feature_mean", "feature_scale", "output_frame", "metadata"}
    unknown = sorted(str(key) for key in source if key not in known)
    if unknown:
        raise ValueError(
            f"invalid `weights`: unknown array `{unknown[0]}` (the layers are "
            f"layer_0 … layer_{len(layers) - 1}; the others feature_mean, feature_scale, "
            "output_frame, metadata)"
        )
    metadata = _metadata(source["metadata"]) if "metadata" in source else {}
    frame = _text(source["output_frame"], "output_frame") if "output_frame" in source else "body"
    arrays = (
        layers,
        _real_array(source, "feature_mean", 1),
        _real_array(source, "feature_scale", 1),
        frame,
    )
    return arrays, metadata


def _read_npz(path: Any) -> dict[str, Any]:
    """Every array of the `.npz` file at `path`, read with `allow_pickle=False`; any failure
    to read it is a `ValueError` naming `weights` and the file."""
    name = os.fspath(path)
    if os.path.isdir(name):
        raise ValueError(f"invalid `weights`: {name!r} is a directory, not a .npz file")
    # Opened here, so that the file is closed whatever numpy raises.
    with open(name, "rb") as file:
        try:
            data = np.load(file, allow_pickle=False)
        except Exception as e:  # numpy raises OSError, ValueError, EOFError, BadZipFile, ...
            raise ValueError(
                f"invalid `weights`: {name!r} is not a readable .npz file ({_why(e)})"
            ) from e
        if not isinstance(data, np.lib.npyio.NpzFile):
            raise ValueError(
                f"invalid `weights`: {name!r} holds a single array (.npy), not a .npz archive "
                "of the policy's arrays"
            )
        with data:
            return _members(data, name)


def _members(data: Any, name: str) -> dict[str, Any]:
    if not data.files:
        raise ValueError(f"invalid `weights`: {name!r} holds no arrays")
    arrays = {}
    for key in data.files:
        try:
            arrays[key] = data[key]
        except Exception as e:  # a truncated member, a pickled object array, ...
            raise ValueError(
                f"invalid `weights`: cannot read array `{key}` of {name!r} ({_why(e)})"
            ) from e
        if not isinstance(arrays[key], np.ndarray):  # a member that is no .npy
            raise ValueError(f"invalid `weights`: `{key}` of {name!r} is not a numpy array")
    return arrays


def _why(error: BaseException) -> str:
    if "allow_pickle" in str(error):
        return "it holds pickled objects, which are not loaded"
    return f"{type(error).__name__}: {error}"


def _real_array(source: Mapping[str, Any], key: str, ndim: int) -> np.ndarray:
    """`source[key]` as a C-contiguous float32 array of `ndim` dimensions: a `TypeError` for
    an array that is not of real numbers (complex, object, strings, bools), a `ValueError`
    for another shape, each naming `weights` and the array."""
    value = source[key]
    try:
        array = np.asarray(value)
    except Exception as e:  # ragged nested lists, ...
        raise ValueError(f"invalid `weights`: `{key}` is not an array ({_why(e)})") from e
    if array.dtype.kind not in "fiu":
        what = "complex" if array.dtype.kind == "c" else f"dtype {array.dtype}"
        raise TypeError(f"invalid `weights`: `{key}` must be an array of real numbers, got {what}")
    if array.ndim != ndim:
        shape = "(out, in)" if ndim == 2 else "(n,)"
        raise ValueError(
            f"invalid `weights`: `{key}` must be a {ndim}-d array {shape}, got shape {array.shape}"
        )
    with np.errstate(over="ignore"):  # a float64 beyond float32 becomes inf: refused as such
        return np.ascontiguousarray(array, dtype=np.float32)


def _text(value: Any, key: str) -> str:
    array = np.asarray(value)
    if array.ndim != 0 or array.dtype.kind not in "US":
        raise ValueError(
            f"invalid `weights`: `{key}` must be a string, got an array of dtype {array.dtype} "
            f"and shape {array.shape}"
        )
    item = array.item()
    return item.decode("utf-8", "replace") if isinstance(item, bytes) else str(item)


def _metadata(value: Any) -> dict[str, Any]:
    text = _text(value, "metadata")
    try:
        metadata = json.loads(text)
    except json.JSONDecodeError as e:
        raise ValueError(f"invalid `weights`: `metadata` is not JSON ({e})") from e
    if not isinstance(metadata, dict):
        raise ValueError(
            f"invalid `weights`: `metadata` must be a JSON object, got {type(metadata).__name__}"
        )
    return metadata


class MLP(_RustAgent):
    """A learned policy: a small tanh MLP, evaluated in Rust (no torch), on features built
    from the env's situation; by default the shipped DAgger-from-NMPC policy.

    The features (`feature_names()`, 60) are the env's 29-entry observation; the current and
    body-acceleration bias the agent predicts with in its body frame (m/s, m/s²; from the
    offset-free NMPC's estimator with `current_model="estimated"`, the default; "oracle": the
    true current; "none": zeros); the sampling time T (s); each observed obstacle's gap to
    its required clearance (m) and closing speed (m/s); and the ground velocity, reference
    points, obstacle centres and current in the path frame (`fishenv/_core`'s Rust docs,
    `agents::mlp`, give the table). Each hidden layer is tanh, the output tanh; with
    `output_frame="path"` the agent turns the output from the path frame into the body
    frame. `weights`: a `.npz` file written by
    `baselines.learning.dagger` (see `load_weights`), or None for the shipped one;
    `metadata` says how it was trained.

    >>> import gymnasium as gym
    >>> import fishenv
    >>> from fishenv.agents import MLP
    >>> episode = MLP().run_episode(gym.make("fishenv/SCurve-v0"), seed=0)
    >>> episode["end_reason"]
    'goal'
    """

    _kind = "mlp"

    def __init__(
        self, weights: str | os.PathLike[str] | Mapping[str, Any] | None = None, **config: Any
    ):
        arrays, self.metadata = load_weights(weights)
        self._core = _core.AgentCore(self._kind, config, arrays)

    @staticmethod
    def feature_names() -> list[str]:
        """The features' names, in index order."""
        return _core.mlp_feature_names()

    @property
    def current_estimate(self) -> tuple[float, float]:
        """The world-frame current (m/s) the last `act`'s features held (see NMPC's)."""
        return self._core.current_estimate


#: Agent names accepted by the evaluation harness.
AGENTS: dict[str, type[_RustAgent]] = {"nmpc": NMPC, "pp": PurePursuit, "dwa": DWA, "mlp": MLP}


def _register_classes() -> None:
    """A class for every registered kind that has no hand-written one above (those carry the
    long docstrings and kind-specific properties): the registry is the list of agents."""
    for spec in _core.agent_kinds():
        existing = globals().get(spec["class"])
        if existing is not None:
            if getattr(existing, "_kind", None) != spec["kind"]:
                raise RuntimeError(
                    f"fishenv.agents.{spec['class']} is not the class of kind {spec['kind']!r}"
                )
            continue
        if spec["takes_weights"]:
            continue  # a learned policy needs a loader of its own, as MLP has
        doc = f"{spec['summary']}.\n\n`agent_keys({spec['kind']!r})` describes its keywords."
        globals()[spec["class"]] = type(
            spec["class"],
            (_RustAgent,),
            {"_kind": spec["kind"], "__doc__": doc, "__module__": __name__},
        )


_register_classes()
