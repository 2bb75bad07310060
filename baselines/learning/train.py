"""Train a Stable-Baselines3 policy on fishenv (PPO by default, SAC selectable).

    python -m baselines.learning.train [--algo ppo|sac] [--env-id fishenv/RandomTrack-v0]
                                       [--num-envs N] [--timesteps N] [--seed S]
                                       [--eval-seeds S ...] [--eval-freq N] [--out DIR]
                                       [--device cpu] [--threads N] [--env-kwargs JSON]
                                       [--hp KEY=VALUE ...] [--no-progress]

The sub-envs step through `fishenv.sb3.FishSB3VecEnv` (sub-env i reset first with seed
`--seed` + i, then continuing its own generator: on RandomTrack-v0 every episode is a new
track). PPO trains by default on shaped rewards and 1-4 obstacles per track (`ENV_KWARGS`,
which `--env-kwargs` overrides key by key). Every `--eval-freq` env-steps (and before and
after training) the deterministic policy plays one episode on each held-out `--eval-seeds`
track, distinct from the training seeds, with the training's keywords except the
`TRACK_DISTRIBUTION` defaults (so on the env's own tracks). Writes into `--out`:
`model.zip`, `config.json` (hyper-parameters, env id and keywords, seeds, versions, wall
time), the evaluation curve `eval.csv`/`eval.json`, and TensorBoard logs under `tb/`
(`tensorboard --logdir DIR/tb`).

Needs the optional extra: pip install "fishenv[sb3]".
"""

from __future__ import annotations

import argparse
import csv
import importlib.util
import inspect
import json
import platform
import sys
import time
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

import fishenv
from baselines.harness.cli import json_object

#: Default hyper-parameters per algorithm (keywords of the SB3 class), chosen to learn within
#: about 15 minutes on a 2-core CPU (see docs/learned-policies.md, Stable-Baselines3).
HYPERPARAMETERS: dict[str, dict[str, Any]] = {
    "ppo": {
        "n_steps": 256,
        "batch_size": 1024,
        "n_epochs": 10,
        "learning_rate": 3e-4,
        # 0.99 learns to leave the track at once (the -10 ends the squared-error costs);
        # 0.98 learns to follow it (docs/learned-policies.md, Stable-Baselines3).
        "gamma": 0.98,
        "gae_lambda": 0.95,
        "clip_range": 0.2,
        "ent_coef": 0.0,
        "policy_kwargs": {"net_arch": [64, 64], "log_std_init": -1.0},
    },
    "sac": {
        "learning_rate": 3e-4,
        "buffer_size": 300_000,
        "learning_starts": 5_000,
        "batch_size": 256,
        "gamma": 0.99,
        "tau": 0.005,
        "train_freq": 1,
        "gradient_steps": 1,
        "policy_kwargs": {"net_arch": [128, 128]},
    },
}

#: Default scenario keywords per algorithm; `--env-kwargs` entries override them key by key.
#: With the env's own rewards colliding is cheaper than the detour (a collision's -10 also
#: ends the squared tracking costs; the Eq. 19 term at weight 0.1 is small next to them), and
#: PPO learned to track but not to avoid: success 0.34, 33 collisions on the 50 held-out
#: tracks, as Pure Pursuit. PPO's defaults make every failure cost 100 and the goal 50 (so a
#: fish parked short of the end, or leaving the track, no longer pays), weigh the Eq. 19
#: clearance term 10 times more, and train on tracks with 1-4 obstacles instead of 0-3 (more
#: encounters per episode). The reward keywords change neither the dynamics, the observation
#: nor how an episode ends, and `obstacle_count` only which tracks are drawn: the held-out
#: evaluation here (TRACK_DISTRIBUTION) and `baselines.evaluate --sb3` use the env's own
#: tracks. After 8 M env-steps, seed 0: success 0.94, 2 collisions on those 50 tracks (0.85,
#: 11 on 100 others); seed 1: 0.86, 7 (0.90, 9). Not yet the 0.9 / 5 % target on every set;
#: each lever's measured effect: docs/learned-policies.md, Stable-Baselines3.
ENV_KWARGS: dict[str, dict[str, Any]] = {
    "ppo": {
        "collision_penalty": 100.0,
        "lost_track_penalty": 100.0,
        "goal_bonus": 50.0,
        "reward_obstacle": 1.0,
        "obstacle_count": [1, 4],
    },
    "sac": {},
}

