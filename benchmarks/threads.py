"""Torch threads against a busy machine: one SAIL iteration of the main job (point -> ant, U-maze), per phase,
with 1 and 2 torch threads, alone and beside a busy process.

    python -m benchmarks.threads [--iterations 3]

Each condition is a fresh process (`--worker THREADS`) that pre-trains briefly and times `--iterations`
iterations of 2048 steps. "Busy" is a second process spinning on one core, as another job on the machine would.
Writes benchmarks/results/threads.json: seconds per iteration and per phase, and the ratio 2 threads / 1 thread
for each condition (above 1: the second thread costs time).
"""

from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

from benchmarks.common import record_start, write_result

PHASES = ("collect", "critic", "inverse", "ppo")
BUSY = "while True: pass"


def worker(threads: int, iterations: int) -> dict[str, float]:
    from xmorph.sail.algorithm import SAIL

    run_dir = Path(tempfile.mkdtemp()) / "run"
    model = SAIL(expert="point", imitator="ant", maze="umaze", iterations=iterations, explore_steps=2048,
                 inverse_pretrain_updates=100, predictor_epochs=5, pretrain_updates=100, eval_every=10**6,
                 checkpoint_every=10**6, value_warmup=0, torch_threads=threads)
    model.learn(run_dir=run_dir, progress=False)
    shutil.rmtree(run_dir.parent)
    per_phase = {k: model.timings.get(k, 0.0) / iterations for k in PHASES}  # no "inverse": g is fixed
    return {"seconds_per_iteration": sum(per_phase.values()), **{f"{k}_seconds": v for k, v in per_phase.items()}}


def measure(threads: int, iterations: int, busy: bool) -> dict[str, float]:
    spinner = subprocess.Popen([sys.executable, "-c", BUSY]) if busy else None
    try:
        out = subprocess.run([sys.executable, "-m", "benchmarks.threads", "--worker", str(threads),
                              "--iterations", str(iterations)], capture_output=True, text=True, check=True)
    finally:
        if spinner is not None:
            spinner.kill()
            spinner.wait()
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--iterations", type=int, default=3)
    parser.add_argument("--worker", type=int, default=None, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.worker is not None:
        print(json.dumps(worker(args.worker, args.iterations)))
        return
    record_start()
    result = {"iterations_timed": args.iterations, "busy_process": f"python -c '{BUSY}'"}
    for condition, busy in (("alone", False), ("beside_a_busy_process", True)):
        timed = {threads: measure(threads, args.iterations, busy) for threads in (1, 2)}
        result[condition] = {"1_thread": timed[1], "2_threads": timed[2],
                             "ratio_2_to_1": {k: timed[2][k] / timed[1][k] for k in timed[1] if timed[1][k]}}
        one, two = timed[1]["seconds_per_iteration"], timed[2]["seconds_per_iteration"]
        print(f"{condition}: 1 thread {one:.2f} s/iteration, 2 threads {two:.2f} s ({two / one:.2f}x)")
    print(f"wrote {write_result('threads', result)}")


if __name__ == "__main__":
    main()
