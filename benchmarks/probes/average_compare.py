"""The deployed average of a run's policies (`ppo.average_decay`) against its last policy, from committed results.

    python -m benchmarks.probes.average_compare --last SUMMARY_OF_THE_LAST_POLICIES \\
        --averaged SUMMARY_OF_THE_AVERAGED --name average_compare_ant_sail

Averaging does not change what is trained: a cell of the `--averaged` result trains exactly the cell of the same
name in `--last` (same seed and settings otherwise, each iteration's randomness from the seed alone), so the
two learning curves are two policies of one run evaluated on the same seeded episodes: the last policy at each
evaluation, and the average there. This pairs them per evaluation and per cell, and checks that the run did
repeat: the inits (evaluated before any averaging) must agree, as must the last policy's final score, which the
averaged run logs beside its own. Nothing is trained or evaluated here.
"""

from __future__ import annotations

import argparse
import json
from typing import Any

import numpy as np

from benchmarks.common import RESULTS, record_start, write_result


def compare(last: dict[str, Any], averaged: dict[str, Any]) -> dict[str, Any]:
    cells = {}
    for name, curve in sorted(averaged["learning_curves"].items()):
        if name not in last["learning_curves"]:
            continue
        raw = dict((int(step), value) for step, value in last["learning_curves"][name])
        avg = dict((int(step), value) for step, value in curve)
        steps = sorted(set(raw) & set(avg) - {0})
        diffs = [avg[s] - raw[s] for s in steps]
        final = steps[-1]
        cells[name] = {
            "same_init": bool(np.isclose(raw.get(0, np.nan), avg.get(0, np.nan))),
            "same_last_policy": bool(np.isclose(averaged.get("last_policy_returns", {}).get(name, np.nan),
                                                raw[final])),
            "evaluations": len(steps),
            "last_mean": float(np.mean([raw[s] for s in steps])),
            "averaged_mean": float(np.mean([avg[s] for s in steps])),
            "last_std": float(np.std([raw[s] for s in steps])),
            "averaged_std": float(np.std([avg[s] for s in steps])),
            "averaged_above": int(sum(d > 0 for d in diffs)),
            "last_final": raw[final], "averaged_final": avg[final],
        }
    finals = [(c["last_final"], c["averaged_final"]) for c in cells.values()]
    return {"cells": cells, "summary": {
        "cells": len(cells),
        "all_runs_repeated": all(c["same_init"] and c["same_last_policy"] for c in cells.values()),
        "evaluations_averaged_above": sum(c["averaged_above"] for c in cells.values()),
        "evaluations": sum(c["evaluations"] for c in cells.values()),
        "mean_final_last": float(np.mean([f[0] for f in finals])) if finals else None,
        "mean_final_averaged": float(np.mean([f[1] for f in finals])) if finals else None,
    }}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--last", required=True, nargs="+",
                        help="results of the runs deploying their last policy (a later file's cell replaces an "
                             "earlier file's)")
    parser.add_argument("--averaged", required=True, help="result of the same runs deploying the average")
    parser.add_argument("--name", required=True)
    args = parser.parse_args()
    record_start()
    last = {"learning_curves": {}}
    for name in args.last:
        last["learning_curves"].update(json.loads((RESULTS / f"{name}.json").read_text())["learning_curves"])
    averaged = json.loads((RESULTS / f"{args.averaged}.json").read_text())
    result = compare(last, averaged)
    write_result(args.name, {"last": args.last, "averaged": args.averaged, **result})
    for name, c in result["cells"].items():
        print(f"{name}: last {c['last_mean']:.1f} +- {c['last_std']:.1f}, averaged {c['averaged_mean']:.1f} +- "
              f"{c['averaged_std']:.1f} over {c['evaluations']} evaluations (averaged above in "
              f"{c['averaged_above']}); final {c['last_final']:.1f} -> {c['averaged_final']:.1f}"
              f"{'' if c['same_init'] and c['same_last_policy'] else '  (NOT the same run)'}")
    print(json.dumps(result["summary"]))


if __name__ == "__main__":
    main()