#: Keywords that set only which tracks are drawn: an `ENV_KWARGS` default among them shapes
#: the training tracks alone, and the held-out evaluation keeps the env's own (the tracks
#: `baselines.evaluate` draws); one given with `--env-kwargs` applies to both.
TRACK_DISTRIBUTION = ("obstacle_count", "obstacle_radius_range", "obstacle_speed_range")

#: Defaults of the arguments whose best value depends on the algorithm.
ALGO_DEFAULTS: dict[str, dict[str, int]] = {
    "ppo": {"num_envs": 16, "timesteps": 8_000_000, "eval_freq": 200_000},
    "sac": {"num_envs": 4, "timesteps": 150_000, "eval_freq": 10_000},
}

#: Held-out tracks for the periodic evaluation (training uses seed .. seed + num_envs - 1).
DEFAULT_EVAL_SEEDS = list(range(10_000, 10_016))

#: Packages the training needs (module name -> what it is for).
REQUIRED = {
    "stable_baselines3": "Stable-Baselines3",
    "torch": "PyTorch",
    "tensorboard": "TensorBoard logs",
}
PROGRESS = {"tqdm": "the progress bar", "rich": "the progress bar"}

INSTALL_HINT = 'pip install "fishenv[sb3]"'


class ConfigError(ValueError):
    """An argument the training cannot use (the message names it)."""


def missing_dependencies(progress: bool) -> list[str]:
    """Names of the optional modules training needs that are not importable."""
    needed = {**REQUIRED, **(PROGRESS if progress else {})}
    missing = []
    for module in needed:
        try:
            found = importlib.util.find_spec(module) is not None
        except (ImportError, ValueError):  # a module set to None in sys.modules, or broken
            found = False
        if not found:
            missing.append(module)
    return missing


def _positive_int(name: str):
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be an integer, got {text!r}") from None
        if value < 1:
            raise argparse.ArgumentTypeError(f"{name} must be >= 1, got {value}")
        return value

    return parse


def _seed(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"seeds must be integers, got {text!r}") from None
    if not 0 <= value < 2**63:
        raise argparse.ArgumentTypeError(f"seeds must be in [0, 2**63), got {value}")
    return value


def _hp(text: str) -> tuple[str, Any]:
    key, sep, raw = text.partition("=")
    if not sep or not key:
        raise argparse.ArgumentTypeError(f"--hp expects KEY=VALUE, got {text!r}")
    try:
        value = json.loads(raw)
    except json.JSONDecodeError:
        value = raw  # a bare string, e.g. --hp activation=tanh
    return key, value


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(
        prog="python -m baselines.learning.train", description=__doc__.splitlines()[0]
    )
    parser.add_argument("--algo", choices=sorted(HYPERPARAMETERS), default="ppo")
    parser.add_argument("--env-id", default="fishenv/RandomTrack-v0")
    parser.add_argument("--num-envs", type=_positive_int("--num-envs"), help="ppo 16, sac 4")
    parser.add_argument(
        "--timesteps", type=_positive_int("--timesteps"), help="env-steps; ppo 8e6, sac 1.5e5"
    )
    parser.add_argument("--seed", type=_seed, default=0)
    parser.add_argument("--eval-seeds", nargs="+", type=_seed, default=DEFAULT_EVAL_SEEDS)
    parser.add_argument(
        "--eval-freq", type=_positive_int("--eval-freq"), help="env-steps; ppo 2e5, sac 1e4"
    )
    parser.add_argument("--out", default=None, help="default results/sb3-ALGO-seedS")
    parser.add_argument("--device", default="cpu", help="torch device (cpu, cuda, auto)")
    parser.add_argument("--threads", type=_positive_int("--threads"), default=1)
    parser.add_argument(
        "--env-kwargs",
        type=json_object,
        default={},
        help="JSON object of scenario keywords, over the algorithm's defaults (ENV_KWARGS)",
    )
    parser.add_argument(
        "--hp", type=_hp, action="append", default=[], metavar="KEY=VALUE", help="SB3 keyword"
    )
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    args = parser.parse_args(argv)
    args.argv = list(sys.argv[1:] if argv is None else argv)

    for name, value in ALGO_DEFAULTS[args.algo].items():
        if getattr(args, name) is None:
            setattr(args, name, value)
    given = args.env_kwargs
    args.env_kwargs = {**ENV_KWARGS[args.algo], **given}
    args.eval_env_kwargs = {
        k: v for k, v in args.env_kwargs.items() if k not in TRACK_DISTRIBUTION or k in given
    }
    args.env_kwargs_given = given
    training = set(range(args.seed, args.seed + args.num_envs))
    overlap = sorted(training.intersection(args.eval_seeds))
    if overlap:
        parser.error(
            f"--eval-seeds must be held out from the training seeds "
            f"[{args.seed}, {args.seed + args.num_envs}), got {overlap}"
        )
    if len(set(args.eval_seeds)) != len(args.eval_seeds):
        parser.error(f"--eval-seeds must be distinct, got {args.eval_seeds}")
    if args.out is None:
        args.out = f"results/sb3-{args.algo}-seed{args.seed}"
    return args


