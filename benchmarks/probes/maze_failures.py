"""How maze episodes fail: the body stuck against a wall's corner, flipped (and how near a wall), or out of time
while still walking; for a maze suite's policies, or for SAIL's init trained here.

    python -m benchmarks.probes.maze_failures --suite runs/mazes --name antmaze_failure_modes
    python -m benchmarks.probes.maze_failures --maze umaze --seeds 0 1 2 3 4 --demo-noise-correlation 0 0.9 \\
        --name antmaze_umaze_demo_noise_correlation

With `--suite`, each cell folder's init (`checkpoints/pretrained.pt`, SAIL's policy before its iterations) and
final policy run `--episodes` episodes seeded as the suite's evaluation (10000 and up): the same episodes the
suite scored. Without it, SAIL's init is trained per seed as `xmorph train --expert point --imitator ant --maze
MAZE --iterations 0` does (the presets resolved), once per `--demo-noise-correlation`: the point expert's action
noise correlated from step to step (an AR(1) process with the same std, `demo_noise`), so that noisy
demonstrations drift off the corridors' centre lines and come back, rather than jitter on them.

An episode is stuck when over some 50 steps in a row the body moved less than 0.1 cells, for 50 steps or more
of the episode; where it first stuck is measured to the nearest convex wall corner (a corner a wall pushes into
the free floor, the inner corner of a turn). Nothing else changes: the policies act by their mean.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from benchmarks.common import record_start, write_result
from xmorph.experts.point import PointMazeExpert

WINDOW, STILL_CELLS, STUCK_STEPS = 50, 0.1, 50


@dataclass
class CorrelatedNoiseExpert(PointMazeExpert):
    """The scripted point expert with AR(1) action noise: each step's noise is `correlation` times the last
    one's plus fresh noise, scaled so that its std stays `noise`."""

    correlation: float = 0.0

    def reset(self) -> None:
        self._last = np.zeros(2)

    def action_noise(self) -> np.ndarray:
        last = getattr(self, "_last", np.zeros(2))
        self._last = self.correlation * last + np.sqrt(1.0 - self.correlation ** 2) * super().action_noise()
        return self._last


def convex_corners(maze) -> np.ndarray:
    """Grid vertices (cells) with exactly one wall among their four cells: the corners walls push into the floor."""
    rows, cols = maze.shape
    corners = []
    for i in range(rows + 1):
        for j in range(cols + 1):
            walls = sum(not maze.is_free((i + di, j + dj)) for di in (-1, 0) for dj in (-1, 0))
            if walls == 1:
                corners.append((j - cols / 2.0, rows / 2.0 - i))
    return np.array(corners)


def wall_distance(maze, p: np.ndarray) -> float:
    """Distance (cells) from `p` to the nearest wall cell."""
    r0, c0 = maze.cell_of(p)
    best = np.inf
    for r in range(r0 - 2, r0 + 3):
        for c in range(c0 - 2, c0 + 3):
            if not maze.is_free((r, c)):
                gap = np.maximum(np.abs(p - maze.cell_center((r, c))) - 0.5, 0.0)
                best = min(best, float(np.hypot(*gap)))
    return best


def classify(trajectories: list, maze) -> dict[str, Any]:
    """Success, flips, stuck and still-walking time-outs over these episodes, with where flips and sticks were."""
    corners = convex_corners(maze)
    kinds, stuck_at_corner, flip_wall, stuck_successes, to_goal = [], [], [], 0, []
    for t in trajectories:
        p = t.positions
        still = np.flatnonzero(np.linalg.norm(p[WINDOW:] - p[:-WINDOW], axis=1) < STILL_CELLS)
        stuck = len(still) >= STUCK_STEPS
        if stuck:
            stuck_at_corner.append(float(np.min(np.linalg.norm(corners - p[still[0]], axis=1))))
        if t.succeeded:
            kinds.append("success")
            to_goal.append(int(np.argmax(t.success)))
            stuck_successes += stuck
        elif t.flipped:
            kinds.append("flipped")
            flip_wall.append(min(wall_distance(maze, p[k]) for k in range(max(0, len(p) - 40), len(p))))
        elif t.truncated:
            kinds.append("stuck" if stuck else "walking")
        else:
            kinds.append("other")
    n = len(trajectories)
    return {
        "episodes": n,
        **{f"{kind}_rate": kinds.count(kind) / n for kind in ("success", "flipped", "stuck", "walking", "other")},
        "successes_stuck_on_the_way": stuck_successes,
        "steps_to_goal_median": float(np.median(to_goal)) if to_goal else None,
        "steps_to_goal_p90": float(np.percentile(to_goal, 90)) if to_goal else None,
        "stuck_within_025_cells_of_a_convex_corner": int(np.sum(np.array(stuck_at_corner) < 0.25)),
        "stuck_episodes": len(stuck_at_corner),
        "flips_within_02_cells_of_a_wall": int(np.sum(np.array(flip_wall) < 0.2)),
        "flip_nearest_wall_cells": sorted(round(d, 2) for d in flip_wall),
    }


