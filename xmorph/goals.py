"""The shared goal space: where a body is, in maze-cell units, whatever the body.

A projection picks the root's x and y out of a body's state and divides by the body's cell size, so a point
mass in 1 m cells and an ant in 4 m cells that stand in the same cell have the same goal-space coordinates.
This space is what the state predictor is trained on and what the Wasserstein critic compares across bodies.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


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