def hyperparameters(algo: str, overrides: list[tuple[str, Any]], cls: type) -> dict[str, Any]:
    """The algorithm's defaults with `--hp` overrides, each checked against `cls`'s keywords."""
    hp = json.loads(json.dumps(HYPERPARAMETERS[algo]))  # a deep copy
    allowed = set(inspect.signature(cls).parameters) - {"policy", "env", "seed", "device"}
    allowed -= {"tensorboard_log", "verbose", "_init_setup_model"}
    for key, value in overrides:
        if key not in allowed:
            raise ConfigError(
                f"invalid --hp {key!r}: not a {cls.__name__} keyword; use one of "
                f"{', '.join(sorted(allowed))}"
            )
        hp[key] = value
    return hp


def evaluate_held_out(
    model: Any, env_id: str, env_kwargs: dict[str, Any], seeds: list[int]
) -> dict[str, Any]:
    """One deterministic episode of `model` on each seed's track; the episodes' summary.

    Returns mean/std return, success (goal), collision, lost-track and time-limit rates,
    mean episode length (steps) and the RMS distance to the reference point (m) over every
    step of every episode.
    """
    from fishenv.sb3 import FishSB3VecEnv

    venv = FishSB3VecEnv(env_id, len(seeds), **env_kwargs)
    venv._seeds = [int(s) for s in seeds]  # SB3's per-sub-env seeds of the next reset()
    obs = venv.reset()
    n = len(seeds)
    running = np.ones(n, dtype=bool)
    returns, lengths = np.zeros(n), np.zeros(n, dtype=np.int64)
    squared_error, ends = 0.0, [""] * n
    while running.any():
        actions, _ = model.predict(obs, deterministic=True)
        obs, rewards, dones, infos = venv.step(actions)
        returns[running] += rewards[running]
        lengths[running] += 1
        for i in np.flatnonzero(running):
            squared_error += infos[i]["tracking_error"] ** 2
            if dones[i]:
                running[i] = False
                ends[i] = infos[i]["end_reason"]
    venv.close()

    def rate(reason: str) -> float:
        return sum(e == reason for e in ends) / n

    return {
        "mean_return": float(returns.mean()),
        "std_return": float(returns.std()),
        "success_rate": rate("goal"),
        "collision_rate": rate("collision"),
        "lost_track_rate": rate("lost_track"),
        "time_limit_rate": rate("time_limit"),
        "mean_length": float(lengths.mean()),
        "rms_tracking_m": float(np.sqrt(squared_error / lengths.sum())),
    }


def _versions() -> dict[str, str]:
    import gymnasium
    import stable_baselines3
    import torch

    return {
        "fishenv": fishenv.__version__,
        "stable_baselines3": stable_baselines3.__version__,
        "torch": torch.__version__,
        "gymnasium": gymnasium.__version__,
        "numpy": np.__version__,
        "python": platform.python_version(),
    }


def _eval_callback(args: argparse.Namespace, out: Path, started: float) -> Any:
    from stable_baselines3.common.callbacks import BaseCallback

    class HeldOutEval(BaseCallback):
        """Evaluates on the held-out seeds before training, at the first rollout start
        after every `eval_freq` env-steps (so after the policy update that ended the last
        rollout, not before it) and after training; writes the curve each time."""

        def __init__(self) -> None:
            super().__init__()
            self.curve: list[dict[str, Any]] = []
            self._next = args.eval_freq

        def _evaluate(self) -> None:
            row = {
                "timesteps": int(self.num_timesteps),
                "wall_s": round(time.perf_counter() - started, 2),
                **evaluate_held_out(self.model, args.env_id, args.eval_env_kwargs, args.eval_seeds),
            }
            self.curve.append(row)
            for key in ("mean_return", "success_rate", "collision_rate", "rms_tracking_m"):
                self.logger.record(f"eval/{key}", row[key])
            write_curve(out, self.curve)

        def _on_training_start(self) -> None:
            self._evaluate()
            self.logger.dump(self.num_timesteps)

        def _on_rollout_start(self) -> None:
            if self.num_timesteps >= self._next:
                while self._next <= self.num_timesteps:  # the next multiple of eval_freq
                    self._next += args.eval_freq
                self._evaluate()

        def _on_step(self) -> bool:
            return True

        def _on_training_end(self) -> None:
            self._evaluate()  # the final model, after the last update
            self.logger.dump(self.num_timesteps)

    return HeldOutEval()


