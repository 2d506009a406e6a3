"""A new body in half an hour: a variant of the ant with no controller of its own, end to end as a user runs it.

    python -m benchmarks.variant_body --imitator heavy_ant [--morphology-dir benchmarks/bodies] [--seed 0]

Runs `xmorph train --expert point --imitator BODY` (the default main job in the U-maze: the ant's controller
adapted to the body first, then SAIL) into runs/variant-<body>-s<seed>/, timed, unless that run has finished
already (then it is read back); evaluates SAIL's init and final policy over 100 episodes and writes
benchmarks/results/variant_<body>_umaze_seed<seed>.json: the controller's source and adaptation steps and minutes,
SAIL's steps and minutes, the wall clock of the command, and the success rates.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

import torch

import xmorph
from benchmarks.common import record_start, write_result
from xmorph.evaluate import evaluate_policy
from xmorph.morphology import load_morphology_dir
from xmorph.rl.policy import load_policy, load_policy_module, policy_from_entry
from xmorph.runs import Run, latest_checkpoint


def _minutes(checkpoint: Path) -> tuple[int, float]:
    """A finished run's env steps and training minutes (its phases' seconds, kept across resumes)."""
    state = torch.load(checkpoint, map_location="cpu", weights_only=False)
    seconds = sum(v for k, v in state.get("timings", {}).items() if k != "collect_in_env")
    return int(state["env_steps"]), seconds / 60


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--imitator", required=True)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--morphology-dir", action="append", default=[])
    parser.add_argument("--runs-dir", default="runs")
    parser.add_argument("--name", default=None, help="the run folder (default: variant-<body>-s<seed>)")
    parser.add_argument("--note", default="", help="stored with the result (e.g. which code trained a read-back run)")
    parser.add_argument("--result", default=None,
                        help="the result file's name (default: variant_<body>_<maze>_seed<seed>)")
    args = parser.parse_args()
    record_start()
    for folder in args.morphology_dir:
        load_morphology_dir(folder)
    runs = Path(args.runs_dir)
    run_dir = runs / (args.name or f"variant-{args.imitator}-s{args.seed}")
    wall = None
    if not (run_dir / "checkpoints" / "latest.pt").is_file():
        command = [sys.executable, "-m", "xmorph.cli", *[f"--morphology-dir={d}" for d in args.morphology_dir],
                   "train", "--expert", "point", "--imitator", args.imitator, "--seed", str(args.seed),
                   "--runs-dir", str(runs), "--name", run_dir.name]
        if (run_dir / "config.yaml").is_file():
            command = [sys.executable, "-m", "xmorph.cli", "train", "--resume", str(run_dir)]
        start = time.perf_counter()
        subprocess.run(command, check=True)
        wall = time.perf_counter() - start
    config = Run(run_dir, resume=True, tensorboard=False).config
    controller_dir = Path(config["controller"]).parent.parent
    controller = Run(controller_dir, resume=True, tensorboard=False).config
    adapt_steps, adapt_minutes = _minutes(latest_checkpoint(controller_dir))
    sail_steps, sail_minutes = _minutes(run_dir / "checkpoints" / "latest.pt")
    calibration = run_dir / "controller_gain_calibration.json"
    env = xmorph.make_maze_env(args.imitator, config["maze"])
    init = evaluate_policy(load_policy(run_dir / "checkpoints" / "pretrained.pt"), env, episodes=args.episodes,
                           progress=False)
    final_policy = policy_from_entry(torch.load(run_dir / "checkpoints" / "latest.pt", weights_only=False)["policy"])
    final = evaluate_policy(final_policy.frozen_act(), env, episodes=args.episodes, progress=False)
    env.close()
    gain = controller.get("action_gain")
    if gain is None and controller.get("init_from"):  # fine-tuned at its starting controller's own gain
        gain = load_policy_module(controller["init_from"]).kwargs.get("action_gain", 1.0)
    path = write_result(args.result or f"variant_{args.imitator}_{config['maze']}_seed{args.seed}", {
        "imitator": args.imitator, "base": xmorph.get_morphology(args.imitator).base, "run_dir": str(run_dir),
        "note": args.note,
        "controller_source": f"adapted from {_in_repository(controller['init_from'])}" if controller.get("init_from")
        else "trained from scratch", "controller_run": str(controller_dir),
        "action_gain": gain,
        "gain_calibration": json.loads(calibration.read_text()) if calibration.is_file() else None,
        "adaptation_env_steps": adapt_steps, "adaptation_minutes": adapt_minutes,
        "sail_env_steps": sail_steps, "sail_minutes": sail_minutes,
        "wall_minutes_this_invocation": wall / 60 if wall else None,
        "init": init.to_dict(), "final": final.to_dict(), "config": config})
    print(f"{args.imitator}: adaptation {adapt_minutes:.1f} min, SAIL {sail_minutes:.1f} min; success init "
          f"{init.success_rate:.2f}, final {final.success_rate:.2f}; wrote {path}")



def _in_repository(path: str) -> str:
    """A path inside the checkout as relative to its root (the committed result does not name this machine's
    folders)."""
    root = Path(__file__).resolve().parent.parent
    resolved = Path(path).resolve()
    return str(resolved.relative_to(root)) if resolved.is_relative_to(root) else path


if __name__ == "__main__":
    main()
