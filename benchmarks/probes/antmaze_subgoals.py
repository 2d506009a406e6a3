"""How far ahead the ant's subgoals lie, and how close a subgoal may get before the ant aims through it: the
prior (the shipped controller following f's subgoals, no RL, i.e. SAIL's init) in a maze for each pair.

    python -m benchmarks.probes.antmaze_subgoals --seeds 0 1 --pairs 0.35:0.3 0.5:0 [--episodes 100] [--name NAME]
        [--maze umaze] [--controller PATH] [--gain G] [--set FIELD=VALUE ...]

`final_approach_cells` (optional third field) makes the goal itself the subgoal within that distance of it.
`subgoal_cells` sets the lookahead k so that the point expert moves that far in k steps; `min_subgoal_cells`
pushes closer subgoals out to that distance (`xmorph.rl.policy.aim_through`). `--gain` has the controller act at
that gain on its actions instead of its own (the shipped ant's 0.7): faster, and falling more. Each pair trains f with each seed as
`xmorph train` does and evaluates the init over `--episodes` episodes; writes
benchmarks/results/<name>.json (default antmaze_subgoals).
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np
import torch

import xmorph
from benchmarks.common import record_start, write_result
from xmorph.config import parse_overrides
from xmorph.controller import shipped_controller
from xmorph.evaluate import evaluate_policy
from xmorph.rl.policy import load_policy_module, save_policy
from xmorph.sail.algorithm import SAIL, SAILConfig


def init_success(seed: int, subgoal_cells: float, min_subgoal_cells: float, episodes: int, controller: str,
                 final_approach_cells: float = 0.0, overrides: dict | None = None, maze: str = "umaze") -> dict:
    cfg = SAILConfig.from_dict({"expert": "point", "imitator": "ant", "maze": maze, "seed": seed,
                                "controller": controller, "subgoal_cells": subgoal_cells,
                                "min_subgoal_cells": min_subgoal_cells, "final_approach_cells": final_approach_cells,
                                **(overrides or {})})
    with tempfile.TemporaryDirectory() as tmp:
        trainer = SAIL(cfg)  # as written: no preset
        trainer.build(Path(tmp) / "run")
        trainer.pretrain_state_predictor()
    policy = trainer.prior_policy()  # = the SubgoalPolicy at iteration 0 (tests/test_sail_components.py)
    result = evaluate_policy(policy, xmorph.make_maze_env("ant", maze), episodes=episodes, progress=False,
                             keep_trajectories=False)
    return {"seed": seed, "subgoal_cells": subgoal_cells, "min_subgoal_cells": min_subgoal_cells,
            "final_approach_cells": final_approach_cells, **(overrides or {}),
            "lookahead": trainer.config.lookahead, "success_rate": result.success_rate,
            "goal_cell_rate": result.goal_cell_rate, "flip_rate": result.flip_rate,
            "mean_steps_to_goal": result.mean_steps_to_goal}


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1])
    parser.add_argument("--pairs", nargs="+", required=True,
                        help="SUBGOAL_CELLS:MIN_SUBGOAL_CELLS[:FINAL_APPROACH_CELLS]")
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--name", default="antmaze_subgoals")
    parser.add_argument("--controller", default=None, help="an ant controller (default: the shipped one)")
    parser.add_argument("--maze", default="umaze")
    parser.add_argument("--gain", type=float, default=None, help="the controller's gain on its actions")
    parser.add_argument("--set", action="append", default=[], metavar="FIELD=VALUE",
                        help="other SAILConfig fields, e.g. --set demo_noise=0.3")
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    record_start()
    controller = args.controller or str(shipped_controller("ant"))
    tmp = tempfile.TemporaryDirectory()
    if args.gain is not None:
        controller = str(save_policy(load_policy_module(controller).with_gain(args.gain), Path(tmp.name) / "g.pt"))
    overrides = parse_overrides(args.set)
    summary = []
    rows = []
    for pair in args.pairs:
        subgoal_cells, min_cells, final_approach = ([float(v) for v in pair.split(":")] + [0.0])[:3]
        rates = []
        for seed in args.seeds:
            rows.append(init_success(seed, subgoal_cells, min_cells, args.episodes, controller, final_approach,
                                     overrides, args.maze))
            rates.append(rows[-1]["success_rate"])
            print(rows[-1], flush=True)
        summary.append({"subgoal_cells": subgoal_cells, "min_subgoal_cells": min_cells,
                        "final_approach_cells": final_approach, "success_mean": float(np.mean(rates)),
                        "success_std": float(np.std(rates)), "per_seed": rates})
    path = write_result(args.name, {"controller": args.controller or str(shipped_controller("ant")),
                                    "gain": args.gain, "maze": args.maze, "settings": overrides,
                                    "episodes": args.episodes,
                                    "rows": rows,
                                    "summary": summary})
    for s in summary:
        print(f"subgoal {s['subgoal_cells']} min {s['min_subgoal_cells']} final approach "
              f"{s['final_approach_cells']}: {s['success_mean']:.3f} +- "
              f"{s['success_std']:.3f} {s['per_seed']}")
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
