"""What a user would try instead of SAIL for point -> ant in the U-maze (issue #4's baselines), same ant env:

    python -m benchmarks.antmaze_baselines --baseline straight            # (a)
    python -m benchmarks.antmaze_baselines --baseline subgoals --seed S   # (b)
    python -m benchmarks.antmaze_baselines --baseline dense-ppo --seed S [--steps 1000000] [--threads 1]  # (c)

(a) the shipped ant controller steered straight at the final goal (no demonstrations);
(b) the controller following the state predictor's subgoals, no RL (the prior mean g(s, f(s)): the paper's
    "init" without the policy network in between); the predictor is trained as in `xmorph train` with seed S;
(c) plain PPO on AntMaze's dense reward exp(-distance), the SAIL policy network, no demonstrations
    (runs/ppo-dense-ant-umaze-s<S>/, resumable).
Each writes benchmarks/results/antmaze_baseline_<name>[_s<S>].json with a 100-episode evaluation.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import torch

import xmorph
from benchmarks.common import record_start, write_result
from xmorph.baselines.dense_ppo import PPO
from xmorph.controller import shipped_controller
from xmorph.evaluate import evaluate_policy
from xmorph.rl.policy import load_policy_module, policy_from_entry
from xmorph.runs import Run
from xmorph.sail.algorithm import SAIL


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--baseline", choices=("straight", "subgoals", "dense-ppo"), required=True)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--steps", type=int, default=1_000_000, help="dense-ppo: ant env steps")
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--threads", type=int, default=None)
    args = parser.parse_args()
    if args.threads:
        torch.set_num_threads(args.threads)
    record_start()
    env = xmorph.make_maze_env("ant", "umaze")
    controller = str(shipped_controller("ant"))
    start = time.perf_counter()
    extra: dict = {}
    if args.baseline == "straight":
        policy, name, train_steps = load_policy_module(controller).frozen_act(), "antmaze_umaze_straight", 0
    elif args.baseline == "subgoals":
        trainer = SAIL(expert="point", imitator="ant", maze="umaze", seed=args.seed)  # the cross_body preset
        with tempfile.TemporaryDirectory() as tmp:
            trainer.build(Path(tmp) / "run")
            trainer.pretrain_state_predictor()
        policy, name, train_steps = trainer.prior_policy(), f"antmaze_umaze_subgoals_seed{args.seed}", 0
        extra["lookahead"] = trainer.config.lookahead
    else:
        run_dir = Path("runs") / f"ppo-dense-ant-umaze-s{args.seed}"
        model = PPO(seed=args.seed, torch_threads=args.threads)
        if (run_dir / "config.yaml").is_file():
            model.learn(run_dir=run_dir, resume=True)
        else:
            model.learn(args.steps, run_dir=run_dir)
        cfg = model.config
        last = torch.load(run_dir / "checkpoints" / "latest.pt", weights_only=False)
        policy, name, train_steps = policy_from_entry(last["policy"]).frozen_act(), \
            f"antmaze_umaze_dense_ppo_seed{args.seed}", last["env_steps"]
        extra.update(run_dir=str(run_dir), config=cfg.to_dict(),
                     learning_curve=[{"env_steps": r["env_steps"], "success_rate": r["eval/success_rate"]}
                                     for r in Run(run_dir, resume=True, tensorboard=False).metrics()
                                     if "eval/success_rate" in r])
    result = evaluate_policy(policy, env, episodes=args.episodes, progress=False, keep_trajectories=False)
    path = write_result(name, {"baseline": args.baseline, "seed": args.seed, "controller": controller,
                               "ant_env_steps_trained": train_steps, "evaluation": result.to_dict(),
                               "wall_seconds": time.perf_counter() - start, **extra})
    print(f"{args.baseline}: {result.summary()}\nwrote {path}")


if __name__ == "__main__":
    main()
