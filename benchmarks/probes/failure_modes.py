"""How a suite's policies fail on a standard task: episodes that end early and episodes that flip, acting by the
policy's mean (what the suite scores) and with Gaussian noise on its actions (what PPO trains on: the policy's
samples, whose std for SAIL stays at the prior's sigma).

    python -m benchmarks.probes.failure_modes --suite runs/suite-ant-avg --policy last --noise 0 0.1 0.3 \\
        --name failure_modes_ant_sail

For each cell folder of the suite (`--cells` picks some) this loads its latest checkpoint: `--policy deployed`
is what the cell was scored by (the checkpoint's policy entry), `--policy last` the last trained policy (the
same unless the run averaged its policies, `ppo.average_decay`), `--policy init` a SAIL cell's init (the policy
pre-trained onto the prior, `checkpoints/pretrained.pt`; a GAIL or AIRL cell has none). With noise 0 and
`--episodes` the cell's `eval_episodes`, the evaluation is the suite's own (`GymTask.evaluate`: the same seeded
episodes), so each cell's `matches_suite` says whether it repeats the score the cell logged. Nothing is trained.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any, Callable

import numpy as np
import torch
import yaml

from benchmarks.common import record_start, write_result


def cell_policy(cell: Path, which: str) -> torch.nn.Module:
    """The deployed or the last policy of a finished SAIL, GAIL or AIRL cell, or a SAIL cell's init (the policy
    pre-trained onto the prior, before PPO)."""
    from xmorph.rl.policy import policy_from_entry

    path = cell / "checkpoints" / ("pretrained.pt" if which == "init" else "latest.pt")
    if not path.is_file():
        why = " (only a SAIL cell has an init)" if which == "init" else ""
        raise SystemExit(f"{cell.name}: no {path.name}{why}")
    blob = torch.load(path, map_location="cpu", weights_only=False)
    policy = policy_from_entry(blob["policy"])
    if which == "last":
        prefix = "policy."
        policy.load_state_dict({k[len(prefix):]: v for k, v in blob["actor_critic"].items()
                                if k.startswith(prefix)})
    return policy


def noisy(act: Callable[[np.ndarray], np.ndarray], std: float, seed: int) -> Callable[[np.ndarray], np.ndarray]:
    """`act` with N(0, std^2) added to each action before the action box's clip, as a sample of the policy."""
    if std == 0:
        return act
    rng = np.random.default_rng(seed)

    def sample(obs: np.ndarray) -> np.ndarray:
        mean = act(obs)
        return np.clip(mean + std * rng.standard_normal(mean.shape), -1.0, 1.0)
    return sample


def logged_final(cell: Path, which: str) -> float | None:
    """The cell's last logged evaluation of this policy (eval/, eval_last_policy/ or init/)."""
    import json

    key = {"init": "init/mean_return", "last": "eval_last_policy/mean_return", "deployed": "eval/mean_return"}[which]
    finals = [json.loads(line).get(key) for line in (cell / "metrics.jsonl").read_text().splitlines()]
    finals = [f for f in finals if f is not None]
    if which == "last" and not finals:  # a run that did not average logs its one policy under eval/
        return logged_final(cell, "deployed")
    return finals[-1] if finals else None


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--suite", required=True, help="a suite folder (its cells/ are read)")
    parser.add_argument("--cells", nargs="+", default=None, help="cell names (default: every finished one)")
    parser.add_argument("--policy", choices=["deployed", "last", "init"], default="deployed")
    parser.add_argument("--noise", type=float, nargs="+", default=[0.0])
    parser.add_argument("--episodes", type=int, default=20)
    parser.add_argument("--name", required=True)
    args = parser.parse_args()
    from xmorph.tasks import GymTask

    record_start()
    cells_dir = Path(args.suite) / "cells"
    names = args.cells or sorted(p.name for p in cells_dir.iterdir() if (p / "result.json").is_file())
    cells: dict[str, Any] = {}
    for name in names:
        cell = cells_dir / name
        imitator = name.split("-")[0]
        act = cell_policy(cell, args.policy).frozen_act()
        task = GymTask(imitator)
        try:
            rows = {}
            for k, std in enumerate(args.noise):
                rows[str(std)] = task.evaluate(noisy(act, std, seed=k), args.episodes)
                print(name, std, rows[str(std)], flush=True)
        finally:
            task.close()
        logged = logged_final(cell, args.policy)
        same_episodes = args.episodes == yaml.safe_load((cell / "config.yaml").read_text())["eval_episodes"]
        cells[name] = {"noise": rows, "logged_final_return": logged,
                       "matches_suite": None if logged is None or "0.0" not in rows or not same_episodes
                       else bool(np.isclose(rows["0.0"]["mean_return"], logged))}
    write_result(args.name, {"suite": args.suite, "policy": args.policy, "episodes": args.episodes,
                             "cells": cells})


if __name__ == "__main__":
    main()
