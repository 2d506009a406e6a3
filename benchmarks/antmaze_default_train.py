"""Wall-clock of the main command, exactly as a user runs it, on this machine:

    python -m benchmarks.antmaze_default_train [--against REV] [--name NAME]

Runs `xmorph train --expert point --imitator ant` with every default (U-maze, 50 generated point demonstrations,
the shipped ant controller, 100 SAIL iterations) into runs/default-point-ant/ (removed first), timing it end to
end, then `xmorph evaluate` on the run folder (100 episodes, with the trajectory plot). Beside it, in the same
invocation, the bare environment's step rate with random actions (before and after the run: one 4096-step
measurement swings by 10-15% on this machine, so the ratio is taken against their mean), against the collection
rate of the run (its env steps over the time spent collecting), and against the rate of the same steps' env.step
calls alone, timed inside the collection (what the policy's actions cost the physics: walls, contacts). And the
ant's physics alone in as many threads as the run's envs (`physics_ceiling`): the run's time with its collection
at that rate and everything else as it ran is the floor that a faster collection alone could reach.

With `--against REV` the same command first runs on REV's code (a temporary git worktree, into
runs/default-point-ant-REV/), so that the two trainings' times and phases are compared on one machine in one
invocation, as ratios. Writes benchmarks/results/NAME.json (antmaze_default_train.json) and copies the
trajectory plot to NAME_trajectories.png.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import torch
import yaml

from benchmarks.common import RESULTS, ROOT, checkout, env_step_rate, physics_ceiling, record_start, write_result

RUN = Path("runs") / "default-point-ant"


def train_and_evaluate(run: Path, tree: Path = ROOT) -> dict:
    """The main command and its evaluation on the code in `tree`, timed; the run's phases and success."""
    shutil.rmtree(run, ignore_errors=True)
    env = {**os.environ, "PYTHONPATH": str(tree)}
    xmorph = [sys.executable, "-m", "xmorph.cli"]
    start = time.perf_counter()
    subprocess.run([*xmorph, "train", "--expert", "point", "--imitator", "ant", "--runs-dir",
                    str(run.parent.resolve()), "--name", run.name], check=True, env=env, cwd=tree)
    train_s = time.perf_counter() - start
    start = time.perf_counter()
    subprocess.run([*xmorph, "evaluate", str(run.resolve()), "--episodes", "100"], check=True, env=env, cwd=tree)
    evaluate_s = time.perf_counter() - start
    last = torch.load(run / "checkpoints" / "latest.pt", weights_only=False)
    timings = last["timings"]
    init = [json.loads(line) for line in (run / "metrics.jsonl").read_text().splitlines()][0]
    return {"run_dir": str(run), "train_wall_seconds": train_s, "evaluate_wall_seconds": evaluate_s,
            "seconds_per_phase": timings, "sail_env_steps": last["env_steps"],
            "pretrain_env_steps": last["pretrain_env_steps"],
            "collect_steps_per_second": last["env_steps"] / timings["collect"],
            "env_steps_per_second_inside_collection": last["env_steps"] / timings["collect_in_env"],
            "init_success_rate_20_episodes": init.get("init/success_rate"),
            # code before num_envs existed collected in one env and wrote no such field
            "num_envs": yaml.safe_load((run / "config.yaml").read_text()).get("num_envs", 1),
            "evaluation": json.loads((run / "evaluation.json").read_text())}


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--against", default=None, help="an earlier commit whose main command runs first")
    parser.add_argument("--name", default="antmaze_default_train", help="the result file's name")
    args = parser.parse_args()
    # SIGTERM (kill, pkill) as SystemExit, so that subprocess.run kills the training child on the way out
    # instead of leaving it running beside whatever comes next
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(143))
    record_start()
    bare_before = env_step_rate("ant", "umaze", steps=4096)
    before = None
    if args.against:
        with checkout(args.against) as tree:
            before = train_and_evaluate(RUN.with_name(f"{RUN.name}-{args.against}"), tree)
    result = train_and_evaluate(RUN)
    bare_after = env_step_rate("ant", "umaze", steps=4096)
    bare = (bare_before + bare_after) / 2
    result.update(bare_env_steps_per_second=bare, bare_env_before_and_after=[bare_before, bare_after],
                  collect_fraction_of_bare_env=result["collect_steps_per_second"] / bare,
                  collect_fraction_of_env_inside_collection=result["collect_steps_per_second"]
                  / result["env_steps_per_second_inside_collection"])
    ceiling = physics_ceiling("ant", "umaze", result["num_envs"])
    floor = (result["train_wall_seconds"] - result["seconds_per_phase"]["collect"]
             + result["sail_env_steps"] / ceiling["steps_per_second"])
    result["physics_ceiling"] = {**ceiling, "train_seconds": floor}
    # start-up, the demonstrations, progress evaluations, checkpoints: the run's time that no phase holds
    result["seconds_outside_phases"] = result["train_wall_seconds"] - sum(
        v for k, v in result["seconds_per_phase"].items() if k != "collect_in_env")
    shutil.copy(RUN / "trajectories.png", RESULTS / f"{args.name}_trajectories.png")
    if before is not None:
        phases = ("collect", "critic", "ppo")
        result.update(against=args.against, against_run=before,
                      speedup={"train": before["train_wall_seconds"] / result["train_wall_seconds"],
                               **{k: before["seconds_per_phase"][k] / result["seconds_per_phase"][k] for k in phases}},
                      share_of_iterations={
                          name: {k: run["seconds_per_phase"][k] / sum(run["seconds_per_phase"][p] for p in phases)
                                 for k in phases} for name, run in (("before", before), ("after", result))})
    path = write_result(args.name, result)
    print(f"train {result['train_wall_seconds'] / 60:.1f} min, evaluate {result['evaluate_wall_seconds']:.0f} s, "
          f"success {result['evaluation']['success_rate']:.2f}; collection {result['collect_steps_per_second']:.0f} "
          f"steps/s = {result['collect_fraction_of_bare_env']:.0%} of the bare env's {bare:.0f} under random actions; "
          f"with collection at the physics ceiling ({ceiling['steps_per_second']:.0f} steps/s), {floor:.0f} s")
    if before is not None:
        print(f"{args.against}: train {before['train_wall_seconds'] / 60:.1f} min, success "
              f"{before['evaluation']['success_rate']:.2f}; speedup {result['speedup']}")
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
