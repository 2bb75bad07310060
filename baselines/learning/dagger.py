"""DAgger from the NMPC expert: an MLP that tracks and avoids (pip install "fishenv[dagger]").

    python -m baselines.learning.dagger [--iterations 10] [--episodes 192] [--epochs 12]
                                        [--hidden 128 128] [--seed 0] [--threads 2]
                                        [--out results/dagger] [--ship] [--no-progress]

DAgger (Ross, Gordon & Bagnell 2011): iteration 0 records the expert's own episodes; each
later iteration rolls out the current learner, has the expert label every state it visits
with the action it would take there, adds those pairs to the data set and retrains on all of
it (warm-started, weighted MSE). The rollouts and the labels run in Rust over `--threads`
threads (`fishenv._core.imitation_rollouts`). The expert (`EXPERT`) is NMPC with the
active-set QP run to convergence, the offset-free estimate, a 1 s horizon, a 10 cm wider
berth and a stronger Eq. 19 repulsion; the learner is `fishenv.agents.MLP`.

The expert's labels near an obstacle are the hard part: NMPC may pass it on either side,
and which one depends on its own last plan. When the learner drives, that plan is not the
state's, the labels flip between the two detours from step to step, and a regression
averages them into a collision. So after iteration 0 the expert takes over the encounters
(any obstacle within `--near-gap` of its clearance; HG-DAgger's interventions, Kelly et al.
2019) with a probability that decays by `--beta-near-decay` per iteration, while the learner
drives everywhere else: each detour's labels come from one committed plan, and the
learner's own detours are labelled ever more as it takes them over.

The episodes come from `TRAINING_MIX`: random tracks with 0–3 obstacles at the paper's two
sampling times (0.05 s and 0.02 s), tracks with more and larger obstacles, tighter tracks,
and tracks in a uniform current of up to 0.3 m/s from any direction. Episode j of an
iteration uses mix entry j mod len(mix) and seed 10⁶ (`--seed` + 1) + 10⁴ iteration + j,
disjoint from the held-out seeds. After every iteration the learner alone runs the
`--curve-seeds` tracks (RandomTrack-v0, default 10000–10049, never trained on): success,
collisions and RMS distance to the reference per iteration go to `curve.csv`, `curve.json`
and `learning_curve.png`. The final policy is `policy.npz` (float32 arrays, its output frame
and a JSON `metadata` entry; `fishenv.agents.MLP` loads it); `--ship` also writes it to
`fishenv/policies/dagger_nmpc.npz`, the default `MLP()`. Deterministic for a seed on one
machine (Rust rollouts independent of the thread count; torch on a fixed number of threads).
"""

from __future__ import annotations

import argparse
import csv
import json
import platform
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

import fishenv
from baselines.harness.cli import json_object, positive
from baselines.learning.bc import build_mlp
from fishenv import _core
from fishenv.agents import MLP

#: The line printed or raised when torch is missing.
INSTALL_HINT = 'baselines.learning.dagger needs torch: pip install "fishenv[dagger]"'

#: The expert: NMPC with the active-set QP run to convergence, offset-free.
EXPERT: dict[str, Any] = {
    "qp_solver": "active_set",
    "sqp_iterations": 15,
    "sqp_tolerance": 1e-3,
    "current_model": "estimated",
    # A wider berth than NMPC's own 2 cm, and a longer horizon (1 s at dt = 0.05 s) that
    # starts the detour earlier and more gently: the learner's small errors then stay clear.
    "clearance_margin": 0.1,
    "prediction_horizon": 20,
    # A stronger Eq. 19 repulsion: the detour becomes a smoother function of the geometry
    # (its labels' regression error near obstacles halves), at some tracking error.
    "obstacle_weight": 2.0,
}

_UNIFORM_CURRENT = [{"kind": "uniform", "speed": [0.0, 0.3], "direction": [0.0, 6.283185307179586]}]

