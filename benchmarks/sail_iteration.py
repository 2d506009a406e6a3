"""Cost of one SAIL iteration (2048 steps) on AntMaze-sized inputs, per phase, on this machine.

    python -m benchmarks.sail_iteration [--iterations 3] [--policy subgoal|mlp]

The ant runs the U-maze (policy input 31-d, body state 29-d, 8 actions), imitating point demonstrations in the
goal space, as the default `xmorph train --expert point --imitator ant` does: the shipped controller, the
`SubgoalPolicy` (`--policy mlp`: the paper's MLP policy and a learnt inverse model instead, written to
sail_iteration_mlp.json). Pre-training is cut short: only the iterations are timed. Beside them, in the same run:
- the bare environment's step rate with random actions, and the collection rate with the policy;
- acting per step with a torch batch-1 forward against the numpy copy of the policy mean that rollouts use;
- the reward labelling as the authors' code does it (E_expert[phi] recomputed over all expert states at every
  environment step) against xmorph's (once per iteration), as a ratio. The authors' critic sees full states, so
  this is measured with 29-d states for 50 demonstrations (the input size, not the data, sets the cost).
"""

from __future__ import annotations

import argparse
import shutil
import time
from pathlib import Path

import numpy as np
import torch

from benchmarks.common import env_step_rate, record_start, write_result
from xmorph.sail.critic import WassersteinCritic
from xmorph.sail.algorithm import SAIL


def reward_labelling(steps: int = 2048, expert_states: int = 50 * 700, dim: int = 29) -> dict[str, float]:
    torch.manual_seed(0)
    critic = WassersteinCritic(dim)
    expert = torch.randn(expert_states, dim)
    next_states = torch.randn(steps, dim)
    start = time.perf_counter()
    with torch.no_grad():
        per_step = [float(critic(next_states[t:t + 1])[0] - critic(expert).mean()) for t in range(steps)]
    authors = time.perf_counter() - start
    start = time.perf_counter()
    critic.refresh_expert_mean(expert)
    ours = critic.reward(next_states)
    xmorph_s = time.perf_counter() - start
    assert np.allclose(per_step, ours.numpy(), atol=1e-4)  # the same rewards
    return {"authors_per_step_expert_mean_s": authors, "xmorph_once_per_iteration_s": xmorph_s,
            "ratio": authors / xmorph_s, "expert_states": expert_states, "state_dim": dim}


def policy_forward(policy, steps: int = 2048) -> dict[str, float]:
    """Per-step acting cost: torch batch-1 forward (what rollouts did first) against the numpy copy."""
    x = np.random.default_rng(0).standard_normal((steps, policy.kwargs["obs_dim"]))
    start = time.perf_counter()
    with torch.no_grad():
        for row in x:
            policy(torch.as_tensor(row, dtype=torch.float32))[0].numpy()
    torch_s = time.perf_counter() - start
    fast = policy.numpy_mean()
    start = time.perf_counter()
    for row in x:
        fast(row)
    numpy_s = time.perf_counter() - start
    return {"torch_us_per_step": 1e6 * torch_s / steps, "numpy_us_per_step": 1e6 * numpy_s / steps,
            "ratio": torch_s / numpy_s}


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--iterations", type=int, default=3)
    parser.add_argument("--policy", choices=("subgoal", "mlp"), default="subgoal")
    args = parser.parse_args()
    record_start()
    run_dir = Path("runs") / "bench-sail-iteration"
    shutil.rmtree(run_dir, ignore_errors=True)
    trainer = SAIL(expert="point", imitator="ant", maze="umaze", iterations=args.iterations, num_demos=50,
                   explore_steps=2048, inverse_pretrain_updates=100, predictor_epochs=5, pretrain_updates=100,
                   eval_every=10**6, checkpoint_every=10**6, value_warmup=0, policy=args.policy,
                   preset="cross_body" if args.policy == "subgoal" else "none")
    rate = env_step_rate("ant", "umaze")
    trainer.learn(run_dir=run_dir, progress=False)
    cfg = trainer.config
    phases = ("collect", "critic", "inverse", "ppo")
    per_iteration = {k: trainer.timings.get(k, 0.0) / args.iterations for k in phases}
    total = sum(per_iteration.values())
    collect_rate = cfg.steps_per_iteration / per_iteration["collect"]
    labelling = reward_labelling()
    forward = policy_forward(trainer.ac.policy)
    result = {
        "policy": args.policy,
        "controller": cfg.controller,
        "iterations_timed": args.iterations,
        "steps_per_iteration": cfg.steps_per_iteration,
        "sizes": {"policy_input": trainer.task.obs_dim, "body_state": trainer.task.state_dim,
                  "action": trainer.task.act_dim,
                  "critic_input": trainer.space.dim, "hidden": list(cfg.hidden)},
        "seconds_per_iteration": total,
        "seconds_per_phase": per_iteration,
        "bare_env_steps_per_second": rate,
        "collect_steps_per_second": collect_rate,
        "collect_fraction_of_bare_env": collect_rate / rate,
        "reward_labelling": labelling,
        "policy_forward": forward,
    }
    path = write_result("sail_iteration" if args.policy == "subgoal" else "sail_iteration_mlp", result)
    print(f"one iteration: {total:.2f} s ({', '.join(f'{k} {v:.2f}' for k, v in per_iteration.items())})")
    print(f"env {rate:.0f} steps/s bare, {collect_rate:.0f} collecting ({collect_rate / rate:.0%})")
    print(f"reward labelling: authors' way {labelling['authors_per_step_expert_mean_s']:.2f} s, "
          f"xmorph {labelling['xmorph_once_per_iteration_s'] * 1000:.1f} ms ({labelling['ratio']:.0f}x)")
    print(f"policy mean per step: torch {forward['torch_us_per_step']:.0f} us, numpy "
          f"{forward['numpy_us_per_step']:.0f} us ({forward['ratio']:.1f}x)")
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
