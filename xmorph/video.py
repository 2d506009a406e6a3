"""Watch the robot: episodes of a policy in a maze rendered offscreen from above, written as MP4 or GIF.

MuJoCo renders without a display through EGL or OSMesa (``MUJOCO_GL=egl``); MP4 goes through the ffmpeg that
the imageio-ffmpeg package bundles, GIF through Pillow. Nothing is downloaded at run time.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np
from tqdm.auto import tqdm

from xmorph.errors import XmorphError

FORMATS = (".mp4", ".gif")


def check_video_path(path: str | os.PathLike) -> Path:
    """`path` as a Path, refused unless it names a format `record_video` writes."""
    path = Path(path)
    if path.suffix.lower() not in FORMATS:
        raise XmorphError(f"--video {path}: the file must end in {' or '.join(FORMATS)}")
    return path


def overhead_camera(maze_env: Any, elevation: float = -75.0) -> mujoco.MjvCamera:
    """A free camera above the maze's centre, far enough to see all of it, tilted so that legs read."""
    rows, cols = maze_env.maze_spec.shape
    extent = max(rows, cols) * maze_env.cell_size  # metres
    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    cam.lookat[:] = (0.0, 0.0, 0.0)
    cam.distance = 0.55 * extent / math.tan(math.radians(45.0 / 2))  # the free camera's 45 degree field of view
    cam.elevation, cam.azimuth = elevation, 90.0
    return cam


def record_video(env: gym.Env, policy: Callable[[Any], np.ndarray], path: str | os.PathLike, episodes: int = 1,
                 seed: int = 10_000, every: int = 2, size: tuple[int, int] = (480, 480),
                 progress: bool = True) -> Path:
    """Render `episodes` episodes of `policy` (seeded as `evaluate_policy` seeds them) to `path` (.mp4 or
    .gif), one frame every `every` env steps, at the env's speed."""
    import imageio.v2 as imageio

    path = check_video_path(path)
    maze_env = env.unwrapped
    if not hasattr(maze_env, "maze_spec"):
        raise XmorphError("a video shows a maze episode; this env has no maze")
    if hasattr(policy, "actor"):  # a model: act on frozen weights
        policy = policy.actor()
    sim = maze_env.body_env.unwrapped
    try:
        renderer = mujoco.Renderer(sim.model, height=size[1], width=size[0])
    except Exception as exc:  # no display and no offscreen backend
        raise XmorphError(f"MuJoCo cannot render here ({exc}); set MUJOCO_GL=egl (or osmesa)") from None
    path.parent.mkdir(parents=True, exist_ok=True)
    fps = max(1, int(round(maze_env.metadata["render_fps"] / every)))
    options = {"fps": fps, "macro_block_size": 8} if path.suffix.lower() == ".mp4" else {"duration": 1000 / fps,
                                                                                         "loop": 0}
    camera = overhead_camera(maze_env)
    with imageio.get_writer(path, **options) as writer:
        for k in tqdm(range(episodes), desc="video", unit="ep", disable=not progress, leave=False):
            obs, _ = env.reset(seed=seed + k)
            if hasattr(policy, "reset"):
                policy.reset()
            done, t = False, 0
            while not done:
                if t % every == 0:
                    renderer.update_scene(sim.data, camera=camera)
                    writer.append_data(renderer.render())
                obs, _, terminated, truncated, _ = env.step(np.asarray(policy(obs), dtype=np.float64))
                done, t = terminated or truncated, t + 1
    renderer.close()
    return path