def write_curve(out: Path, curve: list[dict[str, Any]]) -> None:
    """The evaluation curve as `eval.json` and `eval.csv` (one row per evaluation)."""
    (out / "eval.json").write_text(json.dumps(curve, indent=2))
    with (out / "eval.csv").open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(curve[0]))
        writer.writeheader()
        writer.writerows(curve)


def train(args: argparse.Namespace) -> tuple[Any, Path]:
    """Trains, evaluates and saves; returns the trained model and the path it was saved to."""
    import stable_baselines3 as sb3
    import torch
    from stable_baselines3.common.vec_env import VecMonitor, VecNormalize

    from fishenv.sb3 import FishSB3VecEnv

    cls = {"ppo": sb3.PPO, "sac": sb3.SAC}[args.algo]
    hp = hyperparameters(args.algo, args.hp, cls)
    torch.set_num_threads(args.threads)
    started = time.perf_counter()
    try:
        venv = FishSB3VecEnv(args.env_id, args.num_envs, **args.env_kwargs)
    except (ValueError, TypeError, gym.error.Error) as exc:
        raise ConfigError(f"--env-id/--env-kwargs: {exc}") from None
    out = Path(args.out)
    venv.seed(args.seed)  # sub-env i: seed + i at the first reset
    # Returns span -5e4 (a fish left far behind its reference) to +20 (a clean lap):
    # normalise the training rewards only (the policy sees raw observations, so the saved
    # model needs no statistics); VecMonitor inside records the raw episode returns.
    train_env = VecNormalize(VecMonitor(venv), norm_obs=False, norm_reward=True)
    try:
        model = cls(
            "MlpPolicy",
            train_env,
            seed=args.seed,
            device=args.device,
            tensorboard_log=str(out / "tb"),
            verbose=0,
            **hp,
        )
    except (ValueError, TypeError, AssertionError, RuntimeError) as exc:
        # SB3 and torch check the keywords (and the device) with these
        raise ConfigError(f"--hp/--device: {cls.__name__} rejected them: {exc}") from None
    out.mkdir(parents=True, exist_ok=True)
    callback = _eval_callback(args, out, started)
    model.learn(
        args.timesteps,
        callback=callback,
        progress_bar=not args.no_progress,
        tb_log_name=args.algo,
    )
    train_env.close()
    path = out / "model.zip"
    model.save(path)
    config = {
        "algo": args.algo,
        "policy": "MlpPolicy",
        "hyperparameters": hp,
        "reward_normalisation": "VecNormalize(norm_obs=False, norm_reward=True), training only",
        "env_id": args.env_id,
        "env_kwargs": args.env_kwargs,  # the algorithm's defaults with --env-kwargs over them
        "env_kwargs_given": args.env_kwargs_given,
        "eval_env_kwargs": args.eval_env_kwargs,  # of the held-out curve
        "num_envs": args.num_envs,
        "timesteps_requested": args.timesteps,
        "timesteps": int(model.num_timesteps),
        "seed": args.seed,
        "training_seeds": [args.seed, args.seed + args.num_envs - 1],
        "eval_seeds": args.eval_seeds,
        "eval_freq": args.eval_freq,
        "device": str(model.device),  # SB3 falls back to the CPU if a GPU is missing
        "device_requested": args.device,
        "torch_threads": args.threads,
        "versions": _versions(),
        "machine": platform.machine(),
        "wall_s": round(time.perf_counter() - started, 1),
        "final_eval": callback.curve[-1],
        "command": " ".join(["python -m baselines.learning.train", *args.argv]),
    }
    (out / "config.json").write_text(json.dumps(config, indent=2))
    return model, path


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    missing = missing_dependencies(progress=not args.no_progress)
    if missing:
        print(f"error: training needs {', '.join(missing)}: {INSTALL_HINT}", file=sys.stderr)
        return 2
    try:
        _, path = train(args)
    except ConfigError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    final = json.loads((path.parent / "config.json").read_text())["final_eval"]
    print(
        f"saved {path} ({final['timesteps']} steps); held-out eval: return "
        f"{final['mean_return']:.1f}, success {final['success_rate']:.2f}, "
        f"collisions {final['collision_rate']:.2f}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
