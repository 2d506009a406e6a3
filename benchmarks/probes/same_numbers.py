"""Whether a speed-up left the numbers alone: collection, maze steps and PPO updates here against REV, to the bit.

    python -m benchmarks.probes.same_numbers --against REV [--name same_numbers]

Records, on REV's code (a temporary git worktree, imported in a child process) and on this checkout's, each in a
fresh process with one torch thread:

- SAIL's collection, point -> ant in the U-maze (the cross_body preset's policy, its state predictor pre-trained
  as the default run's), 3000 steps in one env and in two: every array of the rollout;
- a controller's collection on its training task (the ant in the open arena, an untrained policy), 2000 steps;
- the point in the U-maze under random actions, with the sparse and the dense reward: rewards, positions,
  success and goal-cell flags;
- PPO updates of a controller-sized actor-critic on a fixed random batch at KL weights 0, 1 and 3: the weights
  after them and the update's statistics.

and compares them array by array (`identical`, and the largest absolute difference). Writes
benchmarks/results/NAME.json.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from benchmarks.common import ROOT, checkout, record_start, write_result

ROLLOUT_FIELDS = ("obs", "next_obs", "actions", "log_probs", "rewards", "terminated", "episode_end", "failed")


def record(out: str) -> None:
    """Every number this probe compares, from this process's xmorph, saved to the npz file `out`."""
    import gymnasium as gym
    import torch

    import xmorph
    from xmorph.controller import ControllerConfig, make_controller_task
    from xmorph.goals import relative_goal_obs
    from xmorph.rl.nets import adam
    from xmorph.rl.ppo import ActorCritic, Batch, PPOConfig, ppo_update
    from xmorph.rl.rollout import collect

    torch.manual_seed(0)
    numbers: dict[str, np.ndarray] = {}

    def keep(prefix: str, rollout) -> None:
        for field in ROLLOUT_FIELDS:
            numbers[f"{prefix}/{field}"] = np.asarray(getattr(rollout, field))
        numbers[f"{prefix}/successes"] = np.asarray(rollout.successes, dtype=bool)

    # collect_rate's setup of the default run's policy, by its path: this file runs on REV's xmorph, where
    # `benchmarks` may be REV's own
    spec = importlib.util.spec_from_file_location("collect_rate", Path(__file__).resolve().parents[1] / "collect_rate.py")
    collect_rate = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(collect_rate)
    trainer, policy = collect_rate.default_run_collection(seed=0)
    env, inputs_of = trainer.env, trainer.task.inputs
    rng = np.random.default_rng(0)
    for n in (1, 2):
        envs = [env] + [gym.make(env.spec) for _ in range(n - 1)]
        keep(f"sail_collect_{n}_envs", collect(envs, policy, 3000, rng, inputs_of))

    task = make_controller_task(ControllerConfig(morphology="ant"))
    obs, _ = task.reset(seed=0)
    ac = ActorCritic(len(relative_goal_obs(obs, task.cell)), task.action_space.shape[0], hidden=(256, 256),
                     cell_size=task.cell, goal_input="relative", value_hidden=(64, 64))
    keep("controller_collect", collect(task, ac.policy, 2000, np.random.default_rng(1),
                                       lambda o: ac.policy.inputs(o, task.cell)))

    for reward_type in ("sparse", "dense"):
        point = xmorph.make_maze_env("point", "umaze", reward_type=reward_type, continuing_task=True)
        point.reset(seed=3)
        steps = []
        for a in np.random.default_rng(2).uniform(-1.0, 1.0, (600, 2)):
            o, reward, terminated, truncated, info = point.step(a)
            steps.append([reward, *o["achieved_goal"], info["success"], info["goal_cell_reached"]])
            if terminated or truncated:
                point.reset()
        numbers[f"point_{reward_type}/reward_position_success_goal_cell"] = np.asarray(steps, dtype=np.float64)

    for kl, minibatch in ((0.0, 256), (1.0, 128), (3.0, 100)):
        torch.manual_seed(0)
        net = ActorCritic(31, 8, hidden=(256, 256), goal_input="relative", value_hidden=(64, 64))
        cfg = PPOConfig(kl_coef=kl, minibatch_size=minibatch, epochs=3)
        optimizer = adam(net.parameters(), lr=3e-4)
        size = 1000
        batch = Batch(obs=torch.randn(size, 31), actions=torch.randn(size, 8), log_probs=torch.randn(size),
                      advantages=torch.randn(size), returns=torch.randn(size), prior_mean=torch.randn(size, 8),
                      prior_std=torch.rand(size, 8) + 0.5)
        gen = torch.Generator().manual_seed(0)
        stats = [ppo_update(net, optimizer, batch, cfg, gen) for _ in range(2)]
        for name, value in net.state_dict().items():
            numbers[f"ppo_kl{kl:g}/{name}"] = value.numpy()
        # the KL term's value is reported only where it is weighed (0 at weight 0 since the KL term is skipped)
        shown = [k for k in stats[-1] if not (k == "kl_prior" and kl == 0)]
        numbers[f"ppo_kl{kl:g}/stats"] = np.asarray([[s[k] for k in shown] for s in stats])
    np.savez(out, **numbers)


def _recorded(tree: Path) -> dict[str, np.ndarray]:
    """`record` on the code in `tree` (its xmorph first on the path), in a fresh process."""
    with tempfile.TemporaryDirectory() as tmp:
        out = str(Path(tmp) / "numbers.npz")
        code = ("import importlib.util; "
                f"spec = importlib.util.spec_from_file_location('same_numbers', {str(Path(__file__).resolve())!r}); "
                "m = importlib.util.module_from_spec(spec); spec.loader.exec_module(m); "
                f"m.record({out!r})")
        subprocess.run([sys.executable, "-c", code], env={**os.environ, "PYTHONPATH": str(tree)}, cwd=tree,
                       check=True, capture_output=True, text=True)
        with np.load(out) as data:
            return {k: data[k] for k in data.files}


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--against", required=True, help="the commit to compare this checkout's numbers with")
    parser.add_argument("--name", default="same_numbers", help="the result file's name")
    args = parser.parse_args()
    record_start()
    with checkout(args.against) as tree:
        before = _recorded(tree)
    after = _recorded(ROOT)
    compared = {}
    for key in sorted(set(before) | set(after)):
        if key not in before or key not in after or before[key].shape != after[key].shape:
            compared[key] = {"identical": False, "why": "missing or of another shape"}
            continue
        a, b = before[key].astype(np.float64), after[key].astype(np.float64)
        compared[key] = {"identical": bool(np.array_equal(a, b)), "size": int(a.size),
                         "max_abs_difference": float(np.max(np.abs(a - b))) if a.size else 0.0}
    result = {"against": args.against, "all_identical": all(c["identical"] for c in compared.values()),
              "arrays": compared}
    path = write_result(args.name, result)
    differ = [k for k, c in compared.items() if not c["identical"]]
    print(json.dumps({"all_identical": result["all_identical"], "differ": differ}))
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
