"""Gymnasium ids for every (morphology, maze) pair: ``xmorph/{Body}Maze-{Maze}-v0``.

`import xmorph` registers the built-ins (e.g. ``xmorph/AntMaze-UMaze-v0``, ``xmorph/PointMaze-Large-v0``); a
morphology or maze registered later gets its ids at once. ``gym.make("xmorph:xmorph/AntMaze-UMaze-v0")`` also
works without importing xmorph first.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import tempfile
from collections.abc import Iterable
from pathlib import Path

import gymnasium as gym

from xmorph.errors import XmorphError
from xmorph.maze import REGISTRY as MAZES, get_maze, list_mazes
from xmorph.morphology import REGISTRY as MORPHOLOGIES, get_morphology, list_morphologies

ENTRY_POINT = "xmorph.maze_env:MazeEnv"


def title(name: str) -> str:
    return "".join(part.capitalize() for part in name.replace("-", "_").split("_"))


def env_id(morphology: str, maze: str) -> str:
    """The Gymnasium id of a (morphology, maze) pair, e.g. ``xmorph/AntMaze-UMaze-v0``."""
    return f"xmorph/{title(morphology)}Maze-{get_maze(maze).title}-v0"


def register_maze_envs(morphologies: Iterable[str] | None = None, mazes: Iterable[str] | None = None) -> None:
    for morph in morphologies if morphologies is not None else list_morphologies():
        for maze_name in mazes if mazes is not None else list_mazes():
            maze = get_maze(maze_name)
            env = f"xmorph/{title(morph)}Maze-{maze.title}-v0"
            gym.registry.pop(env, None)  # re-registration replaces, without gymnasium's override warning
            gym.register(env, entry_point=ENTRY_POINT, kwargs={"morphology": morph, "maze": maze.name},
                         max_episode_steps=maze.time_limit(morph))


def make_maze_env(morphology: str, maze: str, **kwargs) -> gym.Env:
    """`gym.make` of the pair's registered id (time limit included)."""
    return gym.make(env_id(morphology, maze), **kwargs)


def make_task_env(morphology: str, task: str | None = None, **kwargs) -> gym.Env:
    """The body's standard Gymnasium task on its own (modified) body: ``gym.make("Ant-v5", xml_file=...)`` for
    `heavy_ant`, for example. `task` overrides the morphology's `task` field.

    The compiled XML lives in a cache folder named by its content (`body_xml`), not in a temporary one, so
    that the env's spec can be made again later (Minari does, when it writes a dataset)."""

    morph = get_morphology(morphology)
    task = task or morph.task
    if task is None:
        raise XmorphError(f"morphology {morph.name!r} names no standard task (field 'task', e.g. Ant-v5)")
    return gym.make(task, xml_file=str(body_xml(morph.name)), **kwargs)


def body_xml(morphology: str) -> Path:
    """The morphology's compiled XML in $XMORPH_CACHE (default ~/.cache/xmorph)/bodies/<name>-<hash>/."""
    morph = get_morphology(morphology)
    root = Path(os.environ.get("XMORPH_CACHE", Path.home() / ".cache" / "xmorph")) / "bodies"
    root.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix=f"xmorph-{morph.name}-", dir=root) as tmp:
        xml = morph.write_xml(tmp, f"{morph.name}.xml")
        digest = hashlib.sha256(b"".join(p.read_bytes() for p in sorted(Path(tmp).iterdir()))).hexdigest()[:12]
        folder = root / f"{morph.name}-{digest}"
        if not folder.exists():
            try:
                shutil.copytree(tmp, folder)
            except FileExistsError:  # another process wrote the same body meanwhile
                pass
    return folder / xml.name


# A body or maze registered later gets its ids at once.
MORPHOLOGIES.listeners.append(lambda name: register_maze_envs(morphologies=[name]))
MAZES.listeners.append(lambda name: register_maze_envs(mazes=[name]))
