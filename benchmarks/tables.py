"""Every results table of the README and the docs, from the committed run summaries under benchmarks/results/
(nothing is trained or evaluated here):

    python -m benchmarks.tables            # write docs/results/<table>.{md,json} and the copies embedded in pages
    python -m benchmarks.tables --check    # exit 1, naming them, if any table or embedded copy is stale

A page embeds a table between ``<!-- table: NAME -->`` and ``<!-- /table -->``; the generator rewrites what lies
between. Each table below names the summaries it reads; a summary holds the command, commit and machine that
made it (`xmorph suite`'s <experiment>.json, or a benchmark script's result file).
"""

from __future__ import annotations

import argparse
import json
import re
import sys
from pathlib import Path
from typing import Any, Callable

import numpy as np

from benchmarks.common import RESULTS
from xmorph.assets import REFERENCE_DIR
from xmorph.maze import get_maze
from xmorph.registry import read_yaml
from xmorph.sail.algorithm import SAILConfig
from xmorph.suite import cells_table, percent_text, standard_markdown

ROOT = RESULTS.parent.parent
OUT = ROOT / "docs" / "results"
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md"))]
EMBEDDED = re.compile(r"(<!-- table: (\w+) -->\n)(.*?)(<!-- /table -->)", re.S)

MISMATCH_SOURCES = [  # later ones replace an earlier row of the same (imitator, method)
    "mismatch_swimmer_bodies_all_methods", "mismatch_ant_bodies_baselines", "mismatch_disabled_ant_sail_kl01",
    "mismatch_heavy_ant_sail_sigma01_kl01", "mismatch_light_ant_sail_kl01", "mismatch_disabled_swimmer_sail_kl01",
    "mismatch_heavy_light_swimmer_sail_kl01"]
"""The mismatch table's summaries: each body's row at the settings its SAIL was measured with."""
BASELINES = ("bc", "gail", "airl")


def _load(name: str) -> dict[str, Any]:
    return json.loads((RESULTS / f"{name}.json").read_text())


def _glob(pattern: str) -> list[dict[str, Any]]:
    return [json.loads(p.read_text()) for p in sorted(RESULTS.glob(f"{pattern}.json"))]


def _spread(values: list[float], digits: int = 2) -> str:
    per_seed = ", ".join(f"{x:.{digits}f}" for x in values)
    if len(values) == 1:
        return f"{values[0]:.{digits}f}"
    return f"{np.mean(values):.{digits}f} +- {np.std(values):.{digits}f} ({per_seed})"


# ---- point -> ant in the U-maze ---------------------------------------------------------------------------------
def _antmaze_row(name: str, runs: list[dict], success_of, steps_of, note: str = "") -> dict | None:
    if not runs:
        return None
    rates = [success_of(r) for r in runs]
    return {"method": name, "seeds": [r.get("seed", r.get("config", {}).get("seed")) for r in runs],
            "success_per_seed": rates, "success_mean": float(np.mean(rates)),
            "success_std": float(np.std(rates)), "train_env_steps": steps_of(runs[0]), "note": note,
            "commits": sorted({r["commit"][:7] for r in runs})}


def antmaze() -> tuple[str, dict]:
    """Point -> ant, U-maze: success over 100 evaluation episodes per seed of SAIL, its init and the baselines.
    The files were written by the scripts the experiments umaze_1m.yaml and umaze_baselines.yaml replaced (the
    same figures at a short budget: umaze_harness_equivalence.json), in their own format."""
    sail = _glob("antmaze_umaze_sail_seed[0-9]")
    final, steps = (lambda r: r["final"]["success_rate"]), (lambda r: r["sail_env_steps"])
    rows = [
        _antmaze_row("SAIL point -> ant (final)", sail, final, steps,
                     f"plus {sail[0]['controller_env_steps']:,} controller pre-training steps (once per body) and "
                     f"{sail[0]['config']['explore_steps']:,} exploration steps" if sail else ""),
        _antmaze_row("(b) controller following f's subgoals, no RL (SAIL's init)", sail,
                     lambda r: r["init"]["success_rate"], lambda r: 0, "the same runs before SAIL's iterations"),
        _antmaze_row("(a) controller straight at the goal", _glob("antmaze_umaze_straight"),
                     lambda r: r["evaluation"]["success_rate"], lambda r: 0, "deterministic: one evaluation"),
        _antmaze_row("(c) plain PPO on the dense reward", _glob("antmaze_umaze_dense_ppo_seed*"),
                     lambda r: r["evaluation"]["success_rate"], lambda r: r["ant_env_steps_trained"]),
        _antmaze_row("point -> point SAIL, weak prior", _glob("point_umaze_sail_weak_seed0"), final,
                     lambda r: r.get("env_steps", r.get("sail_env_steps")), "point steps, not ant steps"),
        _antmaze_row("point -> point SAIL, default", _glob("point_umaze_sail_default_seed0"), final,
                     lambda r: r.get("env_steps", r.get("sail_env_steps")), "point steps, not ant steps"),
    ]
    for path in sorted(RESULTS.glob("antmaze_umaze_sail_*_seed*.json")):  # variants: `--set ... --name VARIANT`
        runs = [json.loads(path.read_text())]
        settings = " ".join(re.findall(r"--set (\S+)", runs[0]["command"]))
        variant = re.fullmatch(r"antmaze_umaze_sail_(.+)_seed\d+\.json", path.name).group(1)
        rows.append(_antmaze_row(f"SAIL variant {variant} (final; init {runs[0]['init']['success_rate']:.2f})",
                                 runs, final, steps, f"`--set {settings}`, earlier subgoal settings"))
    rows = [r for r in rows if r is not None]
    lines = ["| method | success (100 episodes per seed) | seeds | train env steps | commit | note |",
             "| --- | --- | --- | --- | --- | --- |"]
    for r in rows:
        lines.append(f"| {r['method']} | {_spread(r['success_per_seed'])} | {len(r['success_per_seed'])} | "
                     f"{r['train_env_steps']:,} | {', '.join(r['commits'])} | {r['note']} |")
    return "\n".join(lines) + "\n", {"rows": rows}


