"""SAIL, point imitating point in the U-maze: success rate before and after the online phase, wall-clock per phase.

    python -m benchmarks.sail_point_umaze [--iterations 500] [--seed 0] [--prior default|weak]

`default` is xmorph's default configuration (50 scripted demonstrations, g pre-trained on exploration and
demonstrations, one-step prediction); `weak` is the CI learning test's deliberately weak prior (5 demonstrations,
2k exploration steps, no demonstration actions for g, one-step lookahead). Runs write to
runs/bench-sail-point-<prior>-s<seed>/ and resume if killed; the result goes to
benchmarks/results/point_umaze_sail_<prior>_seed<seed>.json.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import torch

import xmorph
from benchmarks.common import record_start, write_result
from xmorph.evaluate import evaluate_policy
from xmorph.rl.policy import Actor, load_policy, policy_from_entry
from xmorph.sail.algorithm import SAIL, SAILConfig

WEAK = dict(num_demos=5, inverse_from_demos=False, explore_steps=2000, lookahead=1)


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--iterations", type=int, default=500)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--prior", choices=["default", "weak"], default="default")
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--threads", type=int, default=None, help="torch threads (default: torch's)")
    args = parser.parse_args()
    record_start()
    run_dir = Path("runs") / f"bench-sail-point-{args.prior}-s{args.seed}"
    config = SAILConfig(expert="point", imitator="point", maze="umaze", iterations=args.iterations,
                        seed=args.seed, eval_every=10, eval_episodes=20, checkpoint_every=10,
                        torch_threads=args.threads,
                        **(WEAK if args.prior == "weak" else {}))
    start = time.perf_counter()
    resume = (run_dir / "config.yaml").is_file()
    SAIL(None if resume else config).learn(run_dir=run_dir, resume=resume)
    wall = time.perf_counter() - start

    env = xmorph.make_maze_env("point", "umaze")
    last = torch.load(run_dir / "checkpoints" / "latest.pt", weights_only=False)
    rows = [json.loads(line) for line in (run_dir / "metrics.jsonl").read_text().splitlines()]
    init = evaluate_policy(load_policy(run_dir / "checkpoints" / "pretrained.pt"), env, episodes=args.episodes,
                           progress=False)
    final = evaluate_policy(Actor(policy_from_entry(last["policy"])), env, episodes=args.episodes, progress=False)
    curve = [{"iteration": r["step"], "env_steps": r["env_steps"], "success_rate": r["eval/success_rate"],
              "wasserstein": r.get("wasserstein")} for r in rows if "eval/success_rate" in r]
    result = {
        "config": config.resolved().to_dict(),
        "run_dir": str(run_dir),
        "init": init.to_dict(),
        "final": final.to_dict(),
        "env_steps": last["env_steps"],
        "pretrain_env_steps": last["pretrain_env_steps"],
        "seconds_per_phase": last["timings"],
        "seconds_per_iteration": {k: v / max(last["iteration"], 1) for k, v in last["timings"].items()
                                  if not k.startswith("pretrain")},
        "wall_seconds_this_invocation": wall,
        "learning_curve": curve,
    }
    path = write_result(f"point_umaze_sail_{args.prior}_seed{args.seed}", result)
    print(f"init: {init.summary()}\nfinal: {final.summary()}")
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
