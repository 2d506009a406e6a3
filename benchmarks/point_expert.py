"""The scripted point-mass expert in every built-in maze (100 seeded episodes each), and env step rates.

    python -m benchmarks.point_expert [--episodes 100]
"""

from __future__ import annotations

import argparse
import time


import xmorph
from benchmarks.common import env_step_rate, record_start, write_result
from xmorph.evaluate import evaluate_policy
from xmorph.experts import make_expert


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--noise", type=float, default=0.1)
    args = parser.parse_args()
    record_start()
    results = {}
    for maze in ("umaze", "medium", "large"):
        env = xmorph.make_maze_env("point", maze)
        start = time.perf_counter()
        r = evaluate_policy(make_expert("point", env, noise=args.noise, seed=0), env, episodes=args.episodes,
                            seed=0, progress=False, keep_trajectories=False)
        results[maze] = {**r.to_dict(), "seconds": time.perf_counter() - start}
        print(f"{maze}: {r.summary()}")
    rates = {f"{b}/{m}": env_step_rate(b, m, steps=5000, action_scale=0.2) for b in ("point", "ant") for m in ("umaze",)}
    for k, v in rates.items():
        print(f"{k}: {v:.0f} env steps/s")
    path = write_result("point_expert", {"episodes": args.episodes, "noise": args.noise, "expert": results,
                                         "env_steps_per_second": rates})
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
