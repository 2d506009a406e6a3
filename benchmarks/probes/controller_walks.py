"""Controllers side by side along a maze's paths: falls and speed at each gain and subgoal distance.

    python -m benchmarks.probes.controller_walks --controllers LABEL=PATH [LABEL=PATH ...] [--maze large]
        [--aheads 0.45 0.8] [--gains 1.0 0.7] [--walks 40] [--name controller_walks]

For every controller (a shipped controller.pt or a run checkpoint), gain and distance ahead,
`xmorph.controller.path_following`: `--walks` walks of 600 steps along random paths among the maze's walls,
the subgoal kept that far ahead. Walks are seeded, so every controller walks the same paths. Writes
benchmarks/results/NAME.json.
"""

from __future__ import annotations

import argparse

import torch

from benchmarks.common import record_start, write_result
from xmorph.controller import ControllerConfig, path_following
from xmorph.rl.policy import load_policy_module


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--controllers", nargs="+", required=True, metavar="LABEL=PATH")
    parser.add_argument("--maze", default="large")
    parser.add_argument("--morphology", default="ant")
    parser.add_argument("--aheads", type=float, nargs="+", default=[0.45, 0.8])
    parser.add_argument("--gains", type=float, nargs="+", default=[1.0, 0.7])
    parser.add_argument("--walks", type=int, default=40)
    parser.add_argument("--name", default="controller_walks")
    args = parser.parse_args()
    controllers = dict(item.split("=", 1) for item in args.controllers)
    torch.set_num_threads(1)
    record_start()
    cfg = ControllerConfig(morphology=args.morphology, maze=args.maze)
    rows = []
    for label, path in controllers.items():
        policy = load_policy_module(path)
        for gain in args.gains:
            policy.with_gain(gain)
            for ahead in args.aheads:
                walked = path_following(policy, cfg, episodes=args.walks, ahead=ahead)
                rows.append({"controller": label, "gain": gain, "ahead_cells": ahead,
                             "fall_rate": walked["fall_rate"], "cells_per_100_steps": 100 * walked["cells_per_step"]})
                print(rows[-1], flush=True)
    result = {"controllers": controllers, "maze": args.maze, "morphology": args.morphology, "walks": args.walks,
              "steps_per_walk": 600, "rows": rows}
    print(f"wrote {write_result(args.name, result)}")


if __name__ == "__main__":
    main()
