"""EnvBatch: like envs stepped together, their bodies' physics in parallel threads.

A maze env's step is the body's physics (MuJoCo's `mj_step`, which releases Python's GIL) wrapped in Python: the
body env's observation and reward, the maze's success and flip tests, the time limit. Stepped whole in threads,
one env's Python waits behind the other's for the GIL, and two threads collect hardly faster than one. A batch
steps its envs in lockstep instead: every env's physics at once in a pool of threads (the main thread takes one
share), then the maze's bookkeeping for all of them together in numpy. Each env's transitions are those of its
own `step`, bit for bit (tests/test_env_batch.py).

An env the batch cannot split so (another env class or wrapper, a body env whose `step` it does not know,
rendering to a window) is stepped whole by its own `step`, in the same threads.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import numpy as np
from gymnasium.envs.mujoco.ant_v5 import AntEnv
from gymnasium.envs.mujoco.humanoid_v5 import HumanoidEnv
from gymnasium.envs.mujoco.swimmer_v5 import SwimmerEnv
from gymnasium.wrappers import OrderEnforcing, PassiveEnvChecker, TimeLimit
from gymnasium_robotics.envs.maze.point import PointEnv

from xmorph.bodies import BodyEnv
from xmorph.maze_env import MazeEnv


def _physics(env, action: np.ndarray) -> None:
    env.do_simulation(action, env.frame_skip)


def _point_physics(env: PointEnv, action: np.ndarray) -> None:
    action = np.clip(action, -1.0, 1.0)
    env._clip_velocity()
    env.do_simulation(action, env.frame_skip)


def _body_physics(env: BodyEnv, action: np.ndarray) -> None:
    env.do_simulation(np.clip(action, env.action_space.low, env.action_space.high), env.frame_skip)


# What each body env's `step` does before its observation, keyed by that `step`: (physics, observation). The
# rest of those steps (their own reward, termination and info) is what a maze ignores.
_SPLITS: dict[Callable, tuple[Callable, Callable]] = {
    AntEnv.step: (_physics, lambda env: env._get_obs()),
    HumanoidEnv.step: (_physics, lambda env: env._get_obs()),
    SwimmerEnv.step: (_physics, lambda env: env._get_obs()),
    PointEnv.step: (_point_physics, lambda env: env._get_obs()[0]),
    BodyEnv.step: (_body_physics, lambda env: env._get_obs()),
}
_WRAPPERS = (TimeLimit, OrderEnforcing, PassiveEnvChecker)


def _maze_env_of(env) -> tuple[MazeEnv, int | None] | None:
    """The `MazeEnv` under `env` and its time limit, if nothing between them but Gymnasium's standard wrappers
    and the body env's `step` is one the batch can split; else None."""
    limit = None
    while env is not None and not isinstance(env, MazeEnv):
        if type(env) not in _WRAPPERS:
            return None
        if isinstance(env, TimeLimit):
            limit = env._max_episode_steps
        env = getattr(env, "env", None)
    if env is None or type(env).step is not MazeEnv.step or env.render_mode == "human":
        return None
    if type(env.body_env).step not in _SPLITS:
        return None
    return env, limit


class EnvBatch:
    """`envs` stepped in lockstep: ``batch.reset(k, seed)`` one of them, ``batch.step(ks, actions)`` those named.

    `step` returns, per env named, its observation, reward, terminated, truncated and ``info["success"]``."""

    def __init__(self, envs: Sequence, threads: int | None = None):
        self.envs = list(envs)
        self.threads = max(1, min(len(self.envs), threads or os.cpu_count() or 1))
        self._pool = ThreadPoolExecutor(self.threads - 1) if self.threads > 1 else None
        self._mazes = [_maze_env_of(env) for env in self.envs]
        self._elapsed = [0] * len(self.envs)

    def reset(self, k: int, seed: int | None = None) -> Any:
        self._elapsed[k] = 0
        obs, _ = self.envs[k].reset(seed=seed)
        return obs

    def step(self, ks: Sequence[int], actions: np.ndarray) -> tuple[list, np.ndarray, np.ndarray, np.ndarray,
                                                                    np.ndarray]:
        results: list = [None] * len(ks)

        def run(share: range) -> None:
            for j in share:
                k = ks[j]
                if self._mazes[k] is None:
                    results[j] = self.envs[k].step(actions[j])
                else:
                    body = self._mazes[k][0].body_env
                    _SPLITS[type(body).step][0](body, actions[j])

        shares = [range(i, len(ks), self.threads) for i in range(min(self.threads, len(ks)))]
        futures = [self._pool.submit(run, share) for share in shares[1:]] if self._pool else []
        run(shares[0])
        for future in futures:
            future.result()
        obs, rewards = [None] * len(ks), np.zeros(len(ks))
        terminated, truncated, success = (np.zeros(len(ks), bool) for _ in range(3))
        split = [j for j, k in enumerate(ks) if self._mazes[k] is not None]
        for j in range(len(ks)):
            if results[j] is not None:
                obs[j], rewards[j], terminated[j], truncated[j], info = results[j]
                success[j] = bool(info.get("success", False))
        if split:
            self._maze_bookkeeping([ks[j] for j in split], split, obs, rewards, terminated, truncated, success)
        return obs, rewards, terminated, truncated, success

    def _maze_bookkeeping(self, ks, slots, obs, rewards, terminated, truncated, success) -> None:
        """What `MazeEnv.step` and its wrappers do after the body's physics, for the split envs `ks`."""
        mazes = [self._mazes[k][0] for k in ks]
        for j, maze in zip(slots, mazes):
            body = maze.body_env
            obs[j] = maze._get_obs(_SPLITS[type(body).step][1](body))
        achieved = np.array([obs[j]["achieved_goal"] for j in slots])
        goals = np.array([maze.goal for maze in mazes])
        distance = np.linalg.norm(achieved - goals, axis=-1)
        hit = distance <= np.array([maze.success_radius for maze in mazes])
        if len({maze.reward_type for maze in mazes}) == 1:  # compute_reward works on stacked goals
            rewards[slots] = mazes[0].compute_reward(achieved, goals, None)
        else:
            rewards[slots] = [maze.compute_reward(a, g, None) for maze, a, g in zip(mazes, achieved, goals)]
        for i, (j, k, maze) in enumerate(zip(slots, ks, mazes)):
            flipped = maze._flipped()
            terminated[j] = flipped or (hit[i] and not maze.continuing_task)
            success[j] = hit[i]
            maze.update_goal(achieved[i])
            self._elapsed[k] += 1
            limit = self._mazes[k][1]
            truncated[j] = limit is not None and self._elapsed[k] >= limit

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown()
