"""Cross-morphology SAIL: an ant crossing the U-maze from point-mass demonstrations (the paper's Section 5.1.2).

    python -m benchmarks.antmaze_sail [--iterations 300] [--seed 0] [--set FIELD=VALUE ... --name VARIANT]

Trains `xmorph train --expert point --imitator ant` with the shipped ant controller into
runs/sail-point-ant-s<seed>/ (resuming it if it exists), evaluates the pre-trained policy (the paper's "init")
and the final one over 100 episodes each, and writes benchmarks/results/antmaze_umaze_sail_seed<seed>.json and a PNG of the
learning curve, and the final policy alone (small) as antmaze_umaze_sail_seed<seed>_policy.pt, so that
`xmorph evaluate benchmarks/results/antmaze_umaze_sail_seed<seed>_policy.pt --morphology ant --maze umaze` re-checks it.
`--set` changes `SAILConfig` fields (as `xmorph suite --set` does); with `--name VARIANT` the run and the files
are named sail-point-ant-VARIANT-s<seed> and antmaze_sail_VARIANT_s<seed>.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import torch
import yaml

import xmorph
from benchmarks.common import RESULTS, record_start, write_result
from xmorph.config import parse_overrides
from xmorph.controller import shipped_controller
from xmorph.evaluate import evaluate_policy
from xmorph.rl.policy import load_policy, policy_from_entry, save_policy
from xmorph.sail.algorithm import SAIL


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--iterations", type=int, default=300)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--threads", type=int, default=None)
    parser.add_argument("--set", action="append", default=[], metavar="FIELD=VALUE")
    parser.add_argument("--name", default=None, help="a variant's name, needed with --set")
    args = parser.parse_args()
    overrides = parse_overrides(args.set)
    if overrides and not args.name:
        parser.error("--set needs --name, so that the variant does not overwrite the default's files")
    if args.threads:
        torch.set_num_threads(args.threads)
    record_start()
    variant = f"{args.name}-" if args.name else ""
    run_dir = Path("runs") / f"sail-point-ant-{variant}s{args.seed}"
    model = SAIL(expert="point", imitator="ant", maze="umaze", iterations=args.iterations, seed=args.seed,
                 torch_threads=args.threads, **overrides)  # the cross_body preset, as `xmorph train` picks it
    start = time.perf_counter()
    resume = (run_dir / "config.yaml").is_file()
    if resume:  # a larger budget continues the run
        run = yaml.safe_load((run_dir / "config.yaml").read_text())
        if run.get("iterations") != args.iterations:
            (run_dir / "config.yaml").write_text(yaml.safe_dump({**run, "iterations": args.iterations},
                                                                sort_keys=False))
    model.learn(run_dir=run_dir, resume=resume)
    wall = time.perf_counter() - start
    env = xmorph.make_maze_env("ant", "umaze")
    last = torch.load(run_dir / "checkpoints" / "latest.pt", weights_only=False)
    init = evaluate_policy(load_policy(run_dir / "checkpoints" / "pretrained.pt"), env, episodes=args.episodes,
                           progress=False)
    final_policy = policy_from_entry(last["policy"])
    final = evaluate_policy(final_policy.frozen_act(), env, episodes=args.episodes, progress=False)
    rows = [json.loads(line) for line in (run_dir / "metrics.jsonl").read_text().splitlines()]
    curve = [{"iteration": r["step"], "env_steps": r["env_steps"], "success_rate": r["eval/success_rate"],
              "wasserstein": r.get("wasserstein")} for r in rows if "eval/success_rate" in r]
    name = f"antmaze_umaze_sail_{variant.replace('-', '_')}seed{args.seed}"
    run_config = yaml.safe_load((run_dir / "config.yaml").read_text())  # the run's own, resolved
    result = {"run_dir": str(run_dir), "config": run_config,
              "init": init.to_dict(), "final": final.to_dict(), "sail_env_steps": last["env_steps"],
              "pretrain_env_steps": last["pretrain_env_steps"],
              "controller_env_steps": json.loads(shipped_controller("ant").with_suffix(".json")
                                                 .read_text()).get("trained_env_steps"),
              "seconds_per_phase": last["timings"], "wall_seconds_this_invocation": wall, "learning_curve": curve}
    path = write_result(name, result)
    save_policy(final_policy, RESULTS / f"{name}_policy.pt", config=model.config_record())
    _plot(curve, RESULTS / f"{name}.png")
    print(f"init: {init.summary()}\nfinal: {final.summary()}\nwrote {path}")


def _plot(curve: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5, 3), dpi=120)
    ax.plot([c["env_steps"] for c in curve], [c["success_rate"] for c in curve], marker="o", ms=3)
    ax.set_xlabel("ant env steps (SAIL)")
    ax.set_ylabel("success rate (20 episodes)")
    ax.set_ylim(0, 1)
    ax.set_title("point -> ant, U-maze", fontsize=9)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


if __name__ == "__main__":
    main()
