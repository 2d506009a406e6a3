"""How fast a body's standard-task expert moves over the ground, in the body's maze cells per 100 steps.

    python -m benchmarks.probes.expert_speed [--body ant] [--expert xmorph/assets/experts/ant/expert.zip]
        [--episodes 20] [--name ant_expert_speed]

The expert runs its deterministic action on the body's standard Gymnasium task (Ant-v5 for the ant), seeded
episodes up to the task's time limit. Per episode: the straight-line distance from the start, divided by the
steps walked and the body's maze cell size, and whether the task ended the episode early (Ant-v5 does when
the torso's height leaves 0.2-1 m: a fall, or a leap).
Beside `controller_walks`, it tells what the body itself can do from what its goal-conditioned controller has
learned to do. Writes benchmarks/results/NAME.json.
"""

from __future__ import annotations

import argparse

import numpy as np
import torch

from benchmarks.common import record_start, write_result
from xmorph.experts.trained import load_expert_policy
from xmorph.morphology import get_morphology
from xmorph.registration import make_task_env


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--body", default="ant")
    parser.add_argument("--expert", default=None, help="an SB3 .zip (default: the body's shipped expert)")
    parser.add_argument("--episodes", type=int, default=20)
    parser.add_argument("--name", default="ant_expert_speed")
    args = parser.parse_args()
    expert = args.expert or f"xmorph/assets/experts/{args.body}/expert.zip"
    torch.set_num_threads(1)
    record_start()
    cell = get_morphology(args.body).maze_cell_size
    policy = load_expert_policy(expert)
    env = make_task_env(args.body)
    episodes = []
    for k in range(args.episodes):
        obs, _ = env.reset(seed=10_000 + k)
        data = env.unwrapped.data
        start = data.qpos[:2].copy()
        steps, terminated, truncated = 0, False, False
        while not (terminated or truncated):
            obs, _, terminated, truncated, _ = env.step(policy(obs))
            steps += 1
        distance = float(np.linalg.norm(data.qpos[:2] - start))
        episodes.append({"steps": steps, "terminated": bool(terminated), "metres": round(distance, 2),
                         "cells_per_100_steps": 100 * distance / cell / steps})
        print(episodes[-1], flush=True)
    env.close()
    speeds = [e["cells_per_100_steps"] for e in episodes]
    result = {"body": args.body, "expert": expert, "task": env.spec.id, "cell_size_m": cell,
              "cells_per_100_steps_mean": float(np.mean(speeds)), "cells_per_100_steps_min": float(np.min(speeds)),
              "terminated_rate": float(np.mean([e["terminated"] for e in episodes])), "episodes": episodes}
    print(f"wrote {write_result(args.name, result)}")


if __name__ == "__main__":
    main()
