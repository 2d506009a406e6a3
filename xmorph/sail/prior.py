"""The action prior p_a(a|s) = N(g(s, f(s)), sigma^2) (Eq. 8): the state predictor proposes where to go next, the
imitator's inverse dynamics says how. It regularises PPO through a KL term and initialises the policy."""

from __future__ import annotations

import torch

from xmorph.sail.inverse import InverseDynamics
from xmorph.sail.spaces import StateSpace
from xmorph.sail.vae import StatePredictor


class ActionPrior:
    def __init__(self, predictor: StatePredictor, inverse: InverseDynamics, space: StateSpace, sigma: float = 0.1,
                 low: float | None = -1.0, high: float | None = 1.0):
        self.predictor, self.inverse, self.space = predictor, inverse, space
        self.sigma, self.low, self.high = sigma, low, high

    @torch.no_grad()
    def target(self, body_states: torch.Tensor, goals: torch.Tensor | None = None) -> torch.Tensor:
        """f(P(s)): the next state (or subgoal) the imitator should head for; `goals` (cells) for a
        goal-conditioned predictor."""
        return self.predictor(self.space(body_states), goals)

    @torch.no_grad()
    def mean(self, body_states: torch.Tensor, goals: torch.Tensor | None = None) -> torch.Tensor:
        """g(s, f(P(s))), clipped to the action bounds (unless they are None)."""
        mean = self.inverse(body_states, self.target(body_states, goals))
        return mean if self.low is None else mean.clamp(self.low, self.high)

    def std(self, like: torch.Tensor) -> torch.Tensor:
        return torch.full_like(like, self.sigma)

    def distribution(self, body_states: torch.Tensor, goals: torch.Tensor | None = None) -> torch.distributions.Normal:
        mean = self.mean(body_states, goals)
        return torch.distributions.Normal(mean, self.std(mean))
