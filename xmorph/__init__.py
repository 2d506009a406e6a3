"""xmorph: cross-morphology imitation learning by state alignment (SAIL and beyond)."""

import os as _os
import warnings as _warnings

# Headless machines: MuJoCo renders offscreen through EGL; glfw (imported by Gymnasium's renderer) only warns
# that there is no X display, which says nothing useful here.
_os.environ.setdefault("MUJOCO_GL", "egl")
_warnings.filterwarnings("ignore", message=r".*X11: The DISPLAY environment variable is missing")
try:  # gymnasium-robotics prints a notice about its Adroit hands on every import; xmorph does not use them.
    import farama_notifications as _fn

    _fn.notifications.pop("gymnasium_robotics", None)
except ImportError:  # pragma: no cover
    pass

from xmorph.errors import XmorphError  # noqa: E402
from xmorph.maze import Maze, get_maze, list_mazes, register_maze  # noqa: E402
from xmorph.morphology import Morphology, get_morphology, list_morphologies, register_morphology  # noqa: E402
from xmorph.registration import env_id, make_maze_env, make_task_env, register_maze_envs  # noqa: E402

__version__ = "0.1.0"

register_maze_envs()

__all__ = [
    "Maze", "Morphology", "XmorphError", "env_id", "get_maze", "get_morphology", "list_mazes",
    "list_morphologies", "make_maze_env", "make_task_env", "register_maze", "register_morphology",
]
