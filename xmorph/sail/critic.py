"""The Wasserstein critic (Section 4.3): a WGAN-GP potential phi on states, expert against imitator.

phi is trained to maximise E_expert[phi] - E_imitator[phi] under a gradient penalty that keeps it close to
1-Lipschitz (Gulrajani et al., 2017); the gap is then an estimate of the Wasserstein-1 distance between the two
state distributions. The reward for a transition is r(s_t, s_t+1) = scale * (phi(s_t+1) - E_expert[phi]) with
scale 1/T in the paper (Eq. 6).

Two fixes over the authors' code: E_expert[phi] is computed once per iteration, after the critic is trained
(they recompute it over all expert states at every environment step, which made an iteration several times
slower), and the critic is trained on the same next states that the reward is computed on.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import torch
from torch import nn

from xmorph.rl.nets import Normalizer, adam, as_tensor, mlp


class WassersteinCritic(nn.Module):
    def __init__(self, state_dim: int, hidden: Sequence[int] = (256, 256, 256), lr: float = 3e-4,
                 gp_weight: float = 1.0, reward_scale: float = 1.0):
        super().__init__()
        self.normalizer = Normalizer(state_dim)
        self.phi = mlp(state_dim, 1, hidden)
        self.gp_weight, self.reward_scale = gp_weight, reward_scale
        self.optimizer = adam(self.phi.parameters(), lr=lr, betas=(0.5, 0.99))
        self.register_buffer("expert_mean", torch.zeros(()))

    def forward(self, states: torch.Tensor) -> torch.Tensor:
        return self.phi(self.normalizer(states)).squeeze(-1)

    def gradient_penalty(self, expert: torch.Tensor, imitator: torch.Tensor, gen: torch.Generator) -> torch.Tensor:
        eps = torch.rand(len(expert), 1, generator=gen)
        mix = (eps * expert + (1 - eps) * imitator).requires_grad_(True)
        grad, = torch.autograd.grad(self.phi(self.normalizer(mix)).sum(), mix, create_graph=True)
        # The penalty is on the gradient in normalised coordinates, where the distances are measured.
        grad = grad * self.normalizer.std
        return (grad.norm(dim=-1) - 1.0).pow(2).mean()

    def fit(self, expert_states: np.ndarray | torch.Tensor, imitator_states: np.ndarray | torch.Tensor,
            steps: int = 30, batch_size: int = 2048, seed: int = 0) -> float:
        """`steps` critic updates; afterwards the expert mean of phi is refreshed. Returns the W estimate."""
        expert, imitator = as_tensor(expert_states), as_tensor(imitator_states)
        gen = torch.Generator().manual_seed(seed)
        for _ in range(steps):
            n = min(batch_size, len(expert), len(imitator))
            e = expert[torch.randint(len(expert), (n,), generator=gen)]
            i = imitator[torch.randint(len(imitator), (n,), generator=gen)]
            gap = self(e).mean() - self(i).mean()
            loss = -gap + self.gp_weight * self.gradient_penalty(e, i, gen)
            self.optimizer.zero_grad()
            loss.backward()
            self.optimizer.step()
        self.refresh_expert_mean(expert)
        return self.wasserstein(expert, imitator)

    @torch.no_grad()
    def refresh_expert_mean(self, expert_states: np.ndarray | torch.Tensor) -> None:
        self.expert_mean.copy_(self(as_tensor(expert_states)).mean())

    @torch.no_grad()
    def wasserstein(self, expert_states: np.ndarray | torch.Tensor, imitator_states: np.ndarray | torch.Tensor) -> float:
        return float(self(as_tensor(expert_states)).mean() - self(as_tensor(imitator_states)).mean())

    @torch.no_grad()
    def reward(self, next_states: np.ndarray | torch.Tensor) -> torch.Tensor:
        """scale * (phi(s_t+1) - E_expert[phi]); uses the expert mean cached by the last `fit`."""
        return self.reward_scale * (self(as_tensor(next_states)) - self.expert_mean)
