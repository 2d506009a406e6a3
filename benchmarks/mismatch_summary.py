"""The mismatch suite's one table, benchmarks/results/mismatch.{md,json}, from committed suite results, checked
against issue #5's targets: SAIL at the paper's percent of expert, and SAIL above BC, GAIL and AIRL.

    python -m benchmarks.mismatch_summary mismatch_swimmer mismatch_ant

Each argument names a result written by `python -m benchmarks.mismatch` (benchmarks/results/<name>.json); a
later file's row replaces an earlier file's row for the same (imitator, method), so a rerun of some cells
(e.g. SAIL alone with another setting) stands in for the older ones. Every row keeps the file it came from, and
that file holds the command, commit and budget of its cells. Nothing is trained or evaluated here.
"""

from __future__ import annotations

import argparse
import json
from typing import Any

from benchmarks.common import RESULTS, record_start, write_result
from xmorph.suite import percent_text

BASELINES = ("bc", "gail", "airl")


def merged_rows(names: list[str]) -> list[dict[str, Any]]:
    rows: dict[tuple[str, str], dict[str, Any]] = {}
    for name in names:
        result = json.loads((RESULTS / f"{name}.json").read_text())
        for row in result["rows"]:
            rows[(row["imitator"], row["method"])] = {**row, "source": name,
                                                      "steps_per_cell": result["steps_per_cell"],
                                                      "eval_episodes": result["eval_episodes"],
                                                      "commit": result["commit"][:7]}
    return [rows[key] for key in sorted(rows)]


def targets(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Per imitator: SAIL's percent of expert against the paper's, and whether SAIL beats every baseline
    measured for that body (a missing baseline counts as not beaten, so the check cannot pass by omission)."""
    by_body: dict[str, dict[str, dict[str, Any]]] = {}
    for row in rows:
        by_body.setdefault(row["imitator"], {})[row["method"]] = row
    checks = []
    for body, methods in sorted(by_body.items()):
        sail = methods.get("sail")
        if sail is None:
            continue
        baselines = {m: methods[m]["mean_return"] for m in BASELINES if m in methods}
        checks.append({
            "imitator": body, "sail_percent_of_expert": sail["percent_of_expert"],
            "paper_sail_percent_of_expert": sail["paper_sail_percent_of_expert"],
            "reaches_paper_percent": sail["percent_of_expert"] >= sail["paper_sail_percent_of_expert"],
            "best_baseline": max(baselines, key=baselines.get) if baselines else None,
            "best_baseline_return": max(baselines.values()) if baselines else None,
            "beats_all_baselines": len(baselines) == len(BASELINES)
            and all(sail["mean_return"] > r for r in baselines.values())})
    return checks


def markdown(rows: list[dict[str, Any]], checks: list[dict[str, Any]]) -> str:
    lines = ["| imitator | method | return (mean +- std over seeds) | episode length | ended early / flipped "
             "| % of expert | paper SAIL % | expert as is | from (commit, steps per cell) |",
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for r in rows:
        length = f"{r['mean_episode_length']:.0f}" if "mean_episode_length" in r else "-"
        failed = f"{percent_text(r.get('ended_early_percent'))} / {percent_text(r.get('flipped_percent'))}"
        as_is = f"{r['expert_as_is_return']:.1f}" if "expert_as_is_return" in r else "-"
        lines.append(f"| {r['imitator']} | {r['method']} | {r['mean_return']:.1f} +- {r['std_return']:.1f} "
                     f"({r['seeds']}) | {length} | {failed} | {r['percent_of_expert']:.0f}% | "
                     f"{r['paper_sail_percent_of_expert']:.0f}% | {as_is} | `{r['source']}` ({r['commit']}, "
                     f"{r['steps_per_cell']}) |")
    lines += ["", "Targets of issue #5, per imitator:", "",
              "| imitator | SAIL % of expert | paper's | reached | best baseline | SAIL beats BC, GAIL and AIRL |",
              "| --- | --- | --- | --- | --- | --- |"]
    for c in checks:
        best = f"{c['best_baseline']} {c['best_baseline_return']:.1f}" if c["best_baseline"] else "-"
        lines.append(f"| {c['imitator']} | {c['sail_percent_of_expert']:.1f}% | "
                     f"{c['paper_sail_percent_of_expert']:.1f}% | {'yes' if c['reaches_paper_percent'] else 'no'} "
                     f"| {best} | {'yes' if c['beats_all_baselines'] else 'no'} |")
    reached = sum(c["reaches_paper_percent"] for c in checks)
    beats = sum(c["beats_all_baselines"] for c in checks)
    lines += ["", f"SAIL reaches the paper's percent on {reached} of {len(checks)} bodies and beats every "
              f"baseline on {beats} of {len(checks)} (the target: all 6, and 5 of 6)."]
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("results", nargs="+", help="result names under benchmarks/results/, later ones win")
    parser.add_argument("--name", default="mismatch")
    args = parser.parse_args()
    record_start()
    rows = merged_rows(args.results)
    checks = targets(rows)
    path = write_result(args.name, {"sources": args.results, "rows": rows, "targets": checks})
    info = json.loads(path.read_text())
    episodes = "/".join(str(n) for n in sorted({r["eval_episodes"] for r in rows}))
    header = (f"Made by `{info['command']}` at commit {info['commit'][:7]} from the committed suite results named "
              f"in the last column (each holds its cells' command, commit and budget); {episodes} evaluation "
              f"episodes of the final policy per cell, seeds per row in parentheses. % of expert is of the "
              f"committed expert's return; 'expert as is' is the expert's own policy run on the imitator's body."
              f"\n\n")
    (RESULTS / f"{args.name}.md").write_text(header + markdown(rows, checks))
    print(f"wrote {path} and {RESULTS / f'{args.name}.md'}")


if __name__ == "__main__":
    main()
