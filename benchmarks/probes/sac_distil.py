"""A SAC controller (`sac_controller`'s) as a controller SAIL can steer: distilled into a `GaussianMLPPolicy`.

    python -m benchmarks.probes.sac_distil --sac runs/sac-controller-ant-s0/model.zip --out runs/sac-distilled-ant-s0
        [--morphology ant] [--mazes arena large] [--rounds 5] [--steps 30000] [--walks 40] [--name NAME]

SAIL's policy is a trainable copy of the imitator's controller, a Gaussian MLP on the controller's inputs (the
body's observation, the subgoal relative to it in cells). SB3's SAC actor is a squashed Gaussian with a
state-dependent std, so it is distilled by DAgger: round 0 walks `PathTask`'s paths with SAC's own action,
later rounds with the student's; each round's states are labelled with SAC's deterministic action, added to
all earlier rounds', and the student is fit to all of them again (mean squared error). Every walk adds
Gaussian noise of SAIL's std (0.1) to the action taken, so the states cover what SAIL's exploration visits.
Rounds alternate between `--mazes` (the open arena, then paths among a maze's walls), and the student's std is
that noise's, so that PPO fine-tuning it (`xmorph controller train --init-from OUT/controller.pt`) explores
as it was walked. The student is shipped
with `xmorph.controller.ship` as `OUT/controller.pt`, and both walk the same seeded paths as the PPO
controllers (`path_following`). Writes benchmarks/results/NAME.json.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import time
from pathlib import Path

import numpy as np
import torch
from stable_baselines3 import SAC

from benchmarks.common import record_start, write_result
from benchmarks.probes.sac_controller import SACWalker, walk_record
from xmorph.controller import ControllerConfig, make_controller_task, path_following, ship
from xmorph.goals import relative_goal_obs
from xmorph.rl.nets import adam
from xmorph.rl.policy import GaussianMLPPolicy

NOISE = 0.1
"""The std of the noise on every action walked: SAIL's own (`SAILConfig.sigma`)."""


def walk(act, cfg: ControllerConfig, steps: int, rng: np.random.Generator) -> np.ndarray:
    """The controller's inputs on `steps` steps of `PathTask`'s paths, acting ``act(obs) + noise``; a fall
    starts a new path."""
    env = make_controller_task(cfg)
    obs, _ = env.reset(seed=int(rng.integers(2**31)))
    seen = []
    for _ in range(steps):
        seen.append(relative_goal_obs(obs, env.cell))
        action = np.clip(act(obs) + NOISE * rng.standard_normal(env.action_space.shape), -1.0, 1.0)
        obs, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            obs, _ = env.reset(seed=int(rng.integers(2**31)))
    env.close()
    return np.asarray(seen, dtype=np.float32)


def fit(student: GaussianMLPPolicy, x: np.ndarray, y: np.ndarray, epochs: int, seed: int) -> float:
    """Fit the student's mean to `y` on `x` (minibatches of 256); returns the last epoch's mean squared error."""
    generator = torch.Generator().manual_seed(seed)
    xs, ys = torch.as_tensor(x), torch.as_tensor(y, dtype=torch.float32)
    optimizer = adam(student.mean.parameters(), lr=1e-3)
    for _ in range(epochs):
        order, total = torch.randperm(len(xs), generator=generator), 0.0
        for batch in order.split(256):
            loss = (student(xs[batch])[0] - ys[batch]).pow(2).mean()
            optimizer.zero_grad()
            loss.backward()
            optimizer.step()
            total += float(loss.detach()) * len(batch)
    return total / len(xs)


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--sac", required=True, help="a SAC model saved by sac_controller (model.zip)")
    parser.add_argument("--out", required=True, help="where controller.pt and controller.json are written")
    parser.add_argument("--morphology", default="ant")
    parser.add_argument("--mazes", nargs="+", default=["arena", "large"], help="where rounds walk, in turn")
    parser.add_argument("--rounds", type=int, default=5, help="DAgger rounds (the first walks SAC's actions)")
    parser.add_argument("--steps", type=int, default=30_000, help="steps walked per round")
    parser.add_argument("--epochs", type=int, default=10, help="passes over all rounds' states per round")
    parser.add_argument("--walks", type=int, default=40)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--name", default="sac_distilled_controller_ant")
    args = parser.parse_args()
    torch.set_num_threads(1)
    torch.manual_seed(args.seed)
    record_start()
    start = time.perf_counter()
    cfg = ControllerConfig(morphology=args.morphology, task="path", seed=args.seed)
    env = make_controller_task(cfg)
    obs_dim, act_dim, cell = env.observation_space["observation"].shape[0] + 2, env.action_space.shape[0], env.cell
    env.close()
    sac = SAC.load(args.sac, device="cpu")
    teacher = SACWalker(sac, cell)
    student = GaussianMLPPolicy(obs_dim, act_dim, hidden=(256, 256), cell_size=cell, activation="relu",
                                goal_input="relative", init_log_std=float(np.log(NOISE)))
    rng = np.random.default_rng([args.seed, 7])
    xs, rounds = [], []
    for k in range(args.rounds):
        maze = args.mazes[k % len(args.mazes)]
        acting = teacher if k == 0 else student
        xs.append(walk(acting.frozen_act(), dataclasses.replace(cfg, maze=maze), args.steps, rng))
        x = np.concatenate(xs)
        if k == 0:
            student.normalizer.fit(x)
        y = sac.predict(x, deterministic=True)[0]
        mse = fit(student, x, y, args.epochs, args.seed + k)
        rounds.append({"round": k, "maze": maze, "walked_by": "sac" if k == 0 else "student", "states": len(x),
                       "mse": mse, "seconds": round(time.perf_counter() - start, 1)})
        print(rounds[-1], flush=True)
    distil_seconds = time.perf_counter() - start
    path = ship(student, cfg, args.out, {"source": f"DAgger on the SAC model {args.sac}", "action_gain": 1.0})
    walks = {}
    for maze in args.mazes:
        walk_cfg = dataclasses.replace(cfg, maze=maze)
        walks[maze] = {}
        for who, policy in (("sac", teacher), ("student", student)):
            walks[maze][who] = walk_record(path_following(policy, walk_cfg, episodes=args.walks))
            print(maze, who, walks[maze][who], flush=True)
    progress = Path(args.sac).with_name("progress.json")  # the SAC run's steps and wall clock, if it kept them
    trained = json.loads(progress.read_text()) if progress.is_file() else {"env_steps": int(sac.num_timesteps)}
    result = {"morphology": args.morphology, "sac_model": args.sac, "sac_trained": trained, "controller": str(path),
              "rounds": rounds,
              "distil_seconds": round(distil_seconds, 1), "action_noise": NOISE, "walks": walks}
    print(f"wrote {write_result(args.name, result)}")


if __name__ == "__main__":
    main()
