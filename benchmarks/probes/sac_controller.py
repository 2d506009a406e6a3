"""Whether another learner gives a body a faster gait: SAC (Stable-Baselines3's) on the controller's path task.

    python -m benchmarks.probes.sac_controller [--morphology ant] [--maze arena] [--minutes 60] [--seed 0]
        [--out runs/sac-controller-ant-s0] [--walk-mazes arena large] [--walks 40] [--name sac_controller_ant]

The task is `xmorph.controller.PathTask` with ControllerConfig's defaults (the subgoal 0.35-0.5 cells ahead
along a path with turns, paid for progress along it), seen as the PPO controller sees it (the body's
observation, then the subgoal relative to the body in cells). SAC trains with SB3's defaults (10k random steps
first) for `--minutes` of wall clock, saving the model every 25k steps; then its deterministic action walks
`xmorph.controller.path_following`'s seeded paths in each maze, the same walks the PPO controllers are measured
on. Writes benchmarks/results/NAME.json.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch
from stable_baselines3 import SAC
from stable_baselines3.common.callbacks import BaseCallback, CheckpointCallback

from benchmarks.common import record_start, write_result
from xmorph.controller import ControllerConfig, make_controller_task, path_following
from xmorph.goals import relative_goal_obs


class RelativeGoal(gym.ObservationWrapper):
    """The controller's input as a flat Box: the body's observation, then the subgoal relative to it in cells."""

    def __init__(self, env: gym.Env):
        super().__init__(env)
        self.cell = env.unwrapped.cell_size
        size = env.observation_space["observation"].shape[0] + 2
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (size,), np.float64)

    def observation(self, obs):
        return relative_goal_obs(obs, self.cell)


class WallClock(BaseCallback):
    """Stops training after `seconds` of wall clock."""

    def __init__(self, seconds: float):
        super().__init__()
        self.seconds, self.start = seconds, time.perf_counter()

    def _on_step(self) -> bool:
        return time.perf_counter() - self.start < self.seconds


class SACWalker:
    """`path_following`'s policy interface over a SAC model: ``frozen_act()`` -> obs dict -> action."""

    def __init__(self, model: SAC, cell: float):
        self.model, self.cell = model, cell

    def frozen_act(self):
        return lambda obs: self.model.predict(relative_goal_obs(obs, self.cell), deterministic=True)[0]


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--morphology", default="ant")
    parser.add_argument("--maze", default="arena", help="where the path task is trained")
    parser.add_argument("--minutes", type=float, default=60.0, help="wall clock of training")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", default=None, help="the run folder (default: runs/sac-controller-BODY-sSEED)")
    parser.add_argument("--walk-mazes", nargs="+", default=["arena", "large"])
    parser.add_argument("--walks", type=int, default=40)
    parser.add_argument("--name", default="sac_controller_ant")
    args = parser.parse_args()
    torch.set_num_threads(1)
    record_start()
    out = Path(args.out or f"runs/sac-controller-{args.morphology}-s{args.seed}")
    cfg = ControllerConfig(morphology=args.morphology, maze=args.maze, task="path", seed=args.seed)
    env = RelativeGoal(make_controller_task(cfg))
    model = SAC("MlpPolicy", env, seed=args.seed, learning_starts=10_000, device="cpu", verbose=0)
    start = time.perf_counter()
    model.learn(10**9, callback=[WallClock(60 * args.minutes),
                                 CheckpointCallback(25_000, str(out / "checkpoints"), name_prefix="sac")])
    train_seconds = time.perf_counter() - start
    model.save(out / "model.zip")
    env.close()
    walker = SACWalker(model, env.cell)
    walks = {}
    for maze in args.walk_mazes:
        walked = path_following(walker, ControllerConfig(morphology=args.morphology, maze=maze), episodes=args.walks)
        walks[maze] = {"fall_rate": walked["fall_rate"], "cells_per_100_steps": 100 * walked["cells_per_step"],
                       "ahead_cells": walked["ahead_cells"], "walks": args.walks, "steps_per_walk": walked["steps"]}
        print(maze, walks[maze], flush=True)
    result = {"morphology": args.morphology, "task": "path", "trained_in": args.maze, "seed": args.seed,
              "env_steps": int(model.num_timesteps), "train_seconds": round(train_seconds, 1),
              "env_steps_per_second": round(model.num_timesteps / train_seconds, 1), "model": str(out / "model.zip"),
              "walks": walks}
    print(f"wrote {write_result(args.name, result)}")


if __name__ == "__main__":
    main()
