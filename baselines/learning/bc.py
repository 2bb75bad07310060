"""Behaviour cloning on a Minari dataset with a tiny torch MLP (needs pip install "fishenv[bc]").

    python -m baselines.learning.bc [--dataset-id fishenv/RandomTrack/nmpc-v0] [--datasets-path DIR]
                                    [--out results/bc] [--epochs 30] [--hidden 64 64] [--lr 1e-3]
                                    [--batch-size 256] [--seed 0]

Trains observation (29) -> action (2) by mean-squared error: observations standardised with
the dataset's mean and standard deviation, two tanh hidden layers, a tanh output (the action
box is [-1, 1]). Writes `bc_policy.pt` (weights and normalisation) and `bc_policy.json` (the
settings, the dataset, the loss curve). The harness evaluates it like any policy:

    FISHENV_BC_MODEL=results/bc/bc_policy.pt python -m baselines.evaluate --agents nmpc \\
        --policy baselines.learning.bc:policy

`policy(obs)` is a `module:callable` policy (obs -> action; the harness adapts it with
`baselines.harness.policies.CallablePolicy`): it loads the weights on its first call, from
`FISHENV_BC_MODEL` (default results/bc/bc_policy.pt), and runs the MLP in NumPy (no torch per
step).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from baselines.harness.cli import positive
from baselines.learning.demos import datasets_path

#: The line printed or raised when torch or Minari is missing.
INSTALL_HINT = 'baselines.learning.bc needs torch and Minari: pip install "fishenv[bc]"'

#: Where `policy` looks for the weights unless FISHENV_BC_MODEL says otherwise.
DEFAULT_MODEL = Path("results/bc/bc_policy.pt")

#: The environment variable naming the weights file `policy` loads.
MODEL_ENV_VAR = "FISHENV_BC_MODEL"


def _require_torch() -> Any:
    try:
        import torch
    except ImportError:
        raise ImportError(INSTALL_HINT) from None
    return torch


def _require_minari() -> Any:
    try:
        import minari
    except ImportError:
        raise ImportError(INSTALL_HINT) from None
    return minari


def load_transitions(dataset: Any) -> tuple[np.ndarray, np.ndarray]:
    """(observations, actions) of every step of a Minari dataset: the observation each action
    was taken from (the last observation of an episode has no action and is dropped)."""
    observations, actions = [], []
    for episode in dataset.iterate_episodes():
        observations.append(np.asarray(episode.observations[:-1], dtype=np.float32))
        actions.append(np.asarray(episode.actions, dtype=np.float32))
    if not observations:
        raise ValueError("the dataset holds no episodes")
    obs, act = np.concatenate(observations), np.concatenate(actions)
    if obs.ndim != 2 or act.ndim != 2 or act.shape[1] != 2 or len(obs) != len(act):
        raise ValueError(
            f"expected (N, obs) observations and (N, 2) actions, got {obs.shape} and {act.shape}"
        )
    return obs, act


def build_mlp(torch: Any, obs_dim: int, hidden: Sequence[int], act_dim: int = 2) -> Any:
    """Linear-tanh layers of widths `hidden`, then a linear layer and tanh to the box."""
    layers: list[Any] = []
    width = obs_dim
    for size in hidden:
        layers += [torch.nn.Linear(width, size), torch.nn.Tanh()]
        width = size
    layers += [torch.nn.Linear(width, act_dim), torch.nn.Tanh()]
    return torch.nn.Sequential(*layers)


def train(
    observations: np.ndarray,
    actions: np.ndarray,
    *,
    hidden: Sequence[int] = (64, 64),
    epochs: int = 30,
    lr: float = 1e-3,
    batch_size: int = 256,
    seed: int = 0,
    threads: int = 1,
) -> tuple[dict[str, Any], list[float]]:
    """Fit the MLP by MSE with Adam; returns (checkpoint dict, mean loss per epoch).

    The checkpoint holds the weights (`state_dict`), the normalisation (`obs_mean`,
    `obs_std`) and `hidden`; deterministic for a seed on one machine (torch CPU, fixed
    thread count)."""
    torch = _require_torch()
    for name, value in (("epochs", epochs), ("batch_size", batch_size)):
        if value < 1:
            raise ValueError(f"invalid `{name}`: must be >= 1, got {value}")
    if not lr > 0:
        raise ValueError(f"invalid `lr`: must be > 0, got {lr}")
    torch.manual_seed(seed)
    torch.set_num_threads(threads)
    mean = observations.mean(axis=0)
    # Constant entries (padding of absent obstacles, flags) would divide by zero.
    std = np.maximum(observations.std(axis=0), 1e-3)
    x = torch.from_numpy(((observations - mean) / std).astype(np.float32))
    y = torch.from_numpy(actions.astype(np.float32))
    model = build_mlp(torch, x.shape[1], hidden, y.shape[1])
    optimiser = torch.optim.Adam(model.parameters(), lr=lr)
    generator = torch.Generator().manual_seed(seed)
    losses = []
    for _ in range(epochs):
        order = torch.randperm(len(x), generator=generator)
        total = 0.0
        for start in range(0, len(x), batch_size):
            batch = order[start : start + batch_size]
            loss = torch.nn.functional.mse_loss(model(x[batch]), y[batch])
            optimiser.zero_grad()
            loss.backward()
            optimiser.step()
            total += loss.item() * len(batch)
        losses.append(total / len(x))
    checkpoint = {
        "state_dict": model.state_dict(),
        # Tensors, not arrays, so that torch.load(weights_only=True) can read them back.
        "obs_mean": torch.from_numpy(mean.astype(np.float32)),
        "obs_std": torch.from_numpy(std.astype(np.float32)),
        "hidden": list(hidden),
    }
    return checkpoint, losses


class MLPPolicy:
    """The trained MLP as a callable obs -> action (float32, shape (2,), in [-1, 1]),
    evaluated in NumPy from the checkpoint's weights."""

    def __init__(self, checkpoint: dict[str, Any]):
        state = checkpoint["state_dict"]
        self.mean = np.asarray(checkpoint["obs_mean"], dtype=np.float32)
        self.std = np.asarray(checkpoint["obs_std"], dtype=np.float32)
        count = len(checkpoint["hidden"]) + 1
        # nn.Sequential names its Linear layers 0, 2, 4, ... (the tanh layers between them).
        self.layers = [
            (
                np.asarray(state[f"{2 * i}.weight"], dtype=np.float32),
                np.asarray(state[f"{2 * i}.bias"], dtype=np.float32),
            )
            for i in range(count)
        ]

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        x = (np.asarray(obs, dtype=np.float32).reshape(-1) - self.mean) / self.std
        for weight, bias in self.layers:
            x = np.tanh(weight @ x + bias)
        return x.astype(np.float32)