#: (env id, keywords) of the training episodes, used in turn.
TRAINING_MIX: list[tuple[str, dict[str, Any]]] = [
    ("fishenv/RandomTrack-v0", {}),
    ("fishenv/RandomTrack-v0", {"dt": 0.02}),
    ("fishenv/RandomTrack-v0", {"obstacle_count": [2, 5], "obstacle_radius_range": [0.1, 0.4]}),
    ("fishenv/RandomTrack-v0", {"current": _UNIFORM_CURRENT, "max_speed": 1.0}),
    ("fishenv/RandomTrack-v0", {"dt": 0.02, "current": _UNIFORM_CURRENT, "max_speed": 1.0}),
    (
        "fishenv/RandomTrack-v0",
        {"track_segment_length": 1.5, "track_max_turn": 1.6, "obstacle_count": [0, 2]},
    ),
    # Tight turns against a current: where the fish swims backwards through the water.
    (
        "fishenv/RandomTrack-v0",
        {
            "dt": 0.02,
            "track_segment_length": 1.5,
            "track_max_turn": 1.6,
            "obstacle_count": [0, 1],
            "current": _UNIFORM_CURRENT,
            "max_speed": 1.0,
        },
    ),
]

#: Held-out tracks of the learning curve (RandomTrack-v0 seeds; training seeds stay below).
DEFAULT_CURVE_SEEDS = list(range(10_000, 10_050))

#: Indices of the obstacle gap features (`obstacle_k_gap`), from the Rust feature table.
GAP_FEATURES = [i for i, name in enumerate(MLP.feature_names()) if name.endswith("_gap")]

#: Where `--ship` writes the policy.
SHIPPED = Path(__file__).resolve().parents[2] / "fishenv" / "policies" / "dagger_nmpc.npz"


def _require_torch() -> Any:
    try:
        import torch
    except ImportError:
        raise ImportError(INSTALL_HINT) from None
    return torch


def training_seed(seed: int, iteration: int, episode: int) -> int:
    """The env seed of `episode` in `iteration`: 10⁶ (seed + 1) + 10⁴ iteration + episode,
    disjoint from the held-out seeds (`DEFAULT_CURVE_SEEDS`, 20000–20049) for every seed."""
    return 1_000_000 * (seed + 1) + 10_000 * iteration + episode


def make_cores(specs: Sequence[tuple[str, dict[str, Any]]]) -> list[Any]:
    """One Rust env core per (id, keywords)."""
    return [gym.make(env_id, **kwargs).unwrapped.core for env_id, kwargs in specs]


def collect(
    cores: list[Any],
    seeds: list[int],
    learner: MLP | None,
    beta: float,
    *,
    label: bool = True,
    mix_seed: int = 0,
    threads: int = 1,
    expert: dict[str, Any] | None = None,
    beta_near: float | None = None,
    near_gap: float = 0.0,
) -> dict[str, Any]:
    """`fishenv._core.imitation_rollouts` with `expert` (default `EXPERT`) labelling (if
    `label`)."""
    return _core.imitation_rollouts(
        cores,
        seeds,
        None if learner is None else learner._core,
        (EXPERT if expert is None else expert) if label else None,
        beta,
        mix_seed,
        None,
        threads,
        beta_near=beta_near,
        near_gap=near_gap,
    )


def outcome(record: dict[str, Any]) -> dict[str, float]:
    """Success, collision and lost-track rates, RMS and max errors of a batch of episodes."""
    reasons = record["end_reason"]
    n = len(reasons)
    return {
        "episodes": n,
        "success": sum(r == "goal" for r in reasons) / n,
        "collisions": sum(r == "collision" for r in reasons),
        "lost_track": sum(r == "lost_track" for r in reasons),
        "rms_tracking_error": float(np.mean(record["rms_tracking_error"])),
        "max_cross_track_error": float(np.max(record["max_cross_track_error"])),
        "safety_violations": int(np.sum(record["safety_violations"])),
    }


def path_frame_targets(features: np.ndarray, actions: np.ndarray) -> np.ndarray:
    """The body-frame actions turned into the path frame by the heading error (features 2,
    3: its sine and cosine), over √2: what a network with `output_frame="path"` outputs."""
    sin, cos = features[:, 2], features[:, 3]
    x, y = actions[:, 0], actions[:, 1]
    return (np.stack([cos * x - sin * y, sin * x + cos * y], axis=1) / np.sqrt(2)).astype(
        np.float32
    )


