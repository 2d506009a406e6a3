"""A scripted point-mass expert for any maze: shortest path over the grid, then a PD controller along it.

The planner runs breadth-first search from the point's cell to the goal's cell; the controller steers at the
centre of the next cell on the path (at the goal itself once in the goal cell), so it turns corners through
cell centres and never cuts into a wall. Optional Gaussian action noise makes demonstrations less uniform.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from xmorph.maze import Cell, Maze


@dataclass
class PointMazeExpert:
    """``expert(obs) -> action`` for a point mass in `maze` (observation = [x, y, vx, vy], goals in metres)."""

    maze: Maze
    cell_size: float = 1.0
    kp: float = 10.0
    """Proportional gain on the position error in cells (the action saturates at 1)."""
    kd: float = 1.0
    """Derivative gain on the velocity in cells per second."""
    noise: float = 0.0
    """Standard deviation of Gaussian noise added to the action, before clipping to [-1, 1]."""
    seed: int | None = None

    def __post_init__(self) -> None:
        self.rng = np.random.default_rng(self.seed)
        self._paths: dict[tuple[Cell, Cell], list[Cell]] = {}

    def waypoint(self, position: np.ndarray, goal: np.ndarray) -> np.ndarray:
        """The point to steer at, in cell units, given the position and goal in cell units."""
        here, there = self.maze.cell_of(position), self.maze.cell_of(goal)
        if here == there or not self.maze.is_free(here):
            return goal
        key = (here, there)
        if key not in self._paths:
            self._paths[key] = self.maze.shortest_path(here, there)
        path = self._paths[key]
        return self.maze.cell_center(path[1]) if len(path) >= 2 else goal

    def __call__(self, obs: dict[str, np.ndarray]) -> np.ndarray:
        position = obs["achieved_goal"] / self.cell_size
        goal = obs["desired_goal"] / self.cell_size
        velocity = obs["observation"][2:4] / self.cell_size
        target = self.waypoint(position, goal)
        action = self.kp * (target - position) - self.kd * velocity
        if self.noise > 0:
            action = action + self.action_noise()
        return np.clip(action, -1.0, 1.0)

    def action_noise(self) -> np.ndarray:
        """This step's noise on the action: independent N(0, noise^2) draws."""
        return self.noise * self.rng.standard_normal(2)
