"""How each cell of a suite trained, from its metrics.jsonl: the spread of PPO's step size and of the learned
reward's scale over the iterations, so that a final score can be read against how stable its run was.

    python -m benchmarks.probes.suite_diagnostics --suite runs/suite-mismatch-ant --name mismatch_ant_diagnostics

Per cell and metric (approx_kl, clip_frac, wasserstein for SAIL, disc_loss for GAIL/AIRL, reward_mean), the
median, 90th percentile and maximum over the policy-updating iterations. Nothing is trained or evaluated here.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import numpy as np

from benchmarks.common import record_start, write_result

METRICS = ("approx_kl", "clip_frac", "wasserstein", "disc_loss", "reward_mean")


def cell_diagnostics(metrics_file: Path) -> dict[str, dict[str, float]]:
    rows = [json.loads(line) for line in metrics_file.read_text().splitlines() if line.strip()]
    # the value warm-up's iterations update no policy: their approx_kl is 0 and says nothing
    rows = [r for r in rows if r.get("step", 0) > 0 and r.get("approx_kl", 0.0) != 0.0]
    out = {}
    for key in METRICS:
        values = np.array([r[key] for r in rows if key in r], dtype=float)
        if len(values):
            out[key] = {"median": float(np.median(values)), "p90": float(np.percentile(values, 90)),
                        "max": float(values.max()), "iterations": int(len(values))}
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--suite", required=True, help="a suite folder (its cells/ hold the run folders)")
    parser.add_argument("--name", required=True)
    args = parser.parse_args()
    record_start()
    cells: dict[str, Any] = {f.parent.name: cell_diagnostics(f)
                             for f in sorted((Path(args.suite) / "cells").glob("*/metrics.jsonl"))}
    path = write_result(args.name, {"suite_folder": args.suite, "cells": cells})
    for name, stats in cells.items():
        shown = ", ".join(f"{k} {v['median']:.3g} (p90 {v['p90']:.3g}, max {v['max']:.3g})" for k, v in stats.items())
        print(f"{name}: {shown}")
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