def episodes(policy, body: str, maze: str, n: int, seed: int) -> list:
    import xmorph

    envs = [xmorph.make_maze_env(body, maze) for _ in range(2)]
    trajectories = xmorph.evaluate_policy(policy, envs, episodes=n, seed=seed, progress=False).trajectories
    for env in envs:
        env.close()
    return trajectories


def suite_cells(suite: Path, n: int, seed: int) -> list[dict[str, Any]]:
    import yaml

    import xmorph
    from xmorph.rl.policy import load_policy

    rows = []
    for cell in sorted(p for p in (suite / "cells").iterdir() if (p / "result.json").is_file()):
        config = yaml.safe_load((cell / "config.yaml").read_text())
        body, maze = config["imitator"], config["maze"]
        logged = json.loads((cell / "result.json").read_text())
        row = {"cell": cell.name, "imitator": body, "maze": maze, "seed": config["seed"]}
        for which, path in (("init", cell / "checkpoints" / "pretrained.pt"), ("final", cell)):
            row[which] = classify(episodes(load_policy(path, seed=seed), body, maze, n, seed), xmorph.get_maze(maze))
            key = "init_evaluation" if which == "init" else "evaluation"
            row[which]["suite_success_rate"] = logged[key]["success_rate"]
        print(f"{cell.name}: init {row['init']['success_rate']:.2f} final {row['final']['success_rate']:.2f} "
              f"(stuck {row['final']['stuck_rate']:.2f}, flipped {row['final']['flipped_rate']:.2f})", flush=True)
        rows.append(row)
    return rows


def trained_inits(maze: str, seeds: list[int], correlations: list[float], n: int, seed: int,
                  sets: list[str]) -> list[dict[str, Any]]:
    import xmorph
    import xmorph.tasks
    from xmorph.cli import build_parser, train_fields
    from xmorph.sail.algorithm import SAIL

    rows = []
    for correlation in correlations:
        def expert(name, env, noise=0.0, seed=None, _c=correlation):
            unwrapped = env.unwrapped
            return CorrelatedNoiseExpert(unwrapped.maze_spec, cell_size=unwrapped.cell_size, noise=noise, seed=seed,
                                         correlation=_c)
        for s in seeds:
            args = build_parser().parse_args(["train", "--maze", maze, "--iterations", "0", "--seed", str(s),
                                              *[a for kv in sets for a in ("--set", kv)]])
            original, xmorph.tasks.make_expert = xmorph.tasks.make_expert, expert
            try:
                model = SAIL(train_fields(args))
                with tempfile.TemporaryDirectory() as tmp, contextlib.redirect_stderr(io.StringIO()):
                    model.learn(run_dir=Path(tmp) / "run")
            finally:
                xmorph.tasks.make_expert = original
            row = {"maze": maze, "seed": s, "demo_noise_correlation": correlation,
                   "init": classify(episodes(model, "ant", maze, n, seed), xmorph.get_maze(maze))}
            print(f"correlation {correlation}, seed {s}: init {row['init']['success_rate']:.2f} "
                  f"(stuck {row['init']['stuck_rate']:.2f}, flipped {row['init']['flipped_rate']:.2f})", flush=True)
            rows.append(row)
    return rows


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--suite", type=Path, help="an `xmorph suite --out` folder of maze cells")
    parser.add_argument("--maze", default="umaze", help="without --suite: the maze SAIL's inits are trained in")
    parser.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2])
    parser.add_argument("--demo-noise-correlation", nargs="+", type=float, default=[0.0])
    parser.add_argument("--set", action="append", default=[], metavar="FIELD=VALUE")
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--seed", type=int, default=10_000)
    parser.add_argument("--name", default="maze_failure_modes")
    args = parser.parse_args(argv)
    if any(not 0.0 <= c < 1.0 for c in args.demo_noise_correlation):
        raise SystemExit("--demo-noise-correlation: each value in [0, 1)")
    record_start()
    result: dict[str, Any] = {"what": "how maze episodes fail: stuck against a wall's corner, flipped, or out of "
                                      "time while walking", "episodes": args.episodes,
                              "stuck": f"moved under {STILL_CELLS} cells in {WINDOW} steps, for {STUCK_STEPS} "
                                       "steps or more"}
    if args.suite:
        result.update(suite=str(args.suite), cells=suite_cells(args.suite, args.episodes, args.seed))
    else:
        result.update(maze=args.maze, seeds=args.seeds, set=args.set,
                      inits=trained_inits(args.maze, args.seeds, args.demo_noise_correlation, args.episodes,
                                          args.seed, args.set))
        result["mean_over_seeds"] = {
            str(c): {k: float(np.mean([r["init"][k] for r in result["inits"] if r["demo_noise_correlation"] == c]))
                     for k in ("success_rate", "flipped_rate", "stuck_rate", "walking_rate")}
            for c in args.demo_noise_correlation}
    write_result(args.name, result)


if __name__ == "__main__":
    main()
