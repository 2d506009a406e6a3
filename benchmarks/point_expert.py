"""The scripted point-mass expert in every built-in maze (100 seeded episodes each), and env step rates.

    python benchmarks/point_expert.py [--episodes 100]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import xmorph
from benchmarks.common import write_result
from xmorph.evaluate import evaluate_policy
from xmorph.experts import make_expert


def step_rate(body: str, maze: str, steps: int = 5000) -> float:
    env = xmorph.make_maze_env(body, maze)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    actions = rng.uniform(-0.2, 0.2, (steps, env.action_space.shape[0]))
    start = time.perf_counter()
    for a in actions:
        _, _, terminated, truncated, _ = env.step(a)
        if terminated or truncated:
            env.reset()
    return steps / (time.perf_counter() - start)


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--noise", type=float, default=0.1)
    args = parser.parse_args()
    results = {}
    for maze in ("umaze", "medium", "large"):
        env = xmorph.make_maze_env("point", maze)
        start = time.perf_counter()
        r = evaluate_policy(make_expert("point", env, noise=args.noise, seed=0), env, episodes=args.episodes,
                            seed=0, progress=False, keep_trajectories=False)
        results[maze] = {**r.to_dict(), "seconds": time.perf_counter() - start}
        print(f"{maze}: {r.summary()}")
    rates = {f"{b}/{m}": step_rate(b, m) for b in ("point", "ant") for m in ("umaze",)}
    for k, v in rates.items():
        print(f"{k}: {v:.0f} env steps/s")
    path = write_result("point_expert", {"episodes": args.episodes, "noise": args.noise, "expert": results,
                                         "env_steps_per_second": rates})
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
