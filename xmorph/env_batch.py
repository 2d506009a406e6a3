"""EnvBatch: like envs stepped together, their bodies' physics in parallel threads.

A maze env's step is the body's physics (MuJoCo's `mj_step`, which releases Python's GIL) wrapped in Python: the
body env's observation and reward, the maze's success and flip tests, the time limit, a task wrapper's reward.
Stepped whole in threads, one env's Python waits behind the other's for the GIL, and two threads collect hardly
faster than one. A batch steps its envs in lockstep instead: every env's physics at once in a pool of threads
(the main thread takes one share), then the rest of each env's step (`MazeEnv.finish_step`, the time limit, and
the `after_step` of task wrappers such as the controller's) in the main thread. Each env's transitions are those
of its own `step`, bit for bit (tests/test_env_batch.py).

An env the batch cannot split so (a wrapper with no `after_step`, a body env whose `step` it does not know,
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


def _split(env) -> tuple[MazeEnv, list] | None:
    """The `MazeEnv` under `env` and the wrappers that change its steps' outcome (time limits, task wrappers
    with `after_step`), innermost first; None if the batch cannot split `env`'s step."""
    layers = []
    while not isinstance(env, MazeEnv):
        if type(env) is TimeLimit or hasattr(type(env), "after_step"):
            layers.append(env)
        elif type(env) not in (OrderEnforcing, PassiveEnvChecker):  # these only check the calls' order
            return None
        env = getattr(env, "env", None)
        if env is None:
            return None
    if type(env).step is not MazeEnv.step or env.render_mode == "human" or type(env.body_env).step not in _SPLITS:
        return None
    return env, layers[::-1]


class EnvBatch:
    """`envs` stepped in lockstep: ``batch.reset(k, seed)`` resets one (its observation and info), and
    ``batch.step(ks, actions)`` steps those named, returning per env named its observation, reward, terminated,
    truncated and info, as `step` does."""

    def __init__(self, envs: Sequence, threads: int | None = None):
        self.envs = list(envs)
        self.threads = max(1, min(len(self.envs), threads or os.cpu_count() or 1))
        self._pool = ThreadPoolExecutor(self.threads - 1) if self.threads > 1 else None
        self._splits = [_split(env) for env in self.envs]

    def reset(self, k: int, seed: int | None = None) -> tuple[Any, dict]:
        return self.envs[k].reset(seed=seed)

    def step(self, ks: Sequence[int], actions: np.ndarray) -> tuple[list, np.ndarray, np.ndarray, np.ndarray, list]:
        outcomes: list = [None] * len(ks)

        def move(share: range) -> None:
            for j in share:
                split = self._splits[ks[j]]
                if split is None:
                    outcomes[j] = self.envs[ks[j]].step(actions[j])
                else:
                    body = split[0].body_env
                    _SPLITS[type(body).step][0](body, actions[j])

        shares = [range(i, len(ks), self.threads) for i in range(min(self.threads, len(ks)))]
        futures = [self._pool.submit(move, share) for share in shares[1:]] if self._pool else []
        move(shares[0])
        for future in futures:
            future.result()
        for j, k in enumerate(ks):
            if self._splits[k] is not None:
                outcomes[j] = self._finish(self._splits[k], actions[j])
        obs, rewards, terminated, truncated, infos = zip(*outcomes)
        return list(obs), np.array(rewards, float), np.array(terminated, bool), np.array(truncated, bool), list(infos)

    @staticmethod
    def _finish(split: tuple[MazeEnv, list], action: np.ndarray) -> tuple:
        """The rest of a split env's step, once its body has moved: the maze's, then each wrapper's, inner first."""
        maze, layers = split
        body = maze.body_env
        outcome = maze.finish_step(_SPLITS[type(body).step][1](body))
        for layer in layers:
            if type(layer) is TimeLimit:  # as TimeLimit.step
                layer._elapsed_steps += 1
                if layer._elapsed_steps >= layer._max_episode_steps:
                    outcome = (*outcome[:3], True, outcome[4])
            else:
                outcome = layer.after_step(action, *outcome)
        return outcome

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown()