def fit(
    features: np.ndarray,
    actions: np.ndarray,
    *,
    hidden: Sequence[int],
    epochs: int,
    lr: float,
    batch_size: int,
    seed: int,
    threads: int,
    near_weight: float = 0.0,
    init: dict[str, Any] | None = None,
) -> tuple[dict[str, np.ndarray], list[float]]:
    """Fits the tanh MLP by MSE with Adam (a cosine learning-rate decay over `epochs`) to the
    expert's actions in the path frame (`path_frame_targets`: the network's job is then the
    same whatever the fish's heading, which the expert does not steer);
    returns the arrays `MLP` loads and the mean loss per epoch. A sample within 0.5 m of an
    obstacle's required clearance weighs 1 + `near_weight` (the detours are a small share of
    the steps but all of the risk). `init` (a previous result) warm-starts the weights; the
    normalisation is always the data's."""
    torch = _require_torch()
    torch.manual_seed(seed)
    torch.set_num_threads(threads)
    mean = features.mean(axis=0).astype(np.float32)
    # Constant entries (flags, padding, a single dt) would divide by zero.
    scale = np.maximum(features.std(axis=0), 1e-2).astype(np.float32)
    x = torch.from_numpy((features - mean) / scale)
    y = torch.from_numpy(path_frame_targets(features, actions))
    gaps = features[:, GAP_FEATURES].min(axis=1)
    w = torch.from_numpy((1.0 + near_weight * (gaps < 0.5)).astype(np.float32))
    w = w / w.mean()
    model = build_mlp(torch, x.shape[1], hidden, 2)
    linear = [m for m in model if isinstance(m, torch.nn.Linear)]
    if init is not None and sum(k.endswith("_weight") for k in init) == len(linear):
        with torch.no_grad():
            for i, m in enumerate(linear):
                if tuple(m.weight.shape) == init[f"layer_{i}_weight"].shape:
                    m.weight.copy_(torch.from_numpy(init[f"layer_{i}_weight"]))
                    m.bias.copy_(torch.from_numpy(init[f"layer_{i}_bias"]))
    optimiser = torch.optim.Adam(model.parameters(), lr=lr)
    steps = epochs * ((len(x) + batch_size - 1) // batch_size)
    schedule = torch.optim.lr_scheduler.CosineAnnealingLR(optimiser, steps, eta_min=lr * 0.02)
    generator = torch.Generator().manual_seed(seed)
    losses = []
    for _ in range(epochs):
        order = torch.randperm(len(x), generator=generator)
        total = 0.0
        for start in range(0, len(x), batch_size):
            batch = order[start : start + batch_size]
            loss = (w[batch, None] * (model(x[batch]) - y[batch]) ** 2).mean()
            optimiser.zero_grad()
            loss.backward()
            optimiser.step()
            schedule.step()
            total += loss.item() * len(batch)
        losses.append(total / len(x))
    arrays: dict[str, np.ndarray] = {}
    for i, m in enumerate(linear):
        arrays[f"layer_{i}_weight"] = m.weight.detach().numpy().astype(np.float32)
        arrays[f"layer_{i}_bias"] = m.bias.detach().numpy().astype(np.float32)
    arrays["feature_mean"] = mean
    arrays["feature_scale"] = scale
    arrays["output_frame"] = np.array("path")
    return arrays, losses


def save_policy(path: Path, arrays: dict[str, np.ndarray], metadata: dict[str, Any]) -> Path:
    """Writes the arrays and the JSON metadata as an uncompressed `.npz`."""
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez(path, **arrays, metadata=np.array(json.dumps(metadata, sort_keys=True)))
    return path


def plot_curve(curve: list[dict[str, Any]], path: Path) -> Path | None:
    """The learning curve: success and collision rate, and RMS error, per iteration."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return None
    it = [row["iteration"] for row in curve]
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(9, 3.4))
    ax1.plot(it, [row["success"] for row in curve], "o-", label="success")
    ax1.plot(it, [row["collisions"] / row["episodes"] for row in curve], "s-", label="collisions")
    ax1.set_xlabel("DAgger iteration")
    ax1.set_ylabel("rate on held-out tracks")
    ax1.set_ylim(-0.02, 1.02)
    ax1.legend()
    ax2.plot(it, [row["rms_tracking_error"] for row in curve], "o-", color="C2")
    ax2.set_xlabel("DAgger iteration")
    ax2.set_ylabel("mean RMS distance to p_ref (m)")
    ax2.set_yscale("log")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def run(args: argparse.Namespace, progress: Callable[[str], None] = print) -> dict[str, Any]:
    """The DAgger loop of the module docs; returns the final arrays, curve and metadata."""
    _require_torch()
    started = time.perf_counter()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    curve_cores = make_cores([("fishenv/RandomTrack-v0", {})] * len(args.curve_seeds))
    data_x: list[np.ndarray] = []
    data_y: list[np.ndarray] = []
    arrays: dict[str, Any] | None = None
    learner: MLP | None = None
    curve: list[dict[str, Any]] = []
    bar = None
    if not args.no_progress:
        try:
            from tqdm import tqdm

            bar = tqdm(total=args.iterations + 1, desc="DAgger", unit="iteration")
        except ImportError:
            bar = None
    expert = {**EXPERT, **args.expert_kwargs}
    specs = [TRAINING_MIX[j % len(TRAINING_MIX)] for j in range(args.episodes)]
    cores = make_cores(specs)
    for iteration in range(args.iterations + 1):
        seeds = [training_seed(args.seed, iteration, j) for j in range(args.episodes)]
        # Iteration 0: the expert's own episodes. Then the learner drives (β = DECAY^i, 0 by
        # default) except in encounters (an obstacle within --near-gap of its clearance),
        # where the expert takes over with probability β_near = NEAR_DECAY^(i − 1): a detour's
        # labels then come from one committed plan, and the learner's own detours are
        # labelled ever more as it takes them over.
        beta = args.beta_decay**iteration
        beta_near = 1.0 if iteration == 0 else args.beta_near_decay ** (iteration - 1)
        t0 = time.perf_counter()
        record = collect(
            cores,
            seeds,
            learner,
            beta,
            mix_seed=args.seed,
            threads=args.threads,
            expert=expert,
            beta_near=beta_near,
            near_gap=args.near_gap,
        )
        rollout_s = time.perf_counter() - t0
        data_x.append(record["features"])
        data_y.append(record["expert_actions"])
        x, y = np.concatenate(data_x), np.concatenate(data_y)
        t0 = time.perf_counter()
        arrays, losses = fit(
            x,
            y,
            hidden=args.hidden,
            epochs=args.epochs,
            lr=args.lr,
            batch_size=args.batch_size,
            seed=args.seed + iteration,
            threads=args.torch_threads,
            near_weight=args.near_weight,
            init=arrays,
        )
        fit_s = time.perf_counter() - t0
        learner = MLP(arrays)
        held_out = collect(
            curve_cores, list(args.curve_seeds), learner, 0.0, label=False, threads=args.threads
        )
        row = {
            "iteration": iteration,
            "samples": len(x),
            "rollout_outcome": outcome(record)["success"],
            "loss": losses[-1],
            **outcome(held_out),
            "rollout_seconds": rollout_s,
            "fit_seconds": fit_s,
        }
        curve.append(row)
        message = (
            f"iteration {iteration}: {len(x)} samples, loss {losses[-1]:.5f}; held-out success "
            f"{row['success']:.2f}, collisions {row['collisions']}, RMS e_ref "
            f"{row['rms_tracking_error']:.4f} m"
        )
        if bar is not None:
            bar.set_postfix_str(message.split(": ", 1)[1])
            bar.update(1)
        else:
            progress(message)
    if bar is not None:
        bar.close()
    assert arrays is not None
    metadata = {
        "algorithm": "DAgger, MSE on the expert's actions",
        "beta": f"{args.beta_decay} ** iteration",
        "beta_near": f"{args.beta_near_decay} ** (iteration - 1) within {args.near_gap} m",
        "expert": {"agent": "nmpc", **expert},
        "training_mix": [{"id": i, "kwargs": k} for i, k in TRAINING_MIX],
        "features": MLP.feature_names(),
        "hidden": list(args.hidden),
        "iterations": args.iterations,
        "episodes_per_iteration": args.episodes,
        "epochs": args.epochs,
        "lr": args.lr,
        "batch_size": args.batch_size,
        "near_weight": args.near_weight,
        "seed": args.seed,
        "threads": args.threads,
        "torch_threads": args.torch_threads,
        "samples": int(sum(len(a) for a in data_x)),
        "curve_seeds": [int(s) for s in args.curve_seeds],
        "command": "python -m baselines.learning.dagger " + " ".join(sys.argv[1:]),
        "fishenv": fishenv.__version__,
        "python": platform.python_version(),
        "seconds": time.perf_counter() - started,
    }
    return {"arrays": arrays, "curve": curve, "metadata": metadata}


def write_outputs(result: dict[str, Any], out: Path, ship: bool) -> list[Path]:
    """policy.npz, curve.csv/json, learning_curve.png (and the shipped copy)."""
    curve = result["curve"]
    written = [save_policy(out / "policy.npz", result["arrays"], result["metadata"])]
    with (out / "curve.csv").open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(curve[0]))
        writer.writeheader()
        writer.writerows(curve)
    (out / "curve.json").write_text(json.dumps({"curve": curve, **result["metadata"]}, indent=2))
    written += [out / "curve.csv", out / "curve.json"]
    figure = plot_curve(curve, out / "learning_curve.png")
    if figure is not None:
        written.append(figure)
    if ship:
        written.append(save_policy(SHIPPED, result["arrays"], result["metadata"]))
    return written


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(
        prog="python -m baselines.learning.dagger", description=__doc__.splitlines()[0]
    )
    parser.add_argument(
        "--iterations", type=positive, default=10, help="DAgger iterations after the expert's"
    )
    parser.add_argument("--episodes", type=positive, default=192, help="episodes per iteration")
    parser.add_argument("--hidden", type=positive, nargs="+", default=[128, 128])
    parser.add_argument("--epochs", type=positive, default=12, help="epochs per iteration")
    parser.add_argument("--lr", type=float, default=1e-3)
    parser.add_argument(
        "--beta-decay",
        type=float,
        default=0.0,
        help="beta = DECAY^iteration: the expert's share away from obstacles (0: none after "
        "iteration 0)",
    )
    parser.add_argument("--batch-size", type=positive, default=1024)
    parser.add_argument(
        "--near-weight", type=float, default=4.0, help="extra loss weight near an obstacle"
    )
    parser.add_argument(
        "--near-gap", type=float, default=0.8, help="gap (m) where the expert takes over"
    )
    parser.add_argument(
        "--beta-near-decay", type=float, default=0.8, help="expert share near obstacles"
    )
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument(
        "--expert-kwargs", type=json_object, default={}, help="NMPC keywords over EXPERT (JSON)"
    )
    parser.add_argument("--threads", type=positive, default=2, help="Rust rollout threads")
    parser.add_argument(
        "--torch-threads", type=positive, default=1, help="torch CPU threads (1: no spinning)"
    )
    parser.add_argument("--curve-seeds", type=int, nargs="+", default=DEFAULT_CURVE_SEEDS)
    parser.add_argument("--out", default="results/dagger")
    parser.add_argument(
        "--ship", action="store_true", help=f"also write {SHIPPED.name} into fishenv/policies"
    )
    parser.add_argument("--no-progress", action="store_true")
    args = parser.parse_args(argv)
    if not args.lr > 0:
        parser.error(f"argument --lr: must be > 0, got {args.lr}")
    if not 0 <= args.beta_decay <= 1:
        parser.error(f"argument --beta-decay: must be in [0, 1], got {args.beta_decay}")
    if args.seed < 0:
        parser.error(f"argument --seed: must be >= 0, got {args.seed}")
    return args


def main(argv: list[str] | None = None, progress: Callable[[str], None] = print) -> int:
    args = parse_args(argv)
    try:
        result = run(args, progress)
    except ImportError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    written = write_outputs(result, Path(args.out), args.ship)
    final = result["curve"][-1]
    progress(
        f"DAgger: {final['samples']} samples in {result['metadata']['seconds']:.0f} s; held-out "
        f"success {final['success']:.2f}, collisions {final['collisions']}; wrote "
        + ", ".join(str(p) for p in written)
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
