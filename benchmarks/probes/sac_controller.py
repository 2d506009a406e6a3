"""Whether another learner gives a body a faster gait: SAC (Stable-Baselines3's) on the controller's path task.

    python -m benchmarks.probes.sac_controller [--morphology ant] [--maze arena] [--minutes 60] [--seed 0]
        [--flip-penalty 2] [--out runs/sac-controller-ant-s0] [--walk-mazes arena large] [--walks 40] [--name sac_controller_ant]

The task is `xmorph.controller.PathTask` with ControllerConfig's defaults (the subgoal 0.35-0.5 cells ahead
along a path with turns, paid for progress along it), seen as the PPO controller sees it (the body's
observation, then the subgoal relative to the body in cells). SAC trains with SB3's defaults (10k random steps
first) for `--minutes` of wall clock, saving the model every 50k steps; then its deterministic action walks
`xmorph.controller.path_following`'s seeded paths in each maze, the same walks the PPO controllers are measured
on. Writes benchmarks/results/NAME.json.

A run resumes where it stopped: every 50k steps the model, its replay buffer and the wall clock spent so far
are saved in the run folder (`model.zip`, `replay_buffer.pkl`, `progress.json`), and a later call with the same
`--out` goes on from them for another `--minutes`. A model saved without its buffer (one written before the
buffer was kept) refills it with 10k steps of its own policy before training goes on.
"""

from __future__ import annotations

import argparse
import json
import os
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


class Snapshot(BaseCallback):
    """Saves the model, its replay buffer and the wall clock spent so far every `every` steps (each file
    written whole, then moved into place), so that a killed run loses at most `every` steps."""

    def __init__(self, out: Path, every: int, seconds_before: float):
        super().__init__()
        self.out, self.every, self.seconds_before = out, every, seconds_before
        self.start = time.perf_counter()

    def _on_step(self) -> bool:
        if self.num_timesteps % self.every == 0:
            self.save()
        return True

    def seconds(self) -> float:
        return self.seconds_before + time.perf_counter() - self.start

    def save(self) -> None:
        self.out.mkdir(parents=True, exist_ok=True)
        self.model.save(self.out / "model.tmp.zip")
        self.model.save_replay_buffer(self.out / "replay_buffer.tmp.pkl")
        (self.out / "progress.tmp.json").write_text(json.dumps(
            {"env_steps": int(self.model.num_timesteps), "train_seconds": round(self.seconds(), 1)}))
        for name in ("model.zip", "replay_buffer.pkl", "progress.json"):
            os.replace(self.out / name.replace(".", ".tmp.", 1), self.out / name)


def sac_model(env: gym.Env, out: Path, seed: int) -> tuple[SAC, float]:
    """A new SAC model, or the one saved in `out` with its buffer (refilled by its own policy if none was
    saved), and the wall clock it has trained for, the refill's included."""
    start = time.perf_counter()
    if not (out / "model.zip").is_file():
        return SAC("MlpPolicy", env, seed=seed, learning_starts=10_000, device="cpu", verbose=0), 0.0
    model = SAC.load(out / "model.zip", env=env, device="cpu")
    progress = out / "progress.json"
    seconds = json.loads(progress.read_text())["train_seconds"] if progress.is_file() else 0.0
    if (out / "replay_buffer.pkl").is_file():
        model.load_replay_buffer(out / "replay_buffer.pkl")
    else:
        steps, model.gradient_steps = model.gradient_steps, 0  # collect with the policy, no updates
        model.learn(10_000, reset_num_timesteps=False)
        model.gradient_steps = steps
    print(f"resumed {out} at {model.num_timesteps} steps, {model.replay_buffer.size()} in its buffer", flush=True)
    return model, seconds + time.perf_counter() - start


def walk_record(walked: dict) -> dict:
    """What a probe keeps of `path_following`'s measurement: falls, and speed in cells per 100 steps."""
    return {"fall_rate": walked["fall_rate"], "cells_per_100_steps": 100 * walked["cells_per_step"],
            "ahead_cells": walked["ahead_cells"], "walks": walked["walks"], "steps_per_walk": walked["steps"]}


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
    parser.add_argument("--flip-penalty", type=float, default=ControllerConfig.flip_penalty,
                        help="the task's penalty for a fall (a resumed run's buffer keeps the rewards it was paid)")
    parser.add_argument("--name", default="sac_controller_ant")
    args = parser.parse_args()
    torch.set_num_threads(1)
    record_start()
    out = Path(args.out or f"runs/sac-controller-{args.morphology}-s{args.seed}")
    cfg = ControllerConfig(morphology=args.morphology, maze=args.maze, task="path", seed=args.seed,
                           flip_penalty=args.flip_penalty)
    env = RelativeGoal(make_controller_task(cfg))
    model, seconds_before = sac_model(env, out, args.seed)
    snapshot = Snapshot(out, 50_000, seconds_before)
    if args.minutes > 0:
        model.learn(10**9, reset_num_timesteps=False,
                    callback=[WallClock(60 * args.minutes), snapshot,
                              CheckpointCallback(50_000, str(out / "checkpoints"), name_prefix="sac")])
        snapshot.save()
    train_seconds = snapshot.seconds()
    env.close()
    walker = SACWalker(model, env.cell)
    walks = {}
    for maze in args.walk_mazes:
        walks[maze] = walk_record(path_following(walker, ControllerConfig(morphology=args.morphology, maze=maze),
                                                 episodes=args.walks))
        print(maze, walks[maze], flush=True)
    result = {"morphology": args.morphology, "task": "path", "trained_in": args.maze, "seed": args.seed,
              "flip_penalty": args.flip_penalty,
              "env_steps": int(model.num_timesteps), "train_seconds": round(train_seconds, 1),
              "env_steps_per_second": round(model.num_timesteps / train_seconds, 1), "model": str(out / "model.zip"),
              "walks": walks}
    print(f"wrote {write_result(args.name, result)}")


if __name__ == "__main__":
    main()