def load_policy(path: str | os.PathLike[str]) -> MLPPolicy:
    """The policy saved by `main`/`save` at `path` (a .pt file)."""
    torch = _require_torch()
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(
            f"no BC weights at {path}; train them with python -m baselines.learning.bc, or set "
            f"{MODEL_ENV_VAR} to the .pt file"
        )
    # weights_only: tensors and plain containers only, no code runs while loading.
    checkpoint = torch.load(path, map_location="cpu", weights_only=True)
    return MLPPolicy(checkpoint)


_loaded: dict[str, MLPPolicy] = {}


def policy(obs: np.ndarray) -> np.ndarray:
    """The harness's entry point (`--policy baselines.learning.bc:policy`): the MLP at
    `FISHENV_BC_MODEL` (default results/bc/bc_policy.pt), loaded on the first call."""
    path = os.environ.get(MODEL_ENV_VAR, str(DEFAULT_MODEL))
    if path not in _loaded:
        _loaded[path] = load_policy(path)
    return _loaded[path](obs)


def save(checkpoint: dict[str, Any], info: dict[str, Any], out: Path) -> Path:
    """Write `bc_policy.pt` and `bc_policy.json` into `out`; returns the .pt path."""
    torch = _require_torch()
    out.mkdir(parents=True, exist_ok=True)
    model_path = out / "bc_policy.pt"
    torch.save(checkpoint, model_path)
    (out / "bc_policy.json").write_text(json.dumps(info, indent=2))
    return model_path


def main(argv: list[str] | None = None, progress: Callable[[str], None] = print) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m baselines.learning.bc", description=__doc__.splitlines()[0]
    )
    parser.add_argument("--dataset-id", default="fishenv/RandomTrack/nmpc-v0")
    parser.add_argument("--datasets-path", default=None, help="sets MINARI_DATASETS_PATH")
    parser.add_argument("--out", default="results/bc")
    parser.add_argument("--epochs", type=positive, default=30)
    parser.add_argument("--hidden", type=positive, nargs="+", default=[64, 64])
    parser.add_argument("--lr", type=float, default=1e-3)
    parser.add_argument("--batch-size", type=positive, default=256)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--threads", type=positive, default=1, help="torch CPU threads")
    args = parser.parse_args(argv)

    if args.datasets_path is not None:
        os.environ["MINARI_DATASETS_PATH"] = str(Path(args.datasets_path).resolve())
    try:
        _require_torch()
        minari = _require_minari()
        try:
            dataset = minari.load_dataset(args.dataset_id)
        except (FileNotFoundError, ValueError) as exc:
            raise ValueError(
                f"cannot load --dataset-id {args.dataset_id!r} from "
                f"{datasets_path()}: {exc}; "
                f"record it with python -m baselines.learning.demos"
            ) from None
        obs, act = load_transitions(dataset)
        started = time.perf_counter()
        checkpoint, losses = train(
            obs,
            act,
            hidden=args.hidden,
            epochs=args.epochs,
            lr=args.lr,
            batch_size=args.batch_size,
            seed=args.seed,
            threads=args.threads,
        )
        elapsed = time.perf_counter() - started
    except (ImportError, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    info = {
        "dataset_id": args.dataset_id,
        "episodes": int(dataset.total_episodes),
        "transitions": len(obs),
        "hidden": args.hidden,
        "epochs": args.epochs,
        "lr": args.lr,
        "batch_size": args.batch_size,
        "seed": args.seed,
        "threads": args.threads,
        "train_seconds": elapsed,
        "loss_per_epoch": losses,
    }
    model_path = save(checkpoint, info, Path(args.out))
    progress(
        f"trained on {len(obs)} transitions ({dataset.total_episodes} episodes) in "
        f"{elapsed:.1f} s: MSE {losses[0]:.4f} -> {losses[-1]:.4f}; wrote {model_path}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
