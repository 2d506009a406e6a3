"""xmorph: cross-morphology imitation learning by state alignment (SAIL and beyond).

    from xmorph import SAIL, evaluate_policy, make_maze_env
    model = SAIL(expert="point", imitator="ant", maze="umaze").learn(200_000)
    print(evaluate_policy(model, make_maze_env("ant", "umaze"), episodes=100).success_rate)
"""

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

from xmorph.baselines.airl import AIRL  # noqa: E402
from xmorph.baselines.bc import BC  # noqa: E402
from xmorph.baselines.dense_ppo import PPO  # noqa: E402
from xmorph.baselines.gail import BCGAIL, GAIL  # noqa: E402
from xmorph.controller import GoalController  # noqa: E402
from xmorph.errors import XmorphError  # noqa: E402
from xmorph.evaluate import evaluate_policy  # noqa: E402
from xmorph.maze import Maze, get_maze, list_mazes, register_maze  # noqa: E402
from xmorph.methods import METHODS  # noqa: E402
from xmorph.morphology import Morphology, get_morphology, list_morphologies, register_morphology  # noqa: E402
from xmorph.registration import env_id, make_maze_env, make_task_env, register_maze_envs  # noqa: E402
from xmorph.rl.policy import load_policy  # noqa: E402
from xmorph.sail.algorithm import SAIL, SAILConfig  # noqa: E402

__version__ = "0.1.0"

register_maze_envs()

__all__ = [
    "AIRL", "BC", "BCGAIL", "GAIL", "METHODS", "Maze", "Morphology", "PPO", "SAIL", "SAILConfig", "GoalController",
    "XmorphError", "env_id", "evaluate_policy", "get_maze", "get_morphology", "list_mazes", "list_morphologies",
    "load_policy", "make_maze_env", "make_task_env", "register_maze", "register_morphology",
]
