"""AIRL, state-only (Fu et al., 2018): logit = f(s, s') - log pi(a|s) with f = g(s) + gamma h(s') - h(s); the
reward is the logit, log D - log(1 - D). The reward shaping g sees states only, so it transfers across
dynamics."""

from __future__ import annotations

from typing import ClassVar

import torch
from torch import nn

from xmorph.baselines.adversarial import AdversarialImitation, Discriminator
from xmorph.config import ConfigError
from xmorph.rl.nets import mlp
from xmorph.rl.ppo import gaussian_log_prob


class AIRLDiscriminator(Discriminator):
    def __init__(self, state_dim: int, hidden: tuple[int, ...], gamma: float):
        super().__init__(state_dim)
        self.gamma = gamma
        self.g = mlp(state_dim, 1, hidden, nn.Tanh)
        self.h = mlp(state_dim, 1, hidden, nn.Tanh)

    def f(self, s: torch.Tensor, s_next: torch.Tensor, done: torch.Tensor) -> torch.Tensor:
        """AIRL's f(s, s') = g(s) + gamma (1 - done) h(s') - h(s)."""
        x, y = self.state_norm(s), self.state_norm(s_next)
        return (self.g(x) + self.gamma * (1.0 - done)[:, None] * self.h(y) - self.h(x)).squeeze(-1)

    def logits(self, s, a, s_next, done, log_pi) -> torch.Tensor:
        return self.f(s, s_next, done) - log_pi

    @torch.no_grad()
    def reward(self, s, a, s_next, done, log_pi) -> torch.Tensor:
        return self.logits(s, a, s_next, done, log_pi)


class AIRL(AdversarialImitation):
    """Adversarial inverse reinforcement learning (state-only) on xmorph's PPO."""

    name: ClassVar[str] = "airl"
    label: ClassVar[str] = "AIRL"
    absorbs_failures: ClassVar[bool] = True

    def _check_inputs(self) -> None:
        if self.config.maze:
            raise ConfigError("AIRL needs log pi(a|s) at the expert's states, which in a maze lack the goal the "
                              "policy sees: run it on a Gymnasium task (maze None)")

    def _discriminator(self) -> AIRLDiscriminator:
        return AIRLDiscriminator(self.task.state_dim, self.config.disc_hidden, self.config.ppo.gamma)

    def _expert_log_pi(self, index: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
        """log pi(a|s) of the expert's actions, from the policy's inputs at the expert's states."""
        mean, log_std = self.ac.policy(self.expert_inputs[index])
        return gaussian_log_prob(actions, mean, log_std)