MAZES_SOURCES = ["antmaze_mazes", "antmaze_mazes_value64", "antmaze_mazes_large_value64", "antmaze_umaze_minibatch256",
                 "antmaze_medium_minibatch256", "antmaze_large_subgoal_cells08", "antmaze_mazes_default_command",
                 "antmaze_large_maze_controller", "antmaze_large_maze_controller_kl3", "antmaze_umaze_near_subgoals"]
"""`xmorph suite benchmarks/experiments/mazes.yaml` summaries; a later one replaces an earlier one's mazes."""


def _latest_cells(sources: list[str], field: str) -> dict[Any, tuple[str, list[dict]]]:
    """The cells of these suite summaries by their config's `field` (a maze, a task): for each value, the cells of
    the last summary that has it, and that summary's name."""
    latest: dict[Any, tuple[str, list[dict]]] = {}
    for name in sources:
        if (RESULTS / f"{name}.json").is_file():
            found: dict[Any, list[dict]] = {}
            for cell in _load(name)["cells"]:
                found.setdefault(cell["config"][field], []).append(cell)
            latest.update({value: (name, cells) for value, cells in found.items()})
    return latest


def mazes() -> tuple[str, dict]:
    """Point -> ant in every built-in maze with the default command, from the summaries of `xmorph suite
    benchmarks/experiments/mazes.yaml`: success, reaching the goal's cell and flips, per maze over 3 seeds."""
    by_maze = _latest_cells(MAZES_SOURCES, "maze")
    if not by_maze:
        return "Not measured yet.\n", {"rows": []}
    lines = ["| maze | steps allowed | init | final: success over 100 episodes per seed | goal's cell | flips | "
             "minutes of training | commit |", "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    rows = []
    for maze in sorted(by_maze, key=lambda m: ("umaze", "medium", "large").index(m) if m in
                       ("umaze", "medium", "large") else 3):
        source, found = by_maze[maze]
        cells = sorted(found, key=lambda c: c["config"]["seed"])
        final = [c["evaluation"]["success_rate"] for c in cells]
        commit = _load(source)["commit"][:7]
        row = {"maze": maze, "seeds": [c["config"]["seed"] for c in cells], "success_per_seed": final,
               "success_mean": float(np.mean(final)),
               "init_per_seed": [c["init_evaluation"]["success_rate"] for c in cells],
               "goal_cell_rate": float(np.mean([c["evaluation"]["goal_cell_rate"] for c in cells])),
               "flip_rate": float(np.mean([c["evaluation"]["flip_rate"] for c in cells])),
               "train_minutes": float(np.mean([c["train_seconds"] for c in cells])) / 60,
               "max_episode_steps": get_maze(maze).time_limit("ant"), "source": source, "commit": commit}
        rows.append(row)
        lines.append(f"| {maze} | {row['max_episode_steps']} | {_spread(row['init_per_seed'])} | {_spread(final)} | "
                     f"{row['goal_cell_rate']:.2f} | {row['flip_rate']:.2f} | {row['train_minutes']:.1f} | {commit} |")
    lines.append("")
    for source in dict.fromkeys(r["source"] for r in rows):
        summary = _load(source)
        lines.append(f"From `{summary['command']}` at {summary['commit'][:7]} ({summary['machine']['cpu_model']}).  ")
    return "\n".join(lines) + "\n", {"rows": rows}


# ---- the dynamics-mismatch suite --------------------------------------------------------------------------------
def mismatch_rows(names: list[str]) -> list[dict[str, Any]]:
    rows: dict[tuple[str, str], dict[str, Any]] = {}
    for name in names:
        result = _load(name)
        for row in result["rows"]:
            rows[(row["imitator"], row["method"])] = {**row, "source": name,
                                                      "steps_per_cell": result["steps_per_cell"],
                                                      "eval_episodes": result["eval_episodes"],
                                                      "commit": result["commit"][:7]}
    return [rows[key] for key in sorted(rows)]


def mismatch_targets(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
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


def mismatch() -> tuple[str, dict]:
    """The mismatch suite's table, each body's rows from the summary of the settings it was measured at."""
    rows = mismatch_rows(MISMATCH_SOURCES)
    checks = mismatch_targets(rows)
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
    lines += ["", "| imitator | SAIL % of expert | paper's | reached | best baseline | SAIL beats BC, GAIL and AIRL |",
              "| --- | --- | --- | --- | --- | --- |"]
    for c in checks:
        best = f"{c['best_baseline']} {c['best_baseline_return']:.1f}" if c["best_baseline"] else "-"
        lines.append(f"| {c['imitator']} | {c['sail_percent_of_expert']:.1f}% | "
                     f"{c['paper_sail_percent_of_expert']:.1f}% | {'yes' if c['reaches_paper_percent'] else 'no'} "
                     f"| {best} | {'yes' if c['beats_all_baselines'] else 'no'} |")
    return "\n".join(lines) + "\n", {"sources": MISMATCH_SOURCES, "rows": rows, "targets": checks}


# ---- the refactor against the code before it --------------------------------------------------------------------
REFACTOR_RUNS = {"refactor_disabled_swimmer_sail_seed0": "after the merge",
                 "refactor_heavy_ant_sail_seed0": "after the merge",
                 "refactor_heavy_ant_sail_seed0_before_merge": "before the merge"}
"""One SAIL mismatch row per body kind on one machine, from the code after the training loops were merged and,
for the heavy ant, before it."""


def refactor() -> tuple[str, dict]:
    """SAIL, seed 0, 300k steps, per body kind: the final return, its learning curve's evaluations, the
    committed table's seeds beside it (made on another CPU), and whether two codes' curves agree."""
    committed = {r["imitator"]: r for r in mismatch_rows(MISMATCH_SOURCES) if r["method"] == "sail"}
    runs = {name: _load(name) for name in REFACTOR_RUNS}
    rows = []
    for name, code in REFACTOR_RUNS.items():
        result, row = runs[name], runs[name]["rows"][0]
        curve = next(iter(result["learning_curves"].values()))
        same = [n for n in runs if n != name and runs[n]["rows"][0]["imitator"] == row["imitator"]]
        rows.append({"source": name, "imitator": row["imitator"], "code": code, "commit": result["commit"][:7],
                     "mean_return": row["mean_return"], "percent_of_expert": row["percent_of_expert"],
                     "expert_as_is_return": row["expert_as_is_return"], "curve": curve,
                     "committed_mean": committed[row["imitator"]]["mean_return"],
                     "committed_std": committed[row["imitator"]]["std_return"],
                     "committed_seeds": committed[row["imitator"]]["seeds"],
                     "committed_expert_as_is": committed[row["imitator"]]["expert_as_is_return"],
                     "curve_identical_to": [n for n in same if next(iter(runs[n]["learning_curves"].values()))
                                            == curve]})
    lines = ["| imitator | code (commit) | SAIL final, seed 0 | evaluations identical to | committed (seeds), "
             "another CPU | expert as is here / committed |", "| --- | --- | --- | --- | --- | --- |"]
    for r in rows:
        same = ", ".join(f"`{n}` (all {len(r['curve'])})" for n in r["curve_identical_to"]) or "-"
        lines.append(f"| {r['imitator']} | {r['code']} ({r['commit']}) | {r['mean_return']:.1f} "
                     f"({r['percent_of_expert']:.0f}%) | {same} | {r['committed_mean']:.1f} "
                     f"+- {r['committed_std']:.1f} ({r['committed_seeds']}) | {r['expert_as_is_return']:.1f} / "
                     f"{r['committed_expert_as_is']:.1f} |")
    return "\n".join(lines) + "\n", {"rows": rows}


# ---- a new body in half an hour ---------------------------------------------------------------------------------
def variants() -> tuple[str, dict]:
    """Variants of the ant with no controller of their own, end to end (`benchmarks.variant_body`): the ant's
    controller adapted to the body, then SAIL's default main job in the U-maze; success over 100 episodes."""
    rows = []
    for path in sorted(RESULTS.glob("variant_*_seed*.json")):
        r = json.loads(path.read_text())
        total = r["adaptation_minutes"] + r["sail_minutes"]
        rows.append({"imitator": r["imitator"], "seed": r["config"]["seed"], "maze": r["config"]["maze"],
                     "controller": r["controller_source"].replace(str(ROOT) + "/", "").replace("/work/bench-wt/", ""),
                     "action_gain": r.get("action_gain"),
                     "adaptation_env_steps": r["adaptation_env_steps"], "adaptation_minutes": r["adaptation_minutes"],
                     "sail_env_steps": r["sail_env_steps"], "sail_minutes": r["sail_minutes"],
                     "training_minutes": total, "wall_minutes": r["wall_minutes_this_invocation"],
                     "init_success": r["init"]["success_rate"], "final_success": r["final"]["success_rate"],
                     "final_flip_rate": r["final"]["flip_rate"], "commit": r["commit"][:7],
                     "load_average_1min": r["machine"]["load_average_1min"], "note": r.get("note", ""),
                     # the default command's rows carry its file name; another name is another setting
                     "default_command": path.stem == f"variant_{r['imitator']}_{r['config']['maze']}_seed"
                                                    f"{r['config']['seed']}"})
    lines = ["| body | maze | seed | controller | gain | adaptation: steps, min | SAIL: steps, min | "
             "training min (wall) | success: init -> final | flips | commit |",
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    notes: list[str] = []  # one footnote per distinct note, shared by the rows that carry it
    for r in rows:
        wall = f" ({r['wall_minutes']:.0f})" if r["wall_minutes"] else ""
        gain = "-" if r["action_gain"] is None else f"{r['action_gain']:.2f}"
        if r["note"] and r["note"] not in notes:
            notes.append(r["note"])
        body = f"{r['imitator']} [{notes.index(r['note']) + 1}]" if r["note"] else r["imitator"]
        lines.append(f"| {body} | {r['maze']} | {r['seed']} | {r['controller']} | {gain} | "
                     f"{r['adaptation_env_steps']:,}, "
                     f"{r['adaptation_minutes']:.1f} | {r['sail_env_steps']:,}, {r['sail_minutes']:.1f} | "
                     f"{r['training_minutes']:.1f}{wall} | {r['init_success']:.2f} -> {r['final_success']:.2f} | "
                     f"{r['final_flip_rate']:.2f} | {r['commit']} |")
    if notes:
        lines += [""] + [f"[{i}] {n}  " for i, n in enumerate(notes, 1)]
    return "\n".join(lines) + "\n", {"rows": rows}


# ---- a robot of another kind ------------------------------------------------------------------------------------
ROVER_SOURCES = ["rover_mazes", "rover_large_maze"]
"""`xmorph suite benchmarks/experiments/rover.yaml` summaries; a later one replaces an earlier one's mazes."""


def rover() -> tuple[str, dict]:
    """The rover's controller (trained from scratch, shipped) and point -> rover in the built-in mazes, from the
    summaries of `xmorph suite benchmarks/experiments/rover.yaml`."""
    made = json.loads((ROOT / "xmorph" / "assets" / "morphologies" / "rover" / "controller.json").read_text())
    walk = made["path_following"]
    lines = [f"Controller: `{made['made_by']}`, {made['train_seconds'] / 60:.1f} min of training; it reaches "
             f"{made['reach_accuracy']['reach_rate']:.2f} of subgoals a cell away within 100 steps and walks paths at "
             f"{100 * walk['cells_per_step']:.2f} cells per 100 steps, falling in {walk['fall_rate']:.0%} of "
             f"{walk['walks']} walks.", ""]
    data: dict[str, Any] = {"controller": made}
    by_maze = _latest_cells(ROVER_SOURCES, "maze")
    if by_maze:
        markdown, table = cells_table([cell for _, cells in by_maze.values() for cell in cells])
        lines.append(markdown.rstrip("\n"))
        lines.append("")
        for name in dict.fromkeys(source for source, _ in by_maze.values()):
            summary = _load(name)
            lines.append(f"From `{summary['command']}` at {summary['commit'][:7]}.  ")
        data.update(table)
    else:
        lines.append("Point -> rover: not measured yet.")
    return "\n".join(lines) + "\n", data


# ---- the standard imitation benchmark --------------------------------------------------------------------------
STANDARD_SOURCES = ["standard_table1", "standard_appendix_swimmer", "standard_appendix_walker2d"]
"""`xmorph suite standard` (and appendix) summaries (benchmarks/results/<name>.json), later ones replacing a row
of the same (task, demonstrations, method)."""
TABLE1_TASKS = ("half_cheetah", "hopper")  # the tasks of the paper's Table 1, where its claims are made
EXPERTS = ("swimmer", "ant", "hopper", "half_cheetah", "walker2d")


def standard() -> tuple[str, dict]:
    """The paper's Table 1 (and the appendix's rows measured so far) beside the paper's figures; and the experts
    the demonstrations come from, with their return over 20 episodes."""
    rows: dict[tuple, dict] = {}
    for name in STANDARD_SOURCES:
        if (RESULTS / f"{name}.json").is_file():
            result = _load(name)
            for r in result["rows"]:
                rows[(r["task"], r["num_demos"], r["method"])] = {**r, "source": name, "commit": result["commit"][:7],
                                                                 "steps_per_cell": result["steps_per_cell"]}
    experts = []
    for body in EXPERTS:
        for where in ("xmorph/assets/experts", "benchmarks/experts"):  # shipped, else in training
            path = ROOT / where / body / "expert.json"
            if path.is_file():
                info = json.loads(path.read_text())
                experts.append({"body": body, "task": info["task"], "algorithm": info["algorithm"],
                                "steps": info["steps"], "train_hours": info["train_seconds"] / 3600,
                                "return": info["evaluation"]["mean_return"], "std": info["evaluation"]["std_return"],
                                "where": where})
                break
    lines = ["| expert | algorithm | env steps | training hours | return (20 episodes) | kept in |",
             "| --- | --- | --- | --- | --- | --- |"]
    lines += [f"| {e['task']} | {e['algorithm']} | {e['steps']:,} | {e['train_hours']:.1f} | {e['return']:.1f} +- "
              f"{e['std']:.1f} | `{e['where']}/` |" for e in experts]
    lines += ["", standard_markdown(list(rows.values())).rstrip("\n")]
    sources = {r["source"] for r in rows.values()}
    if sources:
        lines += ["", *_summary_line(sources)]
    return "\n".join(lines) + "\n", {"experts": experts, "rows": list(rows.values())}


# ---- the paper's ablations ------------------------------------------------------------------------------------
VAE_BC_SOURCES = ["standard_table4", "standard_table4_hopper"]
"""Table 4's suite summaries; a later one replaces an earlier one's tasks (Hopper again, from a stronger expert)."""


def vae_bc() -> tuple[str, dict]:
    """The paper's Table 4: VAE-BC at three betas against plain BC, offline, 50 demonstrations of the expert in
    training (benchmarks/experts/), from the summary of `xmorph suite benchmarks/experiments/standard_ablations.yaml
    --methods bc`; the paper's figure and each expert's return beside each row."""
    by_task = _latest_cells(VAE_BC_SOURCES, "imitator")
    if not by_task:
        return "Not measured yet.\n", {"rows": []}
    paper = read_yaml(REFERENCE_DIR / "ablations.yaml")["vae_bc"]
    groups: dict[tuple, list[dict]] = {}
    for task, (_, cells) in by_task.items():
        for cell in cells:
            groups.setdefault((task, cell["config"].get("vae_beta")), []).append(cell)
    made_by = {task: name for task, (name, _) in by_task.items()}
    lines = ["| task | beta | return (mean +- std over seeds) | % of expert | paper | paper % of BC |",
             "| --- | --- | --- | --- | --- | --- |"]
    rows = []
    for (body, beta), cells in sorted(groups.items(), key=lambda kv: (kv[0][0], -(kv[0][1] or 0.0))):
        expert = json.loads((ROOT / "benchmarks" / "experts" / body / "expert.json").read_text())["evaluation"]
        returns = [c["evaluation"]["mean_return"] for c in cells]
        theirs = paper[body][beta][0]
        row = {"task": body, "vae_beta": beta, "seeds": [c["config"]["seed"] for c in cells], "per_seed": returns,
               "mean_return": float(np.mean(returns)), "std_return": float(np.std(returns)),
               "percent_of_expert": 100 * float(np.mean(returns)) / expert["mean_return"],
               "expert_return": expert["mean_return"], "paper_return": theirs,
               "paper_percent_of_bc": 100 * theirs / paper[body][None][0]}
        rows.append(row)
        lines.append(f"| {body} | {'BC (none)' if beta is None else beta} | {row['mean_return']:.1f} +- "
                     f"{row['std_return']:.1f} ({len(cells)}) | {row['percent_of_expert']:.0f}% | {theirs:.1f} | "
                     f"{row['paper_percent_of_bc']:.0f}% |")
    lines.append("")
    for name in dict.fromkeys(made_by.values()):
        summary = _load(name)
        tasks = ", ".join(task for task, source in made_by.items() if source == name)
        lines.append(f"{tasks}: from `{summary['command']}` at {summary['commit'][:7]} "
                     f"({summary['machine']['cpu_model']}).  ")
    return "\n".join(lines) + "\n", {"rows": rows, "sources": made_by}


ABLATION_SOURCES = ["standard_table3", "standard_table3_half_cheetah20_final", "standard_table3_seed1",
                    "standard_table3_half_cheetah20_mlp_final", "standard_table3_half_cheetah20_mlp_final_seed1",
                    "standard_table3_half_cheetah50", "standard_table3_heavy_ant_final", "standard_figure4a",
                    "standard_figure4a_seed1"]
"""Summaries of `xmorph suite benchmarks/experiments/standard_ablations.yaml --groups ...`: SAIL's ablations on
HalfCheetah and the heavy ant, Table 3's groups (table3..., table3_50..., table3_heavy_ant...) and Figure 4a's
(sail, no_wasserstein, no_kl); a later summary's cell replaces an earlier one's of the same name (an init-only
cell by one trained to its budget)."""
BETAS = (0.2, 0.15, 0.1, 0.05, 0.01, 0.005, None)  # Table 3's columns; None is the plain MLP
SAIL_DEFAULTS = SAILConfig()  # what a cell's config leaves out


def _ablation_cells() -> dict[str, list[dict]]:
    """The ablation summaries' cells by the group they came from (its label: table3, sail, no_kl, ...)."""
    cells: dict[str, dict] = {}
    for name in ABLATION_SOURCES:
        if (RESULTS / f"{name}.json").is_file():
            cells.update({cell["name"]: {**cell, "source": name} for cell in _load(name)["cells"]})
    groups: dict[str, list[dict]] = {}
    for cell in cells.values():
        groups.setdefault(cell["variant"].split("-")[0], []).append(cell)
    return groups


def _summary_line(sources: set[str]) -> list[str]:
    """A line per summary: the command that made it, its commit and machine."""
    lines = []
    for name in sorted(sources):
        summary = _load(name)
        lines.append(f"From `{summary['command']}` at {summary['commit'][:7]} ({summary['machine']['cpu_model']}).  ")
    return lines


TABLE3_COLUMNS = [  # (the paper's column, our groups, init or final); the paper has no HalfCheetah final
    ("half_cheetah_50", "HalfCheetah-50 init", ("table3_50", "table3_50_mlp"), "init"),
    ("half_cheetah_20", "HalfCheetah-20 init", ("table3", "sail", "table3_mlp"), "init"),
    (None, "HalfCheetah-20 final", ("table3", "sail", "table3_mlp"), "final"),
    ("heavy_ant_init", "HeavyAnt init", ("table3_heavy_ant", "table3_heavy_ant_mlp"), "init"),
    ("heavy_ant_final", "HeavyAnt final", ("table3_heavy_ant", "table3_heavy_ant_mlp"), "final")]


def _trained(cell: dict) -> bool:
    """Whether a cell updated its policy (it ran past the value network's warm-up): else it has no final."""
    return cell["config"]["iterations"] > cell["config"].get("value_warmup", SAIL_DEFAULTS.value_warmup)


def state_predictor_beta() -> tuple[str, dict]:
    """The paper's Table 3: SAIL's init (and final) return at each beta of the state predictor's beta-VAE and with
    a plain MLP predictor, on HalfCheetah-50, HalfCheetah-20 and the heavy ant, the paper's figure beside each."""
    groups = _ablation_cells()
    paper = read_yaml(REFERENCE_DIR / "ablations.yaml")["state_predictor_beta"]
    columns, rows, steps, sources = [], [], {}, set()
    for key, label, labels, part in TABLE3_COLUMNS:
        by_beta: dict[Any, list[dict]] = {}
        for cell in (c for g in labels for c in groups.get(g, []) if part == "init" or _trained(c)):
            beta = None if cell["config"].get("predictor") == "mlp" else cell["config"].get("beta", SAIL_DEFAULTS.beta)
            by_beta.setdefault(beta, []).append(cell)
        if not by_beta:
            continue
        columns.append(label)
        for beta, cells in by_beta.items():
            values = [c["init_evaluation" if part == "init" else "evaluation"]["mean_return"] for c in cells]
            rows.append({"column": label, "beta": beta, "seeds": [c["config"]["seed"] for c in cells],
                         "per_seed": values, "mean_return": float(np.mean(values)), "std_return": float(np.std(values)),
                         "paper_return": paper[key][beta] if key else None})
            sources.update(c["source"] for c in cells)
            if part == "final":
                steps[label] = int(np.mean([c["env_steps"] for c in cells]))
    if not rows:
        return "Not measured yet.\n", {"rows": []}
    found = {(r["column"], r["beta"]): r for r in rows}

    def shown(r: dict | None) -> str:
        if r is None:
            return "-"
        ours = f"{r['mean_return']:.1f} +- {r['std_return']:.1f} ({len(r['per_seed'])})"
        return ours if r["paper_return"] is None else f"{ours} [{r['paper_return']:.1f}]"

    lines = [f"| beta | {' | '.join(columns)} |", "| --- |" + " --- |" * len(columns)]
    lines += [f"| {'MLP (none)' if beta is None else beta} | "
              f"{' | '.join(shown(found.get((c, beta))) for c in columns)} |"
              for beta in BETAS if any((c, beta) in found for c in columns)]
    lines += ["", "Mean +- std over seeds (the number of seeds), the paper's figure in brackets; "
              + "; ".join(f"{label} after {n:,} env steps" for label, n in steps.items())
              + ("." if steps else "inits only."), "", *_summary_line(sources)]
    return "\n".join(lines) + "\n", {"columns": columns, "rows": rows, "final_env_steps": steps}


FIGURE4A = {"sail": "SAIL", "no_wasserstein": "without the Wasserstein reward", "no_kl": "without the KL term"}


def ablation_curves() -> tuple[str, dict]:
    """The paper's Figure 4a on HalfCheetah-20: the learning curves of SAIL and of SAIL without each of its two
    alignment terms (data; the plot is `ablation_curves.png`)."""
    groups = _ablation_cells()
    found = [g for g in FIGURE4A if groups.get(g)]
    if not found:
        return "Not measured yet.\n", {"curves": []}
    lines = ["| variant | final return (mean +- std over seeds) | best on the learning curve | env steps |",
             "| --- | --- | --- | --- |"]
    curves = []
    for g in found:
        cells = sorted(groups[g], key=lambda c: c["config"]["seed"])
        per_iteration = cells[0]["config"]["steps_per_iteration"]
        final = [c["evaluation"]["mean_return"] for c in cells]
        curves.append({"variant": g, "label": FIGURE4A[g], "seeds": [c["config"]["seed"] for c in cells],
                       "curves": [[[int(i) * per_iteration, float(r)] for i, r in c["learning_curve"]] for c in cells],
                       "final_per_seed": final})
        best = max(r for c in curves[-1]["curves"] for _, r in c)
        lines.append(f"| {FIGURE4A[g]} | {np.mean(final):.1f} +- {np.std(final):.1f} ({len(cells)}) | {best:.1f} | "
                     f"{cells[0]['env_steps']:,} |")
    lines += ["", *_summary_line({c["source"] for g in found for c in groups[g]})]
    return "\n".join(lines) + "\n", {"curves": curves}


def plot_ablation_curves(data: dict, path: Path) -> None:
    """Figure 4a as a PNG: return against env steps, a line per variant (the mean over seeds)."""
    import matplotlib
    matplotlib.use("Agg")
    from matplotlib import pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4))
    for curve in data["curves"]:
        steps = [s for s, _ in curve["curves"][0]]
        mean = np.mean([[r for _, r in c] for c in curve["curves"]], axis=0)
        ax.plot(steps, mean, label=curve["label"])
    ax.set(xlabel="env steps", ylabel="return (mean over evaluation episodes)",
           title="HalfCheetah-20: SAIL and its ablations")
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=100, metadata={"Software": None})
    plt.close(fig)


