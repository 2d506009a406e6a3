"""Collecting on-policy experience: a fixed number of steps of a stochastic Gaussian policy, as arrays.

Shared by the SAIL trainer and the goal-conditioned controller's training. The hot loop does only what must happen
per step (the policy mean, through a numpy copy of the network, and the env step); log-probabilities are
computed for the whole batch afterwards.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np
import torch

from xmorph.rl.policy import GaussianMLPPolicy
from xmorph.rl.ppo import ActorCritic, Batch, PPOConfig, gae, gaussian_log_prob


@dataclass
class Rollout:
    obs: np.ndarray          # (n, obs_dim) policy inputs
    next_obs: np.ndarray     # (n, obs_dim) policy inputs after the step
    actions: np.ndarray      # (n, act_dim) sampled (unclipped) actions
    log_probs: np.ndarray    # (n,)
    rewards: np.ndarray      # (n,) the env's own reward
    terminated: np.ndarray   # (n,) 1 where the episode truly ended (no future)
    episode_end: np.ndarray  # (n,) 1 where the episode ended for any reason, or the rollout was cut
    successes: list[bool]    # info["success"] of each finished episode
    failed: np.ndarray | None = None       # (n,) 1 where the episode ended without success (a fall, a flip)
    states: np.ndarray | None = None       # body states, filled in by the user of the rollout if needed
    next_states: np.ndarray | None = None
    env_seconds: float = 0.0               # of the collection's time, the part spent inside env.step and reset

    def segments(self) -> list[tuple[np.ndarray, np.ndarray]]:
        """Per episode piece: (its states followed by the last next state, its actions)."""
        cuts = np.flatnonzero(self.episode_end)[:-1] + 1
        return [(np.concatenate([s, ns[-1:]]), a) for s, ns, a in
                zip(np.split(self.states, cuts), np.split(self.next_states, cuts), np.split(self.actions, cuts))]


def collect(envs, policy: GaussianMLPPolicy, steps: int, rng: np.random.Generator,
            inputs_of: Callable[[dict], np.ndarray]) -> Rollout:
    """`steps` steps of the stochastic policy; `inputs_of(obs)` is the policy's input.

    `envs` is an env or a list of like envs: the steps are split into one block per env, each from a fresh
    episode seeded from `rng`, and the blocks run in parallel threads (MuJoCo releases Python's GIL while it
    simulates, so the bodies' physics overlaps), concatenated in env order. What a block does depends only on
    its env, its seed and its noise, all drawn here in order first, so the threads' timing changes nothing and
    one env is the plain loop."""
    envs = list(envs) if isinstance(envs, (list, tuple)) else [envs]
    n = min(len(envs), steps)
    mean_of = policy.numpy_mean()
    std = policy.log_std.exp().detach().numpy().astype(np.float64)
    draws = []
    for k in range(n):
        size = steps // n + (k < steps % n)
        draws.append((rng.standard_normal((size, policy.kwargs["act_dim"])), int(rng.integers(2**31))))
    if n == 1:
        blocks = [_collect_block(envs[0], mean_of, std, *draws[0], inputs_of)]
    else:
        with ThreadPoolExecutor(max_workers=n) as pool:
            blocks = list(pool.map(lambda k: _collect_block(envs[k], mean_of, std, *draws[k], inputs_of), range(n)))
    obs, next_obs, means, rewards, term, end, failed = (np.concatenate([b[i] for b in blocks]) for i in range(7))
    actions = means + std * np.concatenate([noise for noise, _ in draws])
    log_probs = gaussian_log_prob(torch.as_tensor(actions), torch.as_tensor(means),
                                  torch.as_tensor(np.log(std))).numpy()
    f32 = np.float32
    return Rollout(obs.astype(f32), next_obs.astype(f32), actions.astype(f32), log_probs.astype(f32), rewards,
                   term, end, [s for b in blocks for s in b[7]], failed, env_seconds=sum(b[8] for b in blocks))


def _collect_block(env, mean_of: Callable[[np.ndarray], np.ndarray], std: np.ndarray, noise: np.ndarray, seed: int,
                   inputs_of: Callable[[dict], np.ndarray]) -> tuple:
    """One env's block of `len(noise)` steps from a fresh episode seeded `seed`: its arrays, the successes of its
    finished episodes and its seconds inside env.step and reset."""
    steps = len(noise)
    clock = time.perf_counter  # the env's share of the time, so that the overhead of acting is measured exactly
    env_seconds = 0.0
    start = clock()
    obs, _ = env.reset(seed=seed)
    env_seconds += clock() - start
    x = inputs_of(obs)
    obs_buf = np.zeros((steps, len(x)))
    next_obs = np.zeros_like(obs_buf)
    means = np.zeros((steps, noise.shape[1]))
    rewards = np.zeros(steps, np.float32)
    term = np.zeros(steps, np.float32)
    failed = np.zeros(steps, np.float32)
    end = np.zeros(steps, np.float32)
    successes: list[bool] = []
    explore = noise * std
    for t in range(steps):
        obs_buf[t] = x
        means[t] = mean_of(x)
        action = means[t] + explore[t]
        np.minimum(np.maximum(action, -1.0, out=action), 1.0, out=action)  # np.clip's numbers, without its wrapper
        start = clock()
        obs, rewards[t], terminated, truncated, info = env.step(action)
        env_seconds += clock() - start
        x = next_obs[t] = inputs_of(obs)
        term[t] = terminated
        failed[t] = terminated and not info.get("success", False)
        if terminated or truncated:
            end[t] = 1.0
            successes.append(bool(info.get("success", False)))
            start = clock()
            obs, _ = env.reset()
            env_seconds += clock() - start
            x = inputs_of(obs)
    end[-1] = 1.0
    return obs_buf, next_obs, means, rewards, term, end, failed, successes, env_seconds


def ppo_batch(ac: ActorCritic, rollout: Rollout, rewards: np.ndarray, cfg: PPOConfig,
              prior_mean: torch.Tensor | None = None, prior_std: torch.Tensor | None = None) -> Batch:
    """Advantages and returns (GAE) for a rollout under the current value net, as a PPO batch. Without a prior
    (`prior_mean` None) the KL term must be switched off (``cfg.kl_coef = 0``)."""
    obs, next_obs = torch.as_tensor(rollout.obs), torch.as_tensor(rollout.next_obs)
    with torch.no_grad():
        values, next_values = ac.v(obs).numpy(), ac.v(next_obs).numpy()
    adv, returns = gae(rewards, values, next_values, rollout.terminated, rollout.episode_end, cfg.gamma,
                       cfg.gae_lambda)
    if prior_mean is None:
        prior_mean = torch.zeros(len(rollout.actions), rollout.actions.shape[1])
        prior_std = torch.ones_like(prior_mean)
    return Batch(obs=obs, actions=torch.as_tensor(rollout.actions), log_probs=torch.as_tensor(rollout.log_probs),
                 advantages=torch.as_tensor(adv), returns=torch.as_tensor(returns), prior_mean=prior_mean,
                 prior_std=prior_std)


def absorb_failures(rewards: np.ndarray, failed: np.ndarray, gamma: float) -> np.ndarray:
    """Rewards where a failed step's reward r is received for ever after: r / (1 - gamma).

    A learned imitation reward (SAIL's Wasserstein reward, AIRL's logit) is negative on average on the
    imitator's states, so without this, ending an episode by falling over pays: the reward bias that Kostrikov
    et al.'s absorbing states remove in adversarial imitation (`SAILConfig.absorbing_failures`)."""
    return np.where(failed > 0, rewards / (1.0 - gamma), rewards).astype(np.float32)
