"""CleanRL-style PPO (continuous actions) on fishenv's native vector env, in one file.

    python examples/ppo_cleanrl.py --total-timesteps 200000 --seed 1

Needs torch (e.g. `pip install -e ".[sb3]"`). The envs come from
`gym.make_vec(env_id, num_envs=8)`: fishenv's Rust batch (`fishenv.vector.FishVectorEnv`),
which uses Gymnasium 1.x's *next-step* autoreset. There, the step that ends an episode
(terminated or truncated) returns that episode's last observation; the *next* call to `step`
resets the sub-env, ignores its action and returns the new episode's first observation with
reward 0. That reset step is not a transition of the environment, so it must not be trained
on (the common mistake): it is masked out of the GAE recursion and out of every loss term.

Truncations bootstrap for free in this mode: the observation returned with `truncated` is
the final one, so V(final observation) is the value after the last real transition.

Episode returns are logged at the ending step from Gymnasium's vector
`RecordEpisodeStatistics` (innermost, so the returns are the env's own, before reward
normalisation), as lines `global_step=N episodic_return=R episodic_length=L`.
"""

from __future__ import annotations

import argparse
import random
import time

import gymnasium as gym
import numpy as np
import torch
import torch.nn as nn
from torch.distributions.normal import Normal

import fishenv  # noqa: F401  (registers the fishenv ids)


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--env-id", default="fishenv/Track-v0")
    p.add_argument("--total-timesteps", type=int, default=200_000)
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--num-envs", type=int, default=8)
    p.add_argument("--num-steps", type=int, default=256, help="steps per sub-env per rollout")
    p.add_argument("--learning-rate", type=float, default=3e-4)
    p.add_argument("--anneal-lr", action=argparse.BooleanOptionalAction, default=True)
    p.add_argument("--gamma", type=float, default=0.98)
    p.add_argument("--gae-lambda", type=float, default=0.95)
    p.add_argument("--num-minibatches", type=int, default=32)
    p.add_argument("--update-epochs", type=int, default=10)
    p.add_argument("--clip-coef", type=float, default=0.2)
    p.add_argument("--ent-coef", type=float, default=0.0)
    p.add_argument("--vf-coef", type=float, default=0.5)
    p.add_argument("--max-grad-norm", type=float, default=0.5)
    p.add_argument("--torch-threads", type=int, default=1)
    args = p.parse_args(argv)
    if args.total_timesteps < 1 or args.num_envs < 1 or args.num_steps < 1:
        p.error("--total-timesteps, --num-envs and --num-steps must be positive")
    args.batch_size = args.num_envs * args.num_steps
    args.minibatch_size = max(1, args.batch_size // args.num_minibatches)
    args.num_iterations = max(1, args.total_timesteps // args.batch_size)
    return args


def layer_init(layer: nn.Linear, std: float = np.sqrt(2), bias: float = 0.0) -> nn.Linear:
    nn.init.orthogonal_(layer.weight, std)
    nn.init.constant_(layer.bias, bias)
    return layer


class Agent(nn.Module):
    def __init__(self, obs_dim: int, act_dim: int):
        super().__init__()
        self.critic = nn.Sequential(
            layer_init(nn.Linear(obs_dim, 64)),
            nn.Tanh(),
            layer_init(nn.Linear(64, 64)),
            nn.Tanh(),
            layer_init(nn.Linear(64, 1), std=1.0),
        )
        self.actor_mean = nn.Sequential(
            layer_init(nn.Linear(obs_dim, 64)),
            nn.Tanh(),
            layer_init(nn.Linear(64, 64)),
            nn.Tanh(),
            layer_init(nn.Linear(64, act_dim), std=0.01),
        )
        self.actor_logstd = nn.Parameter(torch.zeros(1, act_dim))

    def get_value(self, x: torch.Tensor) -> torch.Tensor:
        return self.critic(x)

    def get_action_and_value(self, x: torch.Tensor, action: torch.Tensor | None = None):
        mean = self.actor_mean(x)
        std = torch.exp(self.actor_logstd.expand_as(mean))
        dist = Normal(mean, std)
        if action is None:
            action = dist.sample()
        return action, dist.log_prob(action).sum(1), dist.entropy().sum(1), self.critic(x)


def make_envs(args: argparse.Namespace) -> gym.vector.VectorEnv:
    envs = gym.make_vec(args.env_id, num_envs=args.num_envs)
    mode = envs.metadata.get("autoreset_mode")
    if mode != gym.vector.AutoresetMode.NEXT_STEP:
        raise SystemExit(f"this script handles next-step autoreset only, got {mode}")
    envs = gym.wrappers.vector.RecordEpisodeStatistics(envs)  # the env's own returns
    envs = gym.wrappers.vector.NormalizeObservation(envs)
    envs = gym.wrappers.vector.NormalizeReward(envs, gamma=args.gamma)
    return envs


def main(argv: list[str] | None = None) -> None:
    args = parse_args(argv)
    random.seed(args.seed)
    rng = np.random.default_rng(args.seed)
    torch.manual_seed(args.seed)
    torch.set_num_threads(args.torch_threads)
    device = torch.device("cpu")

    envs = make_envs(args)
    envs.action_space.seed(args.seed)
    obs_dim = envs.single_observation_space.shape[0]
    act_dim = envs.single_action_space.shape[0]
    agent = Agent(obs_dim, act_dim).to(device)
    optimizer = torch.optim.Adam(agent.parameters(), lr=args.learning_rate, eps=1e-5)

    shape = (args.num_steps, args.num_envs)
    obs = torch.zeros((*shape, obs_dim), device=device)
    actions = torch.zeros((*shape, act_dim), device=device)
    logprobs = torch.zeros(shape, device=device)
    rewards = torch.zeros(shape, device=device)
    terminations = torch.zeros(shape, device=device)  # the step ended by termination
    ends = torch.zeros(shape, device=device)  # the step ended the episode (either way)
    valid = torch.zeros(shape, device=device)  # 0: an autoreset step, not a transition
    values = torch.zeros(shape, device=device)

    global_step = 0
    start = time.time()
    next_obs, _ = envs.reset(seed=args.seed)
    next_obs = torch.as_tensor(next_obs, dtype=torch.float32, device=device)
    # True where the previous step ended an episode: the coming step is the autoreset step.
    next_is_reset = torch.zeros(args.num_envs, dtype=torch.bool, device=device)
    recent_returns: list[float] = []

    for iteration in range(1, args.num_iterations + 1):
        if args.anneal_lr:
            frac = 1.0 - (iteration - 1.0) / args.num_iterations
            optimizer.param_groups[0]["lr"] = frac * args.learning_rate

        for step in range(args.num_steps):
            global_step += args.num_envs
            obs[step] = next_obs
            valid[step] = (~next_is_reset).float()
            with torch.no_grad():
                action, logprob, _, value = agent.get_action_and_value(next_obs)
                values[step] = value.flatten()
            actions[step] = action
            logprobs[step] = logprob

            # The env clips actions to [-1, 1]; the stored action is the sampled one.
            next_obs_np, reward, terminated, truncated, infos = envs.step(
                action.cpu().numpy().astype(np.float32)
            )
            ended = np.logical_or(terminated, truncated)
            rewards[step] = torch.as_tensor(reward, dtype=torch.float32, device=device)
            terminations[step] = torch.as_tensor(terminated, dtype=torch.float32, device=device)
            ends[step] = torch.as_tensor(ended, dtype=torch.float32, device=device)
            next_obs = torch.as_tensor(next_obs_np, dtype=torch.float32, device=device)
            next_is_reset = torch.as_tensor(ended, device=device)

            if "episode" in infos:  # reported at the ending step, where `_episode` is True
                for i in np.flatnonzero(infos["_episode"]):
                    r, length = float(infos["episode"]["r"][i]), int(infos["episode"]["l"][i])
                    recent_returns.append(r)
                    print(
                        f"global_step={global_step} episodic_return={r:.4f} "
                        f"episodic_length={length}",
                        flush=True,
                    )

        # GAE over real transitions only. A step that ends the episode bootstraps from the
        # observation it returned (the final one: V(s_T) × (1 − terminated)) and cuts the
        # λ-chain; the autoreset step after it is masked out below (`valid` = 0).
        with torch.no_grad():
            next_value = agent.get_value(next_obs).reshape(1, -1)
            advantages = torch.zeros_like(rewards)
            last_gae = torch.zeros(args.num_envs, device=device)
            for t in reversed(range(args.num_steps)):
                following = next_value[0] if t == args.num_steps - 1 else values[t + 1]
                delta = rewards[t] + args.gamma * following * (1.0 - terminations[t]) - values[t]
                last_gae = delta + args.gamma * args.gae_lambda * (1.0 - ends[t]) * last_gae
                last_gae = last_gae * valid[t]  # an autoreset step passes nothing back
                advantages[t] = last_gae
            returns = advantages + values

        b_obs = obs.reshape((-1, obs_dim))
        b_actions = actions.reshape((-1, act_dim))
        b_logprobs = logprobs.reshape(-1)
        b_advantages = advantages.reshape(-1)
        b_returns = returns.reshape(-1)
        b_values = values.reshape(-1)
        b_valid = valid.reshape(-1)
        n_valid = max(1.0, float(b_valid.sum()))
        adv_mean = (b_advantages * b_valid).sum() / n_valid
        adv_std = (((b_advantages - adv_mean) ** 2 * b_valid).sum() / n_valid).sqrt()

        b_inds = np.arange(args.batch_size)
        clipfracs = []
        for _ in range(args.update_epochs):
            rng.shuffle(b_inds)
            for lo in range(0, args.batch_size, args.minibatch_size):
                mb = b_inds[lo : lo + args.minibatch_size]
                mask = b_valid[mb]
                count = mask.sum().clamp(min=1.0)

                def masked_mean(x: torch.Tensor, mask=mask, count=count) -> torch.Tensor:
                    return (x * mask).sum() / count

                _, newlogprob, entropy, newvalue = agent.get_action_and_value(
                    b_obs[mb], b_actions[mb]
                )
                logratio = newlogprob - b_logprobs[mb]
                ratio = logratio.exp()
                with torch.no_grad():
                    clipfracs.append(
                        float(masked_mean(((ratio - 1.0).abs() > args.clip_coef).float()))
                    )

                mb_adv = (b_advantages[mb] - adv_mean) / (adv_std + 1e-8)
                pg_loss1 = -mb_adv * ratio
                pg_loss2 = -mb_adv * torch.clamp(ratio, 1 - args.clip_coef, 1 + args.clip_coef)
                pg_loss = masked_mean(torch.max(pg_loss1, pg_loss2))

                newvalue = newvalue.view(-1)
                v_unclipped = (newvalue - b_returns[mb]) ** 2
                v_clipped = b_values[mb] + torch.clamp(
                    newvalue - b_values[mb], -args.clip_coef, args.clip_coef
                )
                v_loss = 0.5 * masked_mean(torch.max(v_unclipped, (v_clipped - b_returns[mb]) ** 2))
                entropy_loss = masked_mean(entropy)

                loss = pg_loss - args.ent_coef * entropy_loss + args.vf_coef * v_loss
                optimizer.zero_grad()
                loss.backward()
                nn.utils.clip_grad_norm_(agent.parameters(), args.max_grad_norm)
                optimizer.step()

        mean_return = np.mean(recent_returns[-20:]) if recent_returns else float("nan")
        print(
            f"iteration={iteration}/{args.num_iterations} global_step={global_step} "
            f"masked_steps={int(args.batch_size - b_valid.sum())} "
            f"mean_return_last20={mean_return:.3f} v_loss={v_loss.item():.4f} "
            f"clipfrac={np.mean(clipfracs):.3f} sps={int(global_step / (time.time() - start))}",
            flush=True,
        )
    envs.close()


if __name__ == "__main__":
    main()