def paper_claims() -> tuple[str, dict]:
    """The paper's claims on its standard benchmark, each checked against the measured tables: SAIL's final
    policy above BC at 10 demonstrations, SAIL's final at or above its init, VAE-BC below BC, the beta-VAE state
    predictor above the plain MLP ("in all settings", at its best beta), and each ablation that removes a part of
    SAIL below the whole."""
    claims = []

    def claim(text: str, ours: str, holds: bool) -> None:
        claims.append({"claim": text, "measured": ours, "holds": bool(holds)})

    rows = {(r["task"], r["num_demos"], r["method"]): r["mean_return"] for r in standard()[1]["rows"]}
    for task in sorted({t for t, _, _ in rows}):
        if task in TABLE1_TASKS and (task, 10, "sail") in rows and (task, 10, "bc") in rows:
            sail, bc = rows[(task, 10, "sail")], rows[(task, 10, "bc")]
            claim(f"{task}-10: SAIL final above BC", f"{sail:.1f} against {bc:.1f}", sail > bc)
        for count in sorted({c for t, c, m in rows if t == task and m == "sail_init"}):
            final, init = rows[(task, count, "sail")], rows[(task, count, "sail_init")]
            claim(f"{task}-{count}: SAIL final at or above its init", f"{final:.1f} against {init:.1f}", final >= init)
    vae = vae_bc()[1]["rows"]
    for task in sorted({r["task"] for r in vae}):
        bc = next(r["mean_return"] for r in vae if r["task"] == task and r["vae_beta"] is None)
        for r in (r for r in vae if r["task"] == task and r["vae_beta"] is not None):
            claim(f"{task}-50: VAE-BC (beta {r['vae_beta']}) below BC", f"{r['mean_return']:.1f} against {bc:.1f}",
                  r["mean_return"] < bc)
    table3 = state_predictor_beta()[1]["rows"]
    for column in dict.fromkeys(r["column"] for r in table3):
        here = {r["beta"]: r["mean_return"] for r in table3 if r["column"] == column}
        vae = max((b for b in here if b is not None), key=here.get, default=None)
        if vae is not None and None in here:
            claim(f"Table 3, {column}: the best beta-VAE (beta {vae}) above the plain MLP",
                  f"{here[vae]:.1f} against {here[None]:.1f}", here[vae] > here[None])
    for column in dict.fromkeys(r["column"] for r in table3 if r["column"].endswith(" final")):
        task = column.removesuffix(" final")  # each final against the init of its own seeds
        init = {(r["beta"], seed): value for r in table3 if r["column"] == f"{task} init"
                for seed, value in zip(r["seeds"], r["per_seed"])}
        pairs = [(r["mean_return"], np.mean([init[(r["beta"], seed)] for seed in r["seeds"]])) for r in table3
                 if r["column"] == column and all((r["beta"], seed) in init for seed in r["seeds"])]
        if len(pairs) > 1:
            above = sum(final >= start for final, start in pairs)
            claim(f"Table 3, {task}: SAIL final at or above its init, at each beta and with the MLP",
                  f"{above} of {len(pairs)} settings", above == len(pairs))
    curves = {c["variant"]: float(np.mean(c["final_per_seed"])) for c in ablation_curves()[1]["curves"]}
    for part in ("no_wasserstein", "no_kl"):
        if part in curves and "sail" in curves:
            claim(f"half_cheetah-20: SAIL {FIGURE4A[part]} below SAIL", f"{curves[part]:.1f} against "
                  f"{curves['sail']:.1f}", curves[part] < curves["sail"])
    if not claims:
        return "Not measured yet.\n", {"claims": []}
    lines = ["| the paper's claim | measured (mean over seeds) | holds here |", "| --- | --- | --- |"]
    lines += [f"| {c['claim']} | {c['measured']} | {'yes' if c['holds'] else 'no'} |" for c in claims]
    return "\n".join(lines) + "\n", {"claims": claims}


