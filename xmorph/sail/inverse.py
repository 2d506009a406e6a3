"""Inverse dynamics g(s, s') -> a of the imitator's own body (Section 4.2), with a replay of its transitions.

``g`` takes the imitator's body state s and a target t in the SAIL state space (the next state of the same body,
or a goal-space subgoal for another body) and returns the action that takes s towards t. Its input is the
normalised state and the normalised offset t - P(s), where P projects the body state into the SAIL space; a
residual MLP maps it to the action, trained by MSE on the imitator's own transitions (s_t, P(s_{t+k}), a_t).

It is pre-trained on transitions of an exploratory policy (plus the demonstrations when the expert has the same
body) and then refit online from a replay of recent rollouts. The authors refit on the last batch only, which
forgets; a replay keeps what was learnt.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import torch
from torch import nn
from torch.nn import functional as F

from xmorph.goals import aim_through
from xmorph.rl.nets import Normalizer, adam, as_tensor
from xmorph.sail.spaces import StateSpace


class _ResidualBlock(nn.Module):
    def __init__(self, width: int):
        super().__init__()
        self.fc1, self.fc2 = nn.Linear(width, width), nn.Linear(width, width)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return F.relu(x + self.fc2(F.relu(self.fc1(x))))


class TransitionReplay:
    """A ring buffer of (state, target, action) for the inverse model."""

    def __init__(self, state_dim: int, target_dim: int, act_dim: int, capacity: int):
        self.capacity, self.size, self.pos = capacity, 0, 0
        self.states = np.zeros((capacity, state_dim), np.float32)
        self.targets = np.zeros((capacity, target_dim), np.float32)
        self.actions = np.zeros((capacity, act_dim), np.float32)

    def add(self, states: np.ndarray, targets: np.ndarray, actions: np.ndarray) -> None:
        for start in range(0, len(states), self.capacity):
            s, t, a = (x[start:start + self.capacity] for x in (states, targets, actions))
            idx = (self.pos + np.arange(len(s))) % self.capacity
            self.states[idx], self.targets[idx], self.actions[idx] = s, t, a
            self.pos = int((self.pos + len(s)) % self.capacity)
            self.size = int(min(self.capacity, self.size + len(s)))

    def sample(self, batch_size: int, rng: np.random.Generator) -> tuple[torch.Tensor, ...]:
        idx = rng.integers(0, self.size, size=batch_size)
        return as_tensor(self.states[idx]), as_tensor(self.targets[idx]), as_tensor(self.actions[idx])

    def state_dict(self) -> dict:
        n = self.size
        return {"states": self.states[:n].copy(), "targets": self.targets[:n].copy(),
                "actions": self.actions[:n].copy(), "pos": self.pos, "capacity": self.capacity}

    def load_state_dict(self, d: dict) -> None:
        n = len(d["states"])
        self.states[:n], self.targets[:n], self.actions[:n] = d["states"], d["targets"], d["actions"]
        self.size, self.pos = n, int(d["pos"])


def transitions(states: Sequence[np.ndarray], actions: Sequence[np.ndarray], space: StateSpace, k: int):
    """(s_t, P(s_{t+k}), a_t) for each trajectory; the target is clipped at the trajectory's last state."""
    S, T, A = [], [], []
    for s, a in zip(states, actions):
        t = np.arange(len(a))
        S.append(s[:-1])
        T.append(space(s[np.minimum(t + k, len(s) - 1)]))
        A.append(a)
    return np.concatenate(S), np.concatenate(T), np.concatenate(A)


class _LearnsFromReplay(nn.Module):
    """An inverse model g(s, target) -> a that is fit by MSE on a replay of the imitator's transitions."""

    def _setup_replay(self, state_dim: int, target_dim: int, act_dim: int, capacity: int, lr: float) -> None:
        self.replay = TransitionReplay(state_dim, target_dim, act_dim, capacity)
        self.optimizer = adam(self.parameters(), lr=lr)

    def add(self, states: np.ndarray, targets: np.ndarray, actions: np.ndarray) -> None:
        self.replay.add(states, targets, actions)

    def update(self, steps: int, batch_size: int, rng: np.random.Generator) -> float:
        """`steps` Adam steps on minibatches from the replay; returns the mean MSE."""
        total = 0.0
        for _ in range(steps):
            s, t, a = self.replay.sample(batch_size, rng)
            loss = F.mse_loss(self(s, t), a)
            self.optimizer.zero_grad()
            loss.backward()
            self.optimizer.step()
            total += float(loss.detach())
        return total / max(steps, 1)

    @torch.no_grad()
    def error(self, states: np.ndarray, targets: np.ndarray, actions: np.ndarray) -> float:
        """Mean absolute action error on held-out transitions."""
        return float((self(as_tensor(states), as_tensor(targets)) - as_tensor(actions)).abs().mean())


class InverseDynamics(_LearnsFromReplay):
    def __init__(self, state_dim: int, act_dim: int, space: StateSpace, hidden: int = 256, blocks: int = 2,
                 capacity: int = 200_000, lr: float = 1e-3):
        super().__init__()
        self.space = space
        self.state_norm = Normalizer(state_dim)
        self.target_norm = Normalizer(space.dim)
        self.inp = nn.Linear(state_dim + space.dim, hidden)
        self.blocks = nn.Sequential(*[_ResidualBlock(hidden) for _ in range(blocks)])
        self.out = nn.Linear(hidden, act_dim)
        self._setup_replay(state_dim, space.dim, act_dim, capacity, lr)

    def forward(self, s: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
        offset = self.target_norm(target) - self.target_norm(self.space(s))
        x = torch.cat([self.state_norm(s), offset], dim=-1)
        return self.out(self.blocks(F.relu(self.inp(x))))

    def fit_normalizers(self, states: np.ndarray) -> None:
        self.state_norm.fit(states)
        self.target_norm.fit(self.space(np.asarray(states)))


class GoalControllerInverse(_LearnsFromReplay):
    """A body's goal-conditioned controller (`xmorph.controller`) as the inverse model g_m(s, subgoal).

    The target is a goal-space subgoal (cells); the controller sees the body's observation and the subgoal
    relative to the body, pushed out to `min_subgoal_cells` when closer (`xmorph.goals.aim_through`). It is
    fine-tuned online like the plain inverse model, by hindsight: the position the body actually reached k steps
    later is the subgoal its action was good for.
    """

    def __init__(self, controller: nn.Module, state_dim: int, act_dim: int, cell_size: float,
                 goal_in_observation: bool, capacity: int = 200_000, lr: float = 1e-4,
                 min_subgoal_cells: float = 0.0):
        super().__init__()
        self.controller = controller
        self.cell_size, self.goal_in_observation = cell_size, goal_in_observation
        self.min_subgoal_cells = min_subgoal_cells
        self._setup_replay(state_dim, 2, act_dim, capacity, lr)

    def forward(self, s: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
        observation = s if self.goal_in_observation else s[..., 2:]
        relative = aim_through(target - s[..., :2] / self.cell_size, self.min_subgoal_cells)
        return self.controller(torch.cat([observation, relative], dim=-1))[0]

    def fit_normalizers(self, states: np.ndarray) -> None:
        """The controller keeps the normalisation it was trained with."""
