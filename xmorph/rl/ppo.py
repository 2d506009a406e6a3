"""PPO with a KL prior (Section 4.4): maximise L_clip - lambda * KL(pi(.|s) || p_a(.|s)).

The KL between the diagonal-Gaussian policy and the Gaussian action prior is taken in closed form. Advantages
come from GAE; an episode cut by the time limit (or by the end of the rollout) bootstraps from the value of its
real next state, and only a true termination (success, a fall) has no future (the authors bootstrap timeouts from
the next episode's first state).
"""

from __future__ import annotations

import copy
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch
from torch import nn

from xmorph.config import Config, ConfigError
from xmorph.rl.policy import GaussianMLPPolicy
from xmorph.rl.nets import mlp


def gaussian_kl(mean_p: torch.Tensor, std_p: torch.Tensor, mean_q: torch.Tensor, std_q: torch.Tensor) -> torch.Tensor:
    """KL(N(mean_p, std_p^2) || N(mean_q, std_q^2)) summed over the last (action) dimension."""
    var_p, var_q = std_p.pow(2), std_q.pow(2)
    kl = torch.log(std_q / std_p) + (var_p + (mean_p - mean_q).pow(2)) / (2.0 * var_q) - 0.5
    return kl.sum(-1)


def gaussian_log_prob(actions: torch.Tensor, mean: torch.Tensor, log_std: torch.Tensor) -> torch.Tensor:
    z = (actions - mean) / log_std.exp()
    return (-0.5 * z.pow(2) - log_std - 0.5 * np.log(2 * np.pi)).sum(-1)


def gae(rewards: np.ndarray, values: np.ndarray, next_values: np.ndarray, terminated: np.ndarray,
        episode_end: np.ndarray, gamma: float, lam: float) -> tuple[np.ndarray, np.ndarray]:
    """Generalised advantage estimation over one rollout.

    `next_values[t]` is V(s_t+1) of the step's own next state, also when the episode was cut there
    (`episode_end` without `terminated`), so truncated episodes bootstrap correctly.
    """
    adv = np.zeros_like(rewards)
    last = 0.0
    for t in reversed(range(len(rewards))):
        delta = rewards[t] + gamma * next_values[t] * (1.0 - terminated[t]) - values[t]
        last = delta + gamma * lam * (1.0 - episode_end[t]) * last
        adv[t] = last
    return adv, adv + values


@dataclass
class PPOConfig(Config):
    """PPO's settings (CleanRL's and Stable-Baselines3's names), with the KL prior's weight."""

    lr: float = 3e-4
    """Adam's step size."""
    epochs: int = 10
    """Passes over the iteration's batch."""
    minibatch_size: int = 128
    """States per gradient step (the batch is passed over in minibatches, `epochs` times)."""
    gamma: float = 0.99
    gae_lambda: float = 0.95
    clip: float = 0.2
    """The surrogate's clip range."""
    value_coef: float = 0.5
    max_grad_norm: float = 0.5
    kl_coef: float = 1.0
    """lambda in Eq. 7: the weight of KL(pi || prior); 0 switches the prior off."""
    target_kl: float | None = None
    """Stop an update's epochs once the minibatch KL(pi_old || pi) passes 1.5 x this (as SB3 does); None: never."""
    lr_schedule: str = "constant"
    """'constant', or 'linear': lr x the fraction of the run's iterations left (SB3's linear schedule)."""
    average_decay: float = 0.0
    """Deploy an exponential moving average of the policy's weights with this decay (`PolicyAverage`) instead
    of the last policy; 0 deploys the last policy (the paper)."""

    bounds = {"lr": "> 0", "epochs": ">= 1", "minibatch_size": ">= 1", "gamma": "(0, 1]", "gae_lambda": "[0, 1]",
              "clip": "> 0", "value_coef": ">= 0", "max_grad_norm": "> 0", "kl_coef": ">= 0", "target_kl": "> 0",
              "average_decay": "[0, 1)"}

    def __post_init__(self):
        super().__post_init__()
        if self.lr_schedule not in ("constant", "linear"):
            raise ConfigError(f"lr_schedule must be 'constant' or 'linear', got {self.lr_schedule!r}")

    def learning_rate(self, progress_remaining: float) -> float:
        """The step size when `progress_remaining` (1 at the first iteration, towards 0 at the last) is left."""
        return self.lr * (progress_remaining if self.lr_schedule == "linear" else 1.0)


def progress_remaining(iteration: int, iterations: int) -> float:
    """SB3's progress_remaining for 1-based `iteration` of `iterations`: 1 at the first, 1/iterations at the last."""
    return 1.0 - (iteration - 1) / max(iterations, 1)


class ActorCritic(nn.Module):
    """The policy (a `GaussianMLPPolicy`, or any policy module with the same interface such as
    `SubgoalPolicy`; saved and evaluated on its own) and a value network on the policy's normalised inputs."""

    def __init__(self, obs_dim: int, act_dim: int, hidden: tuple[int, ...] = (256, 256, 256), cell_size: float = 1.0,
                 init_log_std: float = float(np.log(0.1)), goal_input: str = "absolute",
                 policy: nn.Module | None = None, value_hidden: tuple[int, ...] | None = None):
        super().__init__()
        self.policy = policy if policy is not None else GaussianMLPPolicy(
            obs_dim, act_dim, hidden=hidden, cell_size=cell_size, init_log_std=init_log_std, activation="relu",
            goal_input=goal_input)
        self.value = mlp(obs_dim, 1, hidden if value_hidden is None else value_hidden)

    def v(self, obs: torch.Tensor) -> torch.Tensor:
        return self.v_normalized(self.policy.normalizer(obs))

    def v_normalized(self, z: torch.Tensor) -> torch.Tensor:
        """V from inputs already normalised (PPO normalises its batch once per update)."""
        return self.value(z).squeeze(-1)


