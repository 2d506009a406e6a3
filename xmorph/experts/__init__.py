"""Experts that produce demonstrations. `make_expert(name, env)` returns ``policy(obs) -> action``."""

from __future__ import annotations

from typing import Any

import gymnasium as gym

from xmorph.errors import UnknownNameError, XmorphError
from xmorph.experts.point import PointMazeExpert

EXPERTS = ("point",)


def make_expert(name: str, env: gym.Env, noise: float = 0.0, seed: int | None = None) -> Any:
    """The named expert for `env` (a MazeEnv, possibly wrapped)."""
    if name != "point":
        raise UnknownNameError("expert", name, EXPERTS)
    maze_env = env.unwrapped
    if maze_env.morphology.name != "point" and maze_env.morphology.base != "point":
        raise XmorphError(f"the scripted point expert drives a point mass, not {maze_env.morphology.name!r}")
    return PointMazeExpert(maze_env.maze_spec, cell_size=maze_env.cell_size, noise=noise, seed=seed)
