"""The shared goal space: where a body is, in maze-cell units, whatever the body.

A projection picks the root's x and y out of a body's state and divides by the body's cell size, so a point
mass in 1 m cells and an ant in 4 m cells that stand in the same cell have the same goal-space coordinates.
This space is what the state predictor is trained on and what the Wasserstein critic compares across bodies.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch


@dataclass(frozen=True)
class GoalProjection:
    """``goal = state[..., index] / cell_size``; `lift` maps goal-space points back to metres."""

    index: tuple[int, int] = (0, 1)
    cell_size: float = 1.0

    def __call__(self, state: np.ndarray) -> np.ndarray:
        return np.asarray(state)[..., list(self.index)] / self.cell_size

    def from_metres(self, xy: np.ndarray) -> np.ndarray:
        return np.asarray(xy, dtype=np.float64) / self.cell_size

    def lift(self, goal: np.ndarray) -> np.ndarray:
        """Goal-space coordinates (cells) to metres in this body's world."""
        return np.asarray(goal, dtype=np.float64) * self.cell_size

    @property
    def dim(self) -> int:
        return len(self.index)


# Policy inputs: what a network sees of a goal-dict observation (a maze) or a flat one (a standard task).

def flatten_goal_obs(obs: dict[str, np.ndarray], cell_size: float) -> np.ndarray:
    """The network input for a maze: the body's observation, then position and goal in cell units.
    Works on one observation or on stacked batches."""
    return np.concatenate([obs["observation"], obs["achieved_goal"] / cell_size, obs["desired_goal"] / cell_size],
                          axis=-1)


def norm_last(v: np.ndarray) -> np.ndarray:
    """``np.linalg.norm(v, axis=-1, keepdims=True)``, the same numbers without its Python overhead (a third of
    its cost on the one 2-vector that a policy reads each step)."""
    return np.sqrt(np.add.reduce(v * v, axis=-1, keepdims=True))


def aim_through(relative, min_cells: float):
    """Push subgoals closer than `min_cells` out to that distance, in the same direction (torch or numpy).

    A controller trained on subgoals some distance away slows down short of a close one, and can hover near
    the maze goal without reaching the success radius; aiming beyond a close subgoal makes the body walk through
    it (docs/why-defaults.md, the cross-body preset). 0 leaves subgoals as they are."""
    if not min_cells:
        return relative
    if isinstance(relative, torch.Tensor):
        distance = relative.norm(dim=-1, keepdim=True).clamp_min(1e-6)
        return relative * torch.clamp(min_cells / distance, min=1.0)
    distance = np.maximum(norm_last(relative), 1e-6)
    return relative * np.maximum(min_cells / distance, 1.0)


def relative_goal_obs(obs: dict[str, np.ndarray], cell_size: float) -> np.ndarray:
    """The input of a maze-independent controller: the body's observation, then the goal relative to the
    body in cell units (no absolute position, so what it learns in one place holds everywhere)."""
    return np.concatenate([obs["observation"], (obs["desired_goal"] - obs["achieved_goal"]) / cell_size], axis=-1)


def flat_obs(obs: np.ndarray, cell_size: float) -> np.ndarray:
    """The input for a task with flat observations (a standard Gymnasium task): the observation itself."""
    return np.asarray(obs, dtype=np.float64)


GOAL_INPUTS = {"absolute": flatten_goal_obs, "relative": relative_goal_obs, "flat": flat_obs}
