"""Collecting on-policy experience: a fixed number of steps of a stochastic Gaussian policy, as arrays.

Shared by the SAIL trainer and the goal-conditioned controller's training. The hot loop does only what must happen
per step (the policy mean, through a numpy copy of the network, and the env step); log-probabilities are
computed for the whole batch afterwards.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import torch

from xmorph.env_batch import EnvBatch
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

    `envs` is an env, a list of like envs or an `EnvBatch` of them: the steps are split into one block per env,
    each from a fresh episode seeded from `rng`, concatenated in env order. The envs step in lockstep (one
    policy forward for all of them, their physics in parallel threads: `xmorph.env_batch`). What a block does
    depends only on its env, its seed and its noise, all drawn here in order first, so one env is the plain
    loop and the number of threads changes nothing."""
    own = not isinstance(envs, EnvBatch)
    batch = EnvBatch(list(envs) if isinstance(envs, (list, tuple)) else [envs]) if own else envs
    try:
        return _collect(batch, policy, steps, rng, inputs_of)
    finally:
        if own:
            batch.close()


def _collect(batch: EnvBatch, policy: GaussianMLPPolicy, steps: int, rng: np.random.Generator,
             inputs_of: Callable[[dict], np.ndarray]) -> Rollout:
    n = min(len(batch.envs), steps)
    mean_of = policy.numpy_mean()
    std = policy.log_std.exp().detach().numpy().astype(np.float64)
    sizes = [steps // n + (k < steps % n) for k in range(n)]
    noise, seeds = [], []
    for size in sizes:
        noise.append(rng.standard_normal((size, policy.kwargs["act_dim"])))
        seeds.append(int(rng.integers(2**31)))
    clock = time.perf_counter  # the envs' share of the time, so that the overhead of acting is measured exactly
    start = clock()
    x = [inputs_of(batch.reset(k, seed)[0]) for k, seed in enumerate(seeds)]
    env_seconds = clock() - start
    obs = [np.zeros((size, len(x[0]))) for size in sizes]
    next_obs = [np.zeros_like(o) for o in obs]
    means = [np.zeros((size, noise[0].shape[1])) for size in sizes]
    rewards, term, failed, end = ([np.zeros(size, np.float32) for size in sizes] for _ in range(4))
    successes: list[list[bool]] = [[] for _ in range(n)]
    for t in range(max(sizes)):
        ks = [k for k in range(n) if t < sizes[k]]
        mean = mean_of(np.stack([x[k] for k in ks]))
        actions = np.clip(mean + std * np.stack([noise[k][t] for k in ks]), -1.0, 1.0)
        start = clock()
        new_obs, reward, terminated, truncated, infos = batch.step(ks, actions)
        env_seconds += clock() - start
        for j, k in enumerate(ks):
            obs[k][t], means[k][t], rewards[k][t] = x[k], mean[j], reward[j]
            x[k] = next_obs[k][t] = inputs_of(new_obs[j])
            term[k][t] = terminated[j]
            success = bool(infos[j].get("success", False))
            failed[k][t] = terminated[j] and not success
            if terminated[j] or truncated[j]:
                end[k][t] = 1.0
                successes[k].append(success)
                start = clock()
                x[k] = inputs_of(batch.reset(k)[0])
                env_seconds += clock() - start
    for e in end:
        e[-1] = 1.0
    obs, next_obs, means, rewards, term, end, failed = (np.concatenate(a) for a in
                                                        (obs, next_obs, means, rewards, term, end, failed))
    actions = means + std * np.concatenate(noise)
    log_probs = gaussian_log_prob(torch.as_tensor(actions), torch.as_tensor(means),
                                  torch.as_tensor(np.log(std))).numpy()
    f32 = np.float32
    return Rollout(obs.astype(f32), next_obs.astype(f32), actions.astype(f32), log_probs.astype(f32), rewards,
                   term, end, [s for k in successes for s in k], failed, env_seconds=env_seconds)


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