class PolicyAverage:
    """The policy a run deploys: an exponential moving average of the trained policy's weights
    (`PPOConfig.average_decay`; Polyak averaging), or, with decay 0, the trained policy itself. Training is
    unchanged; buffers (the input normaliser's statistics) are copied, not averaged."""

    def __init__(self, policy: nn.Module, decay: float):
        self.decay = decay
        self.policy = copy.deepcopy(policy) if decay > 0 else policy

    @property
    def averaging(self) -> bool:
        return self.decay > 0

    @torch.no_grad()
    def update(self, policy: nn.Module) -> None:
        """Move the average towards `policy` (after an iteration's update)."""
        self._blend(policy, 1.0 - self.decay)

    @torch.no_grad()
    def restart(self, policy: nn.Module) -> None:
        """Make the average `policy` itself (once it is pre-trained, before the first iteration)."""
        self._blend(policy, 1.0)

    def _blend(self, policy: nn.Module, weight: float) -> None:
        if not self.averaging:
            return
        for avg, p in zip(self.policy.parameters(), policy.parameters(), strict=True):
            avg.lerp_(p, weight)
        for avg, b in zip(self.policy.buffers(), policy.buffers(), strict=True):
            avg.copy_(b)

    def state_dict(self) -> dict[str, Any]:
        return self.policy.state_dict()

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.policy.load_state_dict(state)


@dataclass
class Batch:
    obs: torch.Tensor
    actions: torch.Tensor
    log_probs: torch.Tensor
    advantages: torch.Tensor
    returns: torch.Tensor
    prior_mean: torch.Tensor
    prior_std: torch.Tensor


def ppo_update(ac: ActorCritic, optimizer: torch.optim.Optimizer, batch: Batch, cfg: PPOConfig,
               gen: torch.Generator, update_policy: bool = True, progress: float = 1.0) -> dict[str, float]:
    """Clipped surrogate - kl_coef * KL(pi || prior) and a value loss, over `epochs` passes of minibatches.

    With ``update_policy=False`` only the value network learns (the warm-up of the first iterations).
    `progress` is the run's progress_remaining, for `cfg.lr_schedule`.
    """
    for group in optimizer.param_groups:
        group["lr"] = cfg.learning_rate(progress)
    n = len(batch.obs)
    with torch.no_grad():  # what the networks read of the batch that no update of their weights changes
        prepared, value_inputs = ac.policy.prepare(batch.obs), ac.policy.normalizer(batch.obs)
    with_prior = cfg.kl_coef > 0  # at weight 0 the KL term's gradient is zero: it is not computed at all
    columns = (prepared, value_inputs, batch.actions, batch.log_probs, batch.advantages, batch.returns,
               *((batch.prior_mean, batch.prior_std) if with_prior else ()))
    stats = {"policy_loss": 0.0, "value_loss": 0.0, "kl_prior": 0.0, "approx_kl": 0.0, "clip_frac": 0.0}
    count, epochs_run, kl_passed = 0, 0, False
    for _ in range(cfg.epochs):
        if kl_passed:
            break
        epochs_run += 1
        # the epoch's order applied to each column once, so that a minibatch is a slice of each, not a gather
        order = torch.randperm(n, generator=gen)
        shuffled = [c[order] for c in columns]
        for start in range(0, n, cfg.minibatch_size):
            z, v_in, actions, old_log_probs, adv, returns, *prior = (
                c[start:start + cfg.minibatch_size] for c in shuffled)
            mean, log_std = ac.policy.from_prepared(z)
            log_prob = gaussian_log_prob(actions, mean, log_std)
            log_ratio = log_prob - old_log_probs
            ratio = log_ratio.exp()
            with torch.no_grad():
                approx_kl = float((ratio - 1 - log_ratio).mean())  # Schulman's k3 estimator, always >= 0
            if update_policy and cfg.target_kl is not None and approx_kl > 1.5 * cfg.target_kl:
                kl_passed = True
                break
            adv = (adv - adv.mean()) / (adv.std() + 1e-8) if len(adv) > 1 else adv
            surrogate = torch.min(ratio * adv, ratio.clamp(1 - cfg.clip, 1 + cfg.clip) * adv).mean()
            policy_loss = -surrogate
            if with_prior:
                kl_prior = gaussian_kl(mean, log_std.exp(), *prior).mean()
                policy_loss = policy_loss + cfg.kl_coef * kl_prior
            value_loss = (ac.v_normalized(v_in) - returns).pow(2).mean()
            loss = cfg.value_coef * value_loss + (policy_loss if update_policy else 0.0)
            optimizer.zero_grad()
            loss.backward()
            nn.utils.clip_grad_norm_(ac.parameters(), cfg.max_grad_norm)
            optimizer.step()
            with torch.no_grad():
                stats["policy_loss"] += float(policy_loss)
                stats["value_loss"] += float(value_loss)
                stats["kl_prior"] += float(kl_prior) if with_prior else 0.0
                stats["approx_kl"] += approx_kl
                stats["clip_frac"] += float(((ratio - 1).abs() > cfg.clip).float().mean())
            count += 1
    return {**{k: v / max(count, 1) for k, v in stats.items()}, "ppo_epochs": float(epochs_run)}