# ---- torch threads ----------------------------------------------------------------------------------------------
def threads() -> tuple[str, dict]:
    """Seconds per SAIL iteration of the main job at 1 and 2 torch threads, alone and beside a busy process."""
    result = _load("threads")
    rows = []
    for condition, label in (("alone", "alone"), ("beside_a_busy_process", "beside a process spinning on one core")):
        one, two = (result[condition][k]["seconds_per_iteration"] for k in ("1_thread", "2_threads"))
        rows.append({"condition": condition, "one_thread": one, "two_threads": two, "ratio": two / one})
    lines = [f"| seconds per iteration ({result['iterations_timed']} iterations) | 1 thread | 2 threads | 2 / 1 |",
             "| --- | --- | --- | --- |"]
    lines += [f"| {label} | {r['one_thread']:.2f} | {r['two_threads']:.2f} | {r['ratio']:.2f} |"
              for r, label in zip(rows, ("alone", "beside a process spinning on one core"))]
    return "\n".join(lines) + "\n", {"source": "threads", "commit": result["commit"][:7], "rows": rows}


# ---- the README's one line per headline -------------------------------------------------------------------------
def headline() -> tuple[str, dict]:
    """One line per headline result, from the other tables' data."""
    maze = {r["method"]: r for r in antmaze()[1]["rows"]}
    sail, init = maze["SAIL point -> ant (final)"], maze["(b) controller following f's subgoals, no RL (SAIL's init)"]
    dense = maze["(c) plain PPO on the dense reward"]
    rows = mismatch_rows(MISMATCH_SOURCES)
    checks = {c["imitator"]: c for c in mismatch_targets(rows)}

    def percents(kind: str) -> str:
        bodies = [f"{k}_{kind}" for k in ("disabled", "heavy", "light")]
        ours = " / ".join(f"{checks[b]['sail_percent_of_expert']:.0f}" for b in bodies)
        paper = " / ".join(f"{checks[b]['paper_sail_percent_of_expert']:.0f}" for b in bodies)
        return f"disabled / heavy / light {kind} {ours}% ({paper}%)"

    beats = sum(c["beats_all_baselines"] for c in checks.values())
    lines = ["| experiment | result | details |", "| --- | --- | --- |",
             f"| point -> ant, U-maze, SAIL {sail['train_env_steps'] / 1e6:.0f}M steps, success over 100 episodes "
             f"per seed (paper: 0.8) | {_spread(sail['success_per_seed'])} over {len(sail['seeds'])} seeds; SAIL's "
             f"init {init['success_mean']:.2f}; PPO on the dense reward {dense['success_mean']:.2f} | "
             "[antmaze](docs/experiments/antmaze.md) |",
             f"| dynamics mismatch, SAIL at 300k steps, % of the expert's return (paper's % in brackets) | "
             f"{percents('ant')}; {percents('swimmer')}; above BC, GAIL and AIRL on {beats} of {len(checks)} bodies "
             "| [mismatch](docs/experiments/mismatch.md) |",
             _mazes_line(mazes()[1]["rows"]), _variants_line(variants()[1]["rows"]), _rover_line(rover()[1]),
             _speed_line(), _standard_line(standard()[1])]
    return "\n".join(lines) + "\n", {"antmaze_sail": sail, "mismatch_targets": list(checks.values())}


