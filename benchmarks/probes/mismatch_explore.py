"""How a mismatch body should explore to pre-train its inverse dynamics g: SAIL's init (the policy pre-trained on
the prior N(g(s, f(s)), sigma^2), before any RL) for each `SAILConfig.explore` mode, beside the expert's own
policy run on the body unchanged.

    python -m benchmarks.probes.mismatch_explore --demos runs/suite-mismatch-swimmer-s4/demos/xmorph/swimmer-expert-v0 \\
        --expert swimmer --imitators heavy_swimmer light_swimmer disabled_swimmer [--episodes 20] [--seeds 0 1] \
        [--set explore_steps=50000 ...]

`--set FIELD=VALUE` sets a `SAILConfig` field for every init (as `xmorph suite mismatch --set` does), e.g. how
many exploration steps or updates g is pre-trained with.

Writes benchmarks/results/mismatch_explore.json (or --name).
"""

from __future__ import annotations

import argparse
import itertools
import tempfile
from pathlib import Path

import torch

from benchmarks.common import record_start, write_result
from xmorph.assets import EXPERTS_DIR
from xmorph.config import parse_overrides
from xmorph.experts.trained import load_expert_policy
from xmorph.sail.algorithm import SAIL
from xmorph.tasks import make_task


def init_return(expert: str, imitator: str, demos: str, explore: str, seed: int, episodes: int,
                overrides: dict | None = None) -> dict:
    trainer = SAIL({"expert": expert, "imitator": imitator, "maze": None, "demos": demos, "seed": seed,
                    "explore": explore, "torch_threads": 1, **(overrides or {})})  # the mismatch_body preset
    with tempfile.TemporaryDirectory() as tmp:
        trainer.build(Path(tmp) / "run")
        trainer.pretrain_state_predictor()
        trainer.pretrain_inverse_dynamics()
        trainer.pretrain_policy()
        policy = trainer.evaluate(episodes, policy=trainer.ac.policy)
        prior = trainer.task.evaluate(trainer.prior_policy(), episodes)
        trainer.task.close()
    return {"explore": explore, "seed": seed, "init_return": policy["mean_return"], "init_std": policy["std_return"],
            "prior_return": prior["mean_return"], "prior_std": prior["std_return"]}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--demos", required=True, help="the expert's Minari dataset (folder)")
    parser.add_argument("--expert", default="swimmer")
    parser.add_argument("--imitators", nargs="+", default=["heavy_swimmer", "light_swimmer", "disabled_swimmer"])
    parser.add_argument("--modes", nargs="+", default=["random", "prior", "bc"])
    parser.add_argument("--episodes", type=int, default=20)
    parser.add_argument("--seeds", type=int, nargs="+", default=[0])
    parser.add_argument("--set", action="append", default=[], metavar="FIELD=VALUE")
    parser.add_argument("--name", default="mismatch_explore")
    args = parser.parse_args()
    record_start()
    torch.set_num_threads(1)
    overrides = parse_overrides(args.set)
    rows = []
    expert_policy = load_expert_policy(EXPERTS_DIR / args.expert / "expert.zip")
    for imitator in args.imitators:
        task = make_task(imitator, None)
        as_is = task.evaluate(expert_policy, args.episodes)["mean_return"]
        task.close()
        for mode, seed in itertools.product(args.modes, args.seeds):
            row = {"imitator": imitator, "expert_as_is_return": as_is,
                   **init_return(args.expert, imitator, args.demos, mode, seed, args.episodes, overrides)}
            rows.append(row)
            print(row, flush=True)
    path = write_result(args.name, {"seeds": args.seeds, "episodes": args.episodes, "demos": args.demos,
                                    "overrides": overrides, "rows": rows})
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
