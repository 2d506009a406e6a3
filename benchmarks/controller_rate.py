"""How fast a body's controller trains, in env steps per second, for this checkout and an earlier commit:

    python -m benchmarks.controller_rate [--against REV] [--steps 81920] [--morphology ant] [--set FIELD=VALUE ...]
        [--repeats 1]

Runs `xmorph controller train --morphology BODY --steps STEPS` (the open arena, from scratch, seed 0) into
runs/controller-rate[-REV]/ (removed first), on REV's code (a temporary git worktree) and then on this checkout's
with the `--set` fields, in one invocation, so that both see the same machine; reports each run's env steps per
second of training and its phases (collection, PPO) from its last checkpoint, and their ratios. Then the body's
physics alone in as many threads as the run's envs (`physics_ceiling`): this checkout's training with its
collection at that rate, PPO as it ran, is the most this machine allows, and its ratio to REV's the most that a
faster collection alone could bring. With `--repeats N` the pair trains N times, REV's and this checkout's in
turn, and the speed-ups are the medians over the pairs (`repeats` holds each). Writes
benchmarks/results/NAME.json (controller_rate.json).
"""

from __future__ import annotations

import argparse
import contextlib
import os
import shutil
import statistics
import subprocess
import sys
from pathlib import Path

import torch
import yaml

from benchmarks.common import ROOT, checkout, physics_ceiling, record_start, write_result

RUN = Path("runs") / "controller-rate"


def train(run: Path, morphology: str, steps: int, settings: list[str], tree: Path = ROOT) -> dict:
    """The controller's training on the code in `tree`; its env steps, seconds per phase and rate."""
    shutil.rmtree(run, ignore_errors=True)
    sets = [arg for s in settings for arg in ("--set", s)]
    subprocess.run([sys.executable, "-m", "xmorph.cli", "controller", "train", "--morphology", morphology,
                    "--steps", str(steps), "--runs-dir", str(run.parent.resolve()), "--name", run.name, *sets],
                   check=True, env={**os.environ, "PYTHONPATH": str(tree)}, cwd=tree)
    last = torch.load(run / "checkpoints" / "latest.pt", weights_only=False)
    timings = {k: v for k, v in last["timings"].items() if not k.startswith("pretrain")}
    seconds = sum(v for k, v in timings.items() if k != "collect_in_env")
    config = yaml.safe_load((run / "config.yaml").read_text())
    return {"run_dir": str(run), "settings": settings, "env_steps": last["env_steps"], "seconds_per_phase": timings,
            "train_seconds": seconds, "env_steps_per_second": last["env_steps"] / seconds,
            "maze": config["maze"], "num_envs": config.get("num_envs", 1)}  # one env before num_envs


def _speedup(before: dict, after: dict) -> dict[str, float]:
    return {"env_steps_per_second": after["env_steps_per_second"] / before["env_steps_per_second"],
            **{k: before["seconds_per_phase"][k] / after["seconds_per_phase"][k] for k in ("collect", "ppo")}}


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--against", default=None, help="an earlier commit to train first")
    parser.add_argument("--steps", type=int, default=81_920)
    parser.add_argument("--morphology", default="ant")
    parser.add_argument("--set", action="append", default=[], metavar="FIELD=VALUE",
                        help="a ControllerConfig field for this checkout's run")
    parser.add_argument("--repeats", type=int, default=1,
                        help="train the pair (REV's, then this checkout's) this many times; the speed-ups are their "
                             "medians, since one invocation's ratio moves by a tenth with the machine's load")
    parser.add_argument("--name", default="controller_rate", help="the result file's name")
    args = parser.parse_args()
    record_start()
    result: dict = {"morphology": args.morphology, "steps": args.steps}
    pairs: list[dict] = []
    with checkout(args.against) if args.against else contextlib.nullcontext() as tree:
        for _ in range(args.repeats):
            pair = {}
            if args.against:
                pair["against_run"] = train(RUN.with_name(f"{RUN.name}-{args.against}"), args.morphology,
                                            args.steps, [], tree)
            pair["run"] = train(RUN, args.morphology, args.steps, args.set)
            if args.against:
                pair["speedup"] = _speedup(pair["against_run"], pair["run"])
            pairs.append(pair)
    result.update(pairs[-1])  # the last pair's runs; the speed-ups below are the medians over the pairs
    if args.against:
        result["against"] = args.against
        result["speedup"] = {k: statistics.median(p["speedup"][k] for p in pairs) for k in pairs[0]["speedup"]}
    if args.repeats > 1:
        result["repeats"] = pairs
    run = result["run"]
    rates = [p["run"]["env_steps_per_second"] for p in pairs]
    line = f"this checkout: {statistics.median(rates):.0f} env steps/s (median of {rates})"
    if args.against:
        line += f"; speedup {result['speedup']} (per pair: {[p['speedup']['env_steps_per_second'] for p in pairs]})"
    ceiling = physics_ceiling(args.morphology, run["maze"], run["num_envs"])
    ppo = statistics.median(p["run"]["seconds_per_phase"]["ppo"] for p in pairs)
    floor = ppo + run["env_steps"] / ceiling["steps_per_second"]
    result["physics_ceiling"] = {**ceiling, "train_seconds": floor,
                                 "env_steps_per_second": run["env_steps"] / floor}
    line += (f"\nwith collection at the physics ceiling ({ceiling['steps_per_second']:.0f} steps/s in "
             f"{run['num_envs']} threads): {floor:.1f} s, {run['env_steps'] / floor:.0f} env steps/s")
    if args.against:
        before = statistics.median(p["against_run"]["train_seconds"] for p in pairs)
        result["physics_ceiling"]["speedup"] = before / floor
        line += f", {result['physics_ceiling']['speedup']:.2f}x {args.against}"
    path = write_result(args.name, result)
    print(f"{line}\nwrote {path}")


if __name__ == "__main__":
    main()