def _mazes_line(rows: list[dict]) -> str:
    details = "[every maze](docs/experiments/antmaze.md#every-maze)"
    if not rows:
        return f"| point -> ant in every maze, the default command | not measured yet | {details} |"
    shown = "; ".join(f"{r['maze']} {_spread(r['success_per_seed'])}" for r in rows)
    return (f"| point -> ant in every built-in maze, the default command (SAIL's 100 iterations), success over 100 "
            f"episodes per seed | {shown} | {details} |")


def _variants_line(rows: list[dict]) -> str:
    details = "[new bodies](docs/experiments/antmaze.md#new-bodies)"
    if not rows:
        return f"| a variant of the ant with no controller, end to end | not measured yet | {details} |"
    bodies: dict[str, list[dict]] = {}
    for r in sorted((r for r in rows if r["default_command"]), key=lambda r: r["seed"]):
        bodies.setdefault(r["imitator"], []).append(r)

    def body_text(name: str, runs: list[dict]) -> str:
        minutes = sorted(round(r["training_minutes"]) for r in runs)
        spread = f"{minutes[0]}" if minutes[0] == minutes[-1] else f"{minutes[0]}-{minutes[-1]}"
        return f"{name} {_spread([r['final_success'] for r in runs])} in {spread} min"

    shown = "; ".join(body_text(name, runs) for name, runs in bodies.items())
    seeds = max((len(runs) for runs in bodies.values()), default=0)
    return (f"| a variant of the ant with no controller of its own, U-maze, end to end (controller adapted, then "
            f"SAIL's 100 iterations), success over 100 episodes{' per seed' if seeds > 1 else ''} | {shown} | "
            f"{details} |")


