"""How hard policies push against the action box on a body, and whether pushing harder would pay (nothing is
trained).

    python -m benchmarks.probes.action_saturation --body heavy_swimmer \
        --policy sail_init=runs/suite-mismatch-swimmer/cells/heavy_swimmer-sail-s0/checkpoints/pretrained.pt \
        --policy gail=runs/suite-mismatch-swimmer-s9/cells/heavy_swimmer-gail-s0 \
        --policy expert=experts/swimmer/expert.zip --gains 1 1.3 2.5 10 --name action_saturation_heavy_swimmer

Each `--policy LABEL=SPEC` (a run folder, a checkpoint, or an SB3 expert .zip) acts deterministically for
`--episodes` seeded episodes on `--body`'s standard task, its action multiplied by each of `--gains` and then
clipped to [-1, 1] (gain 1: the policy as it is). Per policy and gain: the mean return, the share of action
entries with |a| >= 0.99 (saturated), mean |a|, and the spread (std) of each observation entry, e.g. the
swimmer's joint angles (entries 1, 2) and joint velocities (6, 7). A gain above 1 saturates the policy's own
actions more at the same switching times: if the return rises with it, the policy is held inside the box; if
not, the timing of its gait is what differs.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

import numpy as np
import torch

from benchmarks.common import record_start, write_result


def _policy(spec: str):
    if spec.endswith(".zip"):
        from xmorph.experts.trained import load_expert_policy

        return load_expert_policy(Path(spec))
    from xmorph.rl.policy import load_policy

    return load_policy(spec)


def _measure(task, policy, gain: float, episodes: int) -> dict[str, Any]:
    returns, actions, observations = [], [], []
    for k in range(episodes):
        obs, _ = task.eval_env.reset(seed=10_000 + k)
        total, done = 0.0, False
        while not done:
            action = np.clip(gain * np.asarray(policy(obs), dtype=np.float64), -1.0, 1.0)
            actions.append(action)
            observations.append(obs)
            obs, reward, terminated, truncated, _ = task.eval_env.step(action)
            total, done = total + float(reward), terminated or truncated
        returns.append(total)
    a, o = np.abs(np.array(actions)), np.array(observations)
    return {"mean_return": float(np.mean(returns)), "saturated_share": float((a >= 0.99).mean()),
            "mean_abs_action": float(a.mean()), "observation_std": [round(float(x), 4) for x in o.std(0)]}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--body", required=True)
    parser.add_argument("--policy", action="append", required=True, metavar="LABEL=SPEC")
    parser.add_argument("--gains", nargs="+", type=float, default=[1.0])
    parser.add_argument("--episodes", type=int, default=1)
    parser.add_argument("--name", required=True)
    args = parser.parse_args()
    record_start()
    torch.set_num_threads(1)
    from xmorph.tasks import GymTask

    task = GymTask(args.body)
    out: dict[str, Any] = {}
    for item in args.policy:
        label, _, spec = item.partition("=")
        if not spec:
            parser.error(f"--policy takes LABEL=SPEC, got {item!r}")
        policy = _policy(spec)
        out[label] = {"spec": spec, "by_gain": {}}
        for gain in args.gains:
            row = _measure(task, policy, gain, args.episodes)
            out[label]["by_gain"][str(gain)] = row
            print(label, gain, {k: v for k, v in row.items() if k != "observation_std"})
    task.close()
    path = write_result(args.name, {"body": args.body, "episodes": args.episodes, "gains": args.gains,
                                    "policies": out})
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
