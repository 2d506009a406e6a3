"""The SAIL policy of a cross-morphology run: the imitator's controller, steered at the state predictor's subgoals.

    pi(a | s) = N(c_theta(o, aim(f(p, goal) - p)), sigma^2)

with o the body's observation, p its goal-space position, f the (frozen) state predictor trained on the expert's
goal-space trajectories, c_theta a trainable copy of the body's goal-conditioned controller and `aim` pushing
subgoals closer than `min_subgoal_cells` out to that distance (`xmorph.goals.aim_through`). At the start
c_theta is the controller, so the policy *is* the action prior N(g(s, f(s)), sigma^2): the paper's pre-training
of the policy onto the prior (Section 4.5) holds exactly instead of approximately, on every state rather than
on the states that pre-training happened to visit. PPO with the KL prior then adapts the controller's gait to
the maze; the frozen original stays the prior.

The paper's choice, a fresh MLP distilled from the prior, is `SAILConfig(policy="mlp")`: it matches the prior
only as well as the distillation on the pre-training states went (the first iterations' `kl_prior` metric shows
how far off it starts), and states outside those get whatever the MLP extrapolates.
"""

from __future__ import annotations

import copy
from typing import Any

import numpy as np
import torch
from torch import nn

from xmorph.rl.policy import GaussianMLPPolicy
from xmorph.goals import aim_through, flatten_goal_obs
from xmorph.rl.nets import Normalizer
from xmorph.sail.vae import StatePredictor


class SubgoalPolicy(nn.Module):
    """A Gaussian policy on flattened maze inputs [observation, position/cell, goal/cell] (like
    `GaussianMLPPolicy`), whose mean is a controller copy steered at f(position, goal)."""

    def __init__(self, obs_dim: int, act_dim: int, controller: dict[str, Any], predictor: dict[str, Any],
                 cell_size: float, init_log_std: float = float(np.log(0.1)), min_subgoal_cells: float = 0.0):
        super().__init__()
        self.kwargs = {"obs_dim": obs_dim, "act_dim": act_dim, "controller": dict(controller),
                       "predictor": dict(predictor), "cell_size": cell_size, "init_log_std": init_log_std,
                       "min_subgoal_cells": min_subgoal_cells}
        self.min_subgoal_cells = min_subgoal_cells
        self.controller = GaussianMLPPolicy(**controller)
        self.predictor = StatePredictor(**predictor)
        self.predictor.requires_grad_(False)
        self.log_std = nn.Parameter(torch.full((act_dim,), float(init_log_std)))
        self.normalizer = Normalizer(obs_dim)
        """Of the flattened inputs; the policy's mean does not use it, the value network (`ActorCritic.v`) does."""
        self.cell_size = cell_size
        self.inputs = flatten_goal_obs
        self._body = obs_dim - 4

    @classmethod
    def from_parts(cls, controller: GaussianMLPPolicy, predictor: StatePredictor, obs_dim: int,
                   sigma: float, min_subgoal_cells: float = 0.0) -> SubgoalPolicy:
        """A policy equal to the prior: a copy of `controller`, `predictor`'s weights, std `sigma`, subgoals
        aimed through as the prior's inverse model aims them (`min_subgoal_cells`)."""
        policy = cls(obs_dim, controller.kwargs["act_dim"], controller.kwargs, predictor.kwargs,
                     cell_size=controller.kwargs["cell_size"], init_log_std=float(np.log(sigma)),
                     min_subgoal_cells=min_subgoal_cells)
        policy.controller.load_state_dict(copy.deepcopy(controller.state_dict()))
        policy.predictor.load_state_dict(predictor.state_dict())
        return policy

    def _split(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        d = self._body
        return x[..., :d], x[..., d:d + 2], x[..., d + 2:d + 4]

    def forward(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        return self.from_prepared(self.prepare(x))

    def prepare(self, x: torch.Tensor) -> torch.Tensor:
        """The controller's normalised inputs [observation, subgoal relative to the position]: f is frozen, so
        PPO computes them once per batch (`ppo_update`), not once per minibatch."""
        observation, position, goal = self._split(x)
        subgoal = self.predictor(position, goal if self.predictor.context_dim else None)  # frozen: no gradient
        relative = aim_through(subgoal - position, self.min_subgoal_cells)
        return self.controller.prepare(torch.cat([observation, relative], dim=-1))

    def from_prepared(self, z: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """(mean, log_std) from `prepare`'s output."""
        mean, _ = self.controller.from_prepared(z)
        return mean, self.log_std.expand(z.shape[:-1] + self.log_std.shape)

    def numpy_mean(self):
        """A frozen numpy copy of the mean, ``mean(x) -> action``, for per-step acting."""
        predict, controller, d = self.predictor.numpy_forward(), self.controller.numpy_mean(), self._body
        min_cells = self.min_subgoal_cells
        conditioned = self.predictor.context_dim > 0

        def mean(x: np.ndarray) -> np.ndarray:
            position, goal = x[..., d:d + 2], x[..., d + 2:d + 4]
            subgoal = predict(position, goal if conditioned else None)
            return controller(np.concatenate([x[..., :d], aim_through(subgoal - position, min_cells)], axis=-1))

        return mean

    def frozen_act(self):
        mean_of, cell = self.numpy_mean(), self.cell_size
        return lambda obs: np.clip(mean_of(flatten_goal_obs(obs, cell)), -1.0, 1.0)

