"""How many of a maze suite's failures are the body running out of time: success within longer time limits than
the maze's own, from the same episodes.

    python -m benchmarks.probes.time_limit --suite runs/mazes --limits 700 1000 1500 2000 --name maze_time_limits

For each cell folder of the suite (`--cells` picks some), its final policy (what the suite scored) runs
`--episodes` episodes, seeded as the suite's evaluation (10000 and up), in the cell's maze with the time limit
raised to the largest of `--limits`. The policy acts by its mean and nothing in an episode depends on the time
limit until it ends it, so the episode run to the largest limit is, step for step, the one each smaller limit
would have cut: success within a limit is whether the body came within the goal's 0.45 m before it. Each cell's
`matches_suite` says whether success within the maze's own limit repeats the score the suite logged. Nothing is
trained.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import numpy as np

from benchmarks.common import record_start, write_result


def within(trajectories: list, limit: int) -> dict[str, float]:
    """Success, flips and the goal's cell reached within `limit` steps, over these episodes."""
    n = len(trajectories)
    success = [t.succeeded and int(np.argmax(t.success)) <= limit for t in trajectories]
    flipped = [t.flipped and len(t) <= limit for t in trajectories]
    cell = [bool(t.goal_cell_reached[:limit + 1].any()) for t in trajectories]
    return {"success_rate": sum(success) / n, "flip_rate": sum(flipped) / n, "goal_cell_rate": sum(cell) / n}


def cell_limits(cell: Path, limits: list[int], episodes: int, seed: int, suite_episodes: int | None) -> dict[str, Any]:
    """One cell's final policy in its maze, scored within each of `limits` (and its maze's own limit); it repeats
    the suite's score only over the suite's number of episodes."""
    import gymnasium as gym
    import yaml

    import xmorph
    from xmorph.registration import env_id
    from xmorph.rl.policy import load_policy

    config = yaml.safe_load((cell / "config.yaml").read_text())
    body, maze = config["imitator"], config["maze"]
    own = gym.spec(env_id(body, maze)).max_episode_steps
    longest = max([*limits, own])
    envs = [gym.make(env_id(body, maze), max_episode_steps=longest) for _ in range(2)]
    policy = load_policy(cell, env=envs[0], seed=seed)
    trajectories = xmorph.evaluate_policy(policy, envs, episodes=episodes, seed=seed).trajectories
    for env in envs:
        env.close()
    logged = json.loads((cell / "result.json").read_text())["evaluation"]["success_rate"]
    at_own = within(trajectories, own)
    return {"cell": cell.name, "imitator": body, "maze": maze, "seed": config["seed"], "own_limit": own,
            "episodes": episodes, "suite_success_rate": logged,
            "matches_suite": bool(np.isclose(at_own["success_rate"], logged)) if episodes == suite_episodes else None,
            "within": {str(limit): within(trajectories, limit) for limit in sorted({*limits, own})}}


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--suite", type=Path, required=True, help="an `xmorph suite --out` folder of maze cells")
    parser.add_argument("--cells", nargs="*", help="cell names (default: every cell of the suite)")
    parser.add_argument("--limits", nargs="+", type=int, default=[700, 1000, 1500, 2000])
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--seed", type=int, default=10_000)
    parser.add_argument("--name", default="maze_time_limits")
    args = parser.parse_args(argv)
    record_start()
    result: dict[str, Any] = {"what": "success within longer time limits than the maze's own, from the same "
                                      "episodes: the share of a suite's failures that ran out of time",
                              "suite": str(args.suite), "limits": args.limits, "episodes": args.episodes}
    summaries = [json.loads(p.read_text()) for p in args.suite.glob("*.json")]  # `xmorph suite`'s summary
    suite_episodes = next((s["eval_episodes"] for s in summaries if "eval_episodes" in s), None)
    folders = sorted(p for p in (args.suite / "cells").iterdir() if (p / "result.json").is_file())
    cells = [p for p in folders if not args.cells or p.name in args.cells]
    if not cells:
        raise SystemExit(f"{args.suite}: no finished cell{' of those named' if args.cells else ''}")
    result["cells"] = []
    for cell in cells:
        row = cell_limits(cell, args.limits, args.episodes, args.seed, suite_episodes)
        shown = ", ".join(f"{limit}: {r['success_rate']:.2f}" for limit, r in row["within"].items())
        print(f"{row['cell']}: success within {shown} (suite {row['suite_success_rate']:.2f})", flush=True)
        result["cells"].append(row)
    by_maze: dict[str, list[dict]] = {}
    for row in result["cells"]:
        by_maze.setdefault(f"{row['imitator']}/{row['maze']}", []).append(row)
    result["mean_over_seeds"] = {
        pair: {limit: {k: float(np.mean([r["within"][limit][k] for r in rows])) for k in rows[0]["within"][limit]}
               for limit in rows[0]["within"]}
        for pair, rows in by_maze.items()}
    write_result(args.name, result)


if __name__ == "__main__":
    main()
