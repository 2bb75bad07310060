"""Train PPO with Ray RLlib on a fishenv id (optional extra: pip install "fishenv[rllib]").

    python -m baselines.learning.rllib_train [--env-id fishenv/RandomTrack-v0] [--iterations 10]
                                             [--workers 0] [--envs-per-worker 1] [--batch 4000]
                                             [--minibatch 500] [--epochs 10] [--seed 0]
                                             [--env-config '{"speed": 0.4}'] [--out results/rllib]
                                             [--address auto] [--num-cpus 2]

Prints the mean episode return of each iteration, writes `progress.json` (one row per
iteration) and the final checkpoint into `--out`. `--workers 0` samples in the driver only;
`--address` joins a running Ray cluster (`ray start --head` on one node, `ray start
--address=HEAD:6379` on the others, then `--address auto` on any of them), where the same
config spreads `--workers` env runners over the nodes.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

from baselines.harness.cli import json_object, non_negative, positive


def _episode_return(result: dict[str, Any]) -> float | None:
    """The mean return of the episodes RLlib finished in this iteration (None if none did)."""
    value = result.get("env_runners", {}).get("episode_return_mean")
    return None if value is None else float(value)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m baselines.learning.rllib_train", description=__doc__.splitlines()[0]
    )
    parser.add_argument("--env-id", default="fishenv/RandomTrack-v0")
    parser.add_argument("--env-config", type=json_object, default={}, help="JSON keywords")
    parser.add_argument("--iterations", type=positive, default=10)
    parser.add_argument("--workers", type=non_negative, default=0, help="remote env runners")
    parser.add_argument("--envs-per-worker", type=positive, default=1)
    parser.add_argument("--batch", type=positive, default=4000, help="env steps per iteration")
    parser.add_argument("--minibatch", type=positive, default=500)
    parser.add_argument("--epochs", type=positive, default=10)
    parser.add_argument("--seed", type=non_negative, default=0)
    parser.add_argument("--out", default="results/rllib", help="progress.json and checkpoint")
    parser.add_argument("--address", default=None, help='Ray cluster address, e.g. "auto"')
    parser.add_argument(
        "--num-cpus", type=positive, default=None, help="CPUs of a new local Ray instance"
    )
    args = parser.parse_args(argv)

    from fishenv.rllib import ppo_config, require_ray

    try:
        require_ray()
    except ImportError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    import ray

    try:
        config = ppo_config(
            # No env_config seed: RLlib's `seed` (debugging) reseeds every env at its first
            # reset anyway (seed + worker index, + sub-env index), and seeds torch too.
            {"id": args.env_id, **args.env_config},
            num_env_runners=args.workers,
            num_envs_per_env_runner=args.envs_per_worker,
            train_batch_size_per_learner=args.batch,
            minibatch_size=min(args.minibatch, args.batch),
            num_epochs=args.epochs,
            seed=args.seed,
        )
    except (ImportError, ValueError, TypeError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1

    # A caller that already started Ray (a notebook, a test) keeps its session.
    started_ray = not ray.is_initialized()
    if started_ray and args.address is not None:
        ray.init(address=args.address, include_dashboard=False)
    elif started_ray:
        # "local": a new instance even where `ray start` left a cluster on this machine
        # (ray.init() would join that one, or fail on a stale one); --address auto joins it.
        ray.init(address="local", num_cpus=args.num_cpus, include_dashboard=False)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    algo = None
    try:
        algo = config.build_algo()
        started = time.perf_counter()
        for iteration in range(1, args.iterations + 1):
            result = algo.train()
            row = {
                "iteration": iteration,
                "episode_return_mean": _episode_return(result),
                "env_steps": int(result.get("num_env_steps_sampled_lifetime", 0)),
                "elapsed_s": time.perf_counter() - started,
            }
            rows.append(row)
            shown = row["episode_return_mean"]
            print(
                f"iteration {iteration:4d}  episode return "
                f"{'-' if shown is None else f'{shown:10.2f}'}  env steps {row['env_steps']:8d}"
                f"  {row['elapsed_s']:7.1f} s",
                flush=True,
            )
        checkpoint = algo.save_to_path(str(out.resolve() / "checkpoint"))
    finally:
        if algo is not None:
            algo.stop()
        if started_ray:
            ray.shutdown()
    (out / "progress.json").write_text(json.dumps(rows, indent=2))
    print(f"wrote {out / 'progress.json'} and {checkpoint}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