def _rover_line(data: dict) -> str:
    details = "[a robot of another kind](docs/experiments/antmaze.md#a-robot-of-another-kind-the-rover)"
    if not data.get("rows"):
        return f"| point -> rover (its own MJCF and controller) | not measured yet | {details} |"
    shown = "; ".join(f"{r['maze']} {r['mean']:.2f} (init {r['init_mean']:.2f})" for r in data["rows"])
    seeds = max(len(r["per_seed"]) for r in data["rows"])
    minutes = data["controller"]["train_seconds"] / 60
    return (f"| point -> rover, a wheeled robot with its own MJCF and a controller trained from scratch "
            f"({minutes:.0f} min), the default command, success over 100 episodes per seed, {seeds} "
            f"seed{'s' if seeds > 1 else ''} | {shown} | {details} |")


def _collection_and_controller(collect_file: str, controller_file: str) -> str:
    """One host's collection in two envs against its bare env, and its controller's speed-up."""
    shown = ""
    if (RESULTS / f"{collect_file}.json").is_file():
        rates = _load(collect_file)["median"]
        physics = rates["physics_steps_per_second_2_threads"] / rates["bare_steps_per_second"]
        shown += (f"; collection in two envs {rates['collect_fraction_of_bare_2_envs']:.2f}x the bare env's "
                  f"steps/s (the physics alone in two threads: {physics:.2f}x)")
    if (RESULTS / f"{controller_file}.json").is_file():
        controller = _load(controller_file)
        shown += (f"; the ant's controller trains at {controller['speedup']['env_steps_per_second']:.2f}x the env "
                  f"steps/s of {controller['against']}")
        if "repeats" in controller:  # trained in several pairs: the median, and the pairs' range
            each = [p["speedup"]["env_steps_per_second"] for p in controller["repeats"]]
            shown += f", the median of {len(each)} pairs ({min(each):.2f}-{max(each):.2f}x)"
        if "physics_ceiling" in controller:
            shown += f" ({controller['physics_ceiling']['speedup']:.2f}x with its collection at the physics' rate)"
    return shown


