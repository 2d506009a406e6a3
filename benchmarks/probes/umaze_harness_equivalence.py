"""The U-maze scripts that made the committed antmaze rows against the one runner, at a short budget.

    python -m benchmarks.probes.umaze_harness_equivalence --old CHECKOUT --out DIR

CHECKOUT is a checkout of a commit that still has `benchmarks/antmaze_sail.py`, `antmaze_baselines.py` and
`sail_point_umaze.py` (9a6dddb). Each is run there at a short budget (their result files land in CHECKOUT's
benchmarks/results/), and the experiment that replaces it (`benchmarks/experiments/umaze_1m.yaml`,
`umaze_baselines.yaml`, and `xmorph evaluate` of the shipped controller for baseline (a)) is run here with the
same budget; every evaluation figure is compared exactly. Writes benchmarks/results/umaze_harness_equivalence.json.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

from benchmarks.common import record_start, write_result

ITERATIONS = 2
EPISODES = 10
KEYS = ("success_rate", "goal_cell_rate", "mean_return", "flip_rate")


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--old", required=True, help="a checkout with the U-maze scripts")
    parser.add_argument("--out", required=True, help="a scratch folder for the runs")
    args = parser.parse_args()
    record_start()
    old, out = Path(args.old).resolve(), Path(args.out).resolve()
    out.mkdir(parents=True, exist_ok=True)
    here = Path(__file__).resolve().parents[2]
    experiments = here / "benchmarks" / "experiments"
    budget = ["--iterations", str(ITERATIONS), "--eval-episodes", str(EPISODES), "--seeds", "0"]

    def old_script(name: str, *argv: str) -> None:
        _run([sys.executable, "-m", f"benchmarks.{name}", *argv], cwd=out / "old", pythonpath=old)

    def suite(experiment: str, *argv: str) -> dict:
        folder = out / "new" / experiment
        _run([sys.executable, "-m", "xmorph.cli", "suite", str(experiments / f"{experiment}.yaml"), "--out",
              str(folder), "--num-cpus", "1", *budget, *argv], cwd=out, pythonpath=here)
        return {p.parent.name: json.loads(p.read_text()) for p in (folder / "cells").glob("*/result.json")}

    (out / "old").mkdir(exist_ok=True)
    old_results = old / "benchmarks" / "results"
    old_script("antmaze_sail", "--iterations", str(ITERATIONS), "--seed", "0", "--episodes", str(EPISODES),
               "--threads", "1")
    old_script("antmaze_baselines", "--baseline", "straight", "--episodes", str(EPISODES))
    old_script("antmaze_baselines", "--baseline", "dense-ppo", "--seed", "0", "--steps", str(ITERATIONS * 2048),
               "--episodes", str(EPISODES), "--threads", "1")
    for prior in ("default", "weak"):
        old_script("sail_point_umaze", "--iterations", str(ITERATIONS), "--prior", prior, "--episodes",
                   str(EPISODES), "--threads", "1")
    sail = suite("umaze_1m")
    baselines = suite("umaze_baselines")
    baselines_dir = out / "new" / "umaze_baselines" / "cells"
    straight_dir = out / "new" / "straight"
    _run([sys.executable, "-m", "xmorph.cli", "evaluate", str(here / "xmorph/assets/morphologies/ant/controller.pt"),
          "--morphology", "ant", "--maze", "umaze", "--episodes", str(EPISODES), "--out", str(straight_dir)],
         cwd=out, pythonpath=here)

    def old_file(name: str) -> dict:
        return json.loads((old_results / f"{name}.json").read_text())

    sail_cell = next(v for k, v in sail.items() if k.startswith("ant-umaze-sail"))
    point = {k: v for k, v in baselines.items() if k.startswith("point-")}
    pairs = {
        "SAIL final": (old_file("antmaze_umaze_sail_seed0")["final"], sail_cell["evaluation"]),
        "SAIL init": (old_file("antmaze_umaze_sail_seed0")["init"], sail_cell["init_evaluation"]),
        "(a) straight": (old_file("antmaze_umaze_straight")["evaluation"],
                         json.loads((straight_dir / "evaluation.json").read_text())),
        "(c) dense PPO": (old_file("antmaze_umaze_dense_ppo_seed0")["evaluation"],
                          next(v for k, v in baselines.items() if "-ppo-" in k)["evaluation"]),
    }
    for prior in ("default", "weak"):
        cell = next(v for k, v in point.items() if (prior == "weak") == ("weak" in k))
        pairs[f"point -> point {prior}, final"] = (old_file(f"point_umaze_sail_{prior}_seed0")["final"],
                                                   cell["evaluation"])
        pairs[f"point -> point {prior}, init"] = (old_file(f"point_umaze_sail_{prior}_seed0")["init"],
                                                  cell["init_evaluation"])
    rows = {name: {"script": {k: a.get(k) for k in KEYS}, "suite": {k: b.get(k) for k in KEYS},
                   "equal": all(a.get(k) == b.get(k) for k in KEYS)} for name, (a, b) in pairs.items()}
    # the training itself, beyond a short run's evaluation: every logged figure of the last iteration
    runs = {"SAIL training": ("sail-point-ant-s0", out / "new" / "umaze_1m" / "cells" / "ant-umaze-sail-s0"),
            "(c) dense PPO training": ("ppo-dense-ant-umaze-s0", baselines_dir / "ant-umaze-ppo-dense-s0"),
            "point -> point default training": ("bench-sail-point-default-s0",
                                                baselines_dir / "point-umaze-sail-default-s0"),
            "point -> point weak training": ("bench-sail-point-weak-s0", baselines_dir / "point-umaze-sail-weak-s0")}
    for name, (script_run, cell) in runs.items():
        a, b = _last_metrics(out / "old" / "runs" / script_run), _last_metrics(cell)
        rows[name] = {"script": a, "suite": b, "equal": a == b}
    path = write_result("umaze_harness_equivalence", {
        "old_checkout_commit": _commit(old), "iterations": ITERATIONS, "episodes": EPISODES, "rows": rows,
        "all_equal": all(r["equal"] for r in rows.values())})
    for name, r in rows.items():
        print(f"{name:32s} {'equal' if r['equal'] else 'DIFFERENT'}")
        if not r["equal"]:
            print(f"  script: {r['script']}\n  suite:  {r['suite']}")
    print(f"wrote {path}")


def _last_metrics(run_dir: Path) -> dict:
    """The last iteration's logged figures of a run, less its clock."""
    rows = [json.loads(line) for line in (run_dir / "metrics.jsonl").read_text().splitlines()]
    last = [r for r in rows if "env_steps" in r][-1]
    return {k: v for k, v in last.items() if "time" not in k and "second" not in k and k != "wall"}


def _run(cmd: list[str], cwd: Path, pythonpath: Path) -> None:
    print("$", " ".join(cmd), flush=True)
    subprocess.run(cmd, cwd=cwd, check=True, env={**os.environ, "PYTHONPATH": str(pythonpath)})


def _commit(checkout: Path) -> str:
    return subprocess.run(["git", "rev-parse", "HEAD"], cwd=checkout, capture_output=True, text=True).stdout.strip()


if __name__ == "__main__":
    main()
