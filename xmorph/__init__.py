"""xmorph: cross-morphology imitation learning by state alignment (SAIL and beyond)."""

from xmorph.errors import XmorphError
from xmorph.maze import Maze, get_maze, list_mazes, register_maze
from xmorph.morphology import Morphology, get_morphology, list_morphologies, register_morphology
from xmorph.registration import env_id, make_maze_env, register_maze_envs

__version__ = "0.1.0"

register_maze_envs()

__all__ = [
    "Maze", "Morphology", "XmorphError", "env_id", "get_maze", "get_morphology", "list_mazes",
    "list_morphologies", "make_maze_env", "register_maze", "register_morphology",
]
