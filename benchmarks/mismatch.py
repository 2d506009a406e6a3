"""The dynamics-mismatch suite as a committed result: `xmorph suite mismatch` with the given cells, then the table
with the commit, the machine and the exact command into benchmarks/results/<name>.{json,md}.

    python -m benchmarks.mismatch --out runs/suite-mismatch-swimmer-s4 \\
        --imitators heavy_swimmer light_swimmer disabled_swimmer --methods sail bc gail airl --seeds 0 \\
        --steps 300000 [--num-cpus 2] [--name mismatch_swimmer]

The suite resumes: cells already finished in --out (by this script or by `xmorph suite mismatch` with the same
settings) are read back, not retrained, so this also turns a finished suite run into a result file.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from benchmarks.common import RESULTS, record_start, write_result
from xmorph.config import parse_overrides
from xmorph.morphology import load_morphology_dir
from xmorph.suite import run_mismatch_suite


def _cell_metrics(cells: Path):
    """(cell name, its metrics.jsonl rows) for each cell with a training run."""
    for metrics in sorted(cells.glob("*/metrics.jsonl")):
        yield metrics.parent.name, [json.loads(line) for line in metrics.read_text().splitlines() if line.strip()]


def learning_curves(cells: Path) -> dict[str, list[list[float]]]:
    """Per cell with a training run: [iteration, mean evaluation return] from its metrics.jsonl, iteration 0
    being the pre-trained init, so that a final score can be read against the run's own swings."""
    return {name: [[row["step"], value] for row in rows for key, value in row.items()
                   if key in ("init/mean_return", "eval/mean_return")]
            for name, rows in _cell_metrics(cells)}


def last_policy_returns(cells: Path) -> dict[str, float]:
    """Per cell that deployed an average of its policies (`ppo.average_decay`): the final evaluation of the
    last policy itself, logged beside the average's at the end of training."""
    return {name: rows[-1]["eval_last_policy/mean_return"] for name, rows in _cell_metrics(cells)
            if rows and "eval_last_policy/mean_return" in rows[-1]}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", required=True, help="the suite folder (resumed if it exists)")
    parser.add_argument("--imitators", nargs="+", default=None)
    parser.add_argument("--methods", nargs="+", default=None)
    parser.add_argument("--seeds", type=int, nargs="+", default=[0])
    parser.add_argument("--steps", type=int, default=300_000)
    parser.add_argument("--num-demos", type=int, default=20)
    parser.add_argument("--eval-episodes", type=int, default=20)
    parser.add_argument("--num-cpus", type=int, default=None)
    parser.add_argument("--address", default=None)
    parser.add_argument("--set", action="append", default=[], metavar="FIELD=VALUE",
                        help="a config field for every cell, as for `xmorph suite mismatch --set`")
    parser.add_argument("--morphology-dir", action="append", default=[], metavar="DIR",
                        help="also load morphology YAMLs from DIR: bodies of your own as imitators")
    parser.add_argument("--name", default="mismatch")
    parser.add_argument("--note", default="", help="stored with the result (e.g. where the cells were trained)")
    args = parser.parse_args()
    record_start()
    for folder in args.morphology_dir:
        load_morphology_dir(folder)
    table = run_mismatch_suite(args.out, imitators=args.imitators, methods=args.methods, seeds=args.seeds,
                               steps=args.steps, num_demos=args.num_demos, eval_episodes=args.eval_episodes,
                               address=args.address, num_cpus=args.num_cpus,
                               overrides=parse_overrides(args.set))
    path = write_result(args.name, {"suite_folder": args.out, "note": args.note, **table,
                                    "learning_curves": learning_curves(Path(args.out) / "cells"),
                                    "last_policy_returns": last_policy_returns(Path(args.out) / "cells")})
    info = json.loads(path.read_text())
    header = (f"Made by `{info['command']}` at commit {info['commit'][:7]}{' (dirty)' if info['dirty'] else ''} on "
              f"{info['machine']['cpus']} CPUs: {args.steps} env steps per cell, seeds {args.seeds}, "
              f"{args.eval_episodes} evaluation episodes of the final policy, {args.num_demos} expert "
              f"demonstrations; % of expert is of the committed expert's return (the shipped <body>/expert.json); "
              f"'expert as is' is the expert's own policy run on the imitator's body.\n\n")
    (RESULTS / f"{args.name}.md").write_text(header + (Path(args.out) / "mismatch.md").read_text())
    print(f"wrote {path} and {RESULTS / f'{args.name}.md'}")


if __name__ == "__main__":
    main()