def _speed_line() -> str:
    details = "[antmaze](docs/experiments/antmaze.md)"
    if not (RESULTS / "antmaze_default_train.json").is_file():
        return f"| the default main job's training time | not measured yet | {details} |"
    run = _load("antmaze_default_train")
    before = run.get("against_run", {})
    shown = f"{run['train_wall_seconds']:.0f} s, {run['evaluation']['successes']}/100 episodes"
    if before:
        shown += (f" (at {run['against']}: {before['train_wall_seconds']:.0f} s, "
                  f"{before['evaluation']['successes']}/100; {run['speedup']['train']:.1f}x)")
    if (RESULTS / "antmaze_default_train_physics_ceiling.json").is_file():
        floor = _load("antmaze_default_train_physics_ceiling")
        shown += (f"; {floor['train_wall_seconds']:.0f} s in another invocation, "
                  f"{floor['physics_ceiling']['train_seconds']:.0f} s with its collection at the physics' own rate")
    shown += _collection_and_controller("collect_rate_physics_ceiling", "controller_rate")
    if (RESULTS / "antmaze_default_train_other_host.json").is_file():  # hosts of one kind differ by 2x or more
        other = _load("antmaze_default_train_other_host")
        faster = other["bare_env_steps_per_second"] / run["bare_env_steps_per_second"]
        other_before = other["against_run"]
        shown += (f". On a host whose bare env steps {faster:.1f}x as fast: {other['train_wall_seconds']:.0f} s, "
                  f"{other['evaluation']['successes']}/100 (at {other['against']}: "
                  f"{other_before['train_wall_seconds']:.0f} s; {other['speedup']['train']:.1f}x)"
                  + _collection_and_controller("collect_rate_other_host", "controller_rate_other_host"))
    return (f"| the default main job (point -> ant, U-maze), training time on 2 CPU cores; collection and the "
            f"controller's training, speed-ups | {shown} | {details} |")


