"""Wall-clock of the main command, exactly as a user runs it, on this machine:

    python -m benchmarks.antmaze_default_train

Runs `xmorph train --expert point --imitator ant` with every default (U-maze, 50 generated point demonstrations,
the shipped ant controller, 100 SAIL iterations) into runs/default-point-ant/ (removed first), timing it end to
end, then `xmorph evaluate` on the run folder (100 episodes, with the trajectory plot). Beside it, in the same
invocation, the bare environment's step rate with random actions (before and after the run: one 4096-step
measurement swings by 10-15% on this machine, so the ratio is taken against their mean), against the collection
rate of the run (its env steps over the time spent collecting), and against the rate of the same steps' env.step
calls alone, timed inside the collection (what the policy's actions cost the physics: walls, contacts). Writes
benchmarks/results/antmaze_default_train.json and copies the trajectory plot to
antmaze_default_train_trajectories.png.
"""

from __future__ import annotations

import json
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import torch

from benchmarks.common import RESULTS, env_step_rate, record_start, write_result

RUN = Path("runs") / "default-point-ant"


def main() -> None:
    # SIGTERM (kill, pkill) as SystemExit, so that subprocess.run kills the training child on the way out
    # instead of leaving it running beside whatever comes next
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(143))
    record_start()
    shutil.rmtree(RUN, ignore_errors=True)
    bare_before = env_step_rate("ant", "umaze", steps=4096)
    xmorph = [sys.executable, "-m", "xmorph.cli"]
    start = time.perf_counter()
    subprocess.run([*xmorph, "train", "--expert", "point", "--imitator", "ant", "--runs-dir", str(RUN.parent),
                    "--name", RUN.name], check=True)
    train_s = time.perf_counter() - start
    start = time.perf_counter()
    subprocess.run([*xmorph, "evaluate", str(RUN), "--episodes", "100"], check=True)
    evaluate_s = time.perf_counter() - start
    bare_after = env_step_rate("ant", "umaze", steps=4096)
    bare = (bare_before + bare_after) / 2
    last = torch.load(RUN / "checkpoints" / "latest.pt", weights_only=False)
    timings = last["timings"]
    collect_rate = last["env_steps"] / timings["collect"]
    in_env_rate = last["env_steps"] / timings["collect_in_env"]  # the same steps' env.step alone
    evaluation = json.loads((RUN / "evaluation.json").read_text())
    shutil.copy(RUN / "trajectories.png", RESULTS / "antmaze_default_train_trajectories.png")
    init = [json.loads(line) for line in (RUN / "metrics.jsonl").read_text().splitlines()][0]
    result = {"run_dir": str(RUN), "train_wall_seconds": train_s, "evaluate_wall_seconds": evaluate_s,
              "seconds_per_phase": timings, "sail_env_steps": last["env_steps"],
              "pretrain_env_steps": last["pretrain_env_steps"],
              "bare_env_steps_per_second": bare, "bare_env_before_and_after": [bare_before, bare_after],
              "collect_steps_per_second": collect_rate,
              "env_steps_per_second_inside_collection": in_env_rate,
              "collect_fraction_of_env_inside_collection": collect_rate / in_env_rate,
              "collect_fraction_of_bare_env": collect_rate / bare,
              "init_success_rate_20_episodes": init.get("init/success_rate"), "evaluation": evaluation}
    path = write_result("antmaze_default_train", result)
    print(f"train {train_s / 60:.1f} min, evaluate {evaluate_s:.0f} s; collection {collect_rate:.0f} steps/s = "
          f"{collect_rate / bare:.0%} of the bare env's {bare:.0f} under random actions, "
          f"{collect_rate / in_env_rate:.0%} of the {in_env_rate:.0f} of its own env steps\nwrote {path}")


if __name__ == "__main__":
    main()