def _standard_line(data: dict) -> str:
    details = "[standard](docs/experiments/standard.md)"
    table1 = [r for r in data["rows"] if r["task"] in TABLE1_TASKS]  # the appendix's rows: on its page
    rows = {(r["task"], r["num_demos"], r["method"]): r for r in table1}
    finals = [key for key in rows if key[2] == "sail"]
    if not finals:
        return f"| the paper's standard imitation benchmark (Table 1) | not measured yet | {details} |"

    def percent(task: str, count: int, method: str) -> str:
        row = rows.get((task, count, method))
        return "-" if row is None else f"{round(row['percent_of_expert'])}%"  # an int: no "-0%"

    shown = "; ".join(f"{task}-{count} {percent(task, count, 'sail')} / {percent(task, count, 'sail_init')} / "
                      f"{percent(task, count, 'bc')} (paper "
                      f"{percent_text(rows[(task, count, 'sail')]['paper_percent_of_expert'])})"
                      for task, count, _ in sorted(finals))
    steps = {r["steps_per_cell"] for r in table1 if isinstance(r.get("steps_per_cell"), int)}
    budget = f" at {min(steps):,} env steps per cell" if steps else ""
    return (f"| the standard imitation benchmark (Table 1){budget}: SAIL final / its init / BC, % of the expert's "
            f"return (paper's SAIL final) | {shown} | {details} |")


TABLES: dict[str, Callable[[], tuple[str, dict]]] = {
    "antmaze": antmaze, "mazes": mazes, "mismatch": mismatch, "refactor": refactor, "variants": variants, "rover": rover,
    "standard": standard, "vae_bc": vae_bc, "state_predictor_beta": state_predictor_beta,
    "ablation_curves": ablation_curves, "paper_claims": paper_claims,
    "threads": threads, "headline": headline}


def render() -> dict[Path, str]:
    """Every file the generator writes, with its text."""
    made = {name: build() for name, build in TABLES.items()}
    files = {}
    for name, (markdown, data) in made.items():
        files[OUT / f"{name}.md"] = markdown
        files[OUT / f"{name}.json"] = json.dumps(data, indent=2) + "\n"
    for page in PAGES:
        text = page.read_text()
        unknown = [m.group(2) for m in EMBEDDED.finditer(text) if m.group(2) not in made]
        if unknown:
            raise SystemExit(f"{page}: no table named {unknown[0]!r} (tables: {', '.join(made)})")
        new = EMBEDDED.sub(lambda m: m.group(1) + made[m.group(2)][0] + m.group(4), text)
        if new != text:
            files[page] = new
    return files


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--check", action="store_true", help="write nothing; exit 1 if anything is stale")
    args = parser.parse_args()
    files = render()
    stale = [p for p, text in files.items() if not p.is_file() or p.read_text() != text]
    if args.check:
        for path in stale:
            print(f"stale: {path.relative_to(ROOT)}", file=sys.stderr)
        return 1 if stale else 0
    OUT.mkdir(parents=True, exist_ok=True)
    for path in stale:
        path.write_text(files[path])
        print(f"wrote {path.relative_to(ROOT)}")
    curves = json.loads(files[OUT / "ablation_curves.json"])
    if curves["curves"]:  # the figure is drawn from the checked JSON beside it, so it is not checked itself
        plot_ablation_curves(curves, OUT / "ablation_curves.png")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
