"""The point -> ant comparison table from the committed result files (no training; run after the benchmarks):

    python -m benchmarks.antmaze_table

Reads benchmarks/results/antmaze_sail_s*.json, antmaze_baseline_*.json and sail_point_umaze_*_s0.json (and
the variants' antmaze_sail_VARIANT_s*.json, a row each with the `--set` they ran with) and
writes benchmarks/results/antmaze.md and antmaze.json: success over 100 evaluation episodes per seed, the mean
and standard deviation over seeds, and the environment steps each row used.
"""

from __future__ import annotations

import json
import re

import numpy as np

from benchmarks.common import RESULTS


def _load(pattern: str) -> list[dict]:
    return [json.loads(p.read_text()) for p in sorted(RESULTS.glob(pattern))]


def _row(name: str, runs: list[dict], success_of, steps_of, note: str = "") -> dict | None:
    if not runs:
        return None
    rates = [success_of(r) for r in runs]
    return {"method": name, "seeds": [r.get("seed", r.get("config", {}).get("seed")) for r in runs],
            "success_per_seed": rates, "success_mean": float(np.mean(rates)),
            "success_std": float(np.std(rates)), "train_env_steps": steps_of(runs[0]), "note": note,
            "commits": sorted({r["commit"][:7] for r in runs})}


def _variant_rows() -> list[dict]:
    """A row per `benchmarks.antmaze_sail --set ... --name VARIANT`, noting the settings it changed."""
    variants: dict[str, list[dict]] = {}
    for path in sorted(RESULTS.glob("antmaze_sail_*_s*.json")):
        match = re.fullmatch(r"antmaze_sail_(.+)_s\d+\.json", path.name)
        if match:
            variants.setdefault(match.group(1), []).append(json.loads(path.read_text()))
    rows = []
    for name, runs in variants.items():
        settings = " ".join(re.findall(r"--set (\S+)", runs[0]["command"]))
        init = np.mean([r["init"]["success_rate"] for r in runs])
        config = runs[0]["config"]  # the run's resolved config: the subgoal settings of its time
        rows.append(_row(f"SAIL variant {name} (final; init {init:.2f})", runs,
                         lambda r: r["final"]["success_rate"], lambda r: r["sail_env_steps"],
                         f"`--set {settings}` with subgoals aimed through at {config['min_subgoal_cells']} cells "
                         f"and a final approach of {config.get('final_approach_cells', 0.0)}, f a "
                         f"{config.get('predictor', 'vae').upper()}, demo noise {config.get('demo_noise', 0.1)}; flips "
                         f"{np.mean([r['final']['flip_rate'] for r in runs]):.2f}, goal cell "
                         f"{np.mean([r['final']['goal_cell_rate'] for r in runs]):.2f}"))
    return rows


def main() -> None:
    sail = _load("antmaze_sail_s*.json")
    controller_steps = sail[0]["controller_env_steps"] if sail else None
    rows = [
        _row("SAIL point -> ant (final)", sail, lambda r: r["final"]["success_rate"], lambda r: r["sail_env_steps"],
             f"plus {controller_steps:,} controller pre-training steps (once per body) and 20,000 exploration steps"),
        _row("(b) controller following f's subgoals, no RL (SAIL's init)", sail,
             lambda r: r["init"]["success_rate"], lambda r: 0, "the SubgoalPolicy before SAIL's iterations"),
        _row("(b) same, evaluated by the baseline script", _load("antmaze_baseline_subgoals_s*.json"),
             lambda r: r["evaluation"]["success_rate"], lambda r: 0),
        _row("(a) controller straight at the goal", _load("antmaze_baseline_straight.json"),
             lambda r: r["evaluation"]["success_rate"], lambda r: 0, "deterministic: one evaluation"),
        _row("(c) plain PPO on the dense reward", _load("antmaze_baseline_dense_ppo_s*.json"),
             lambda r: r["evaluation"]["success_rate"], lambda r: r["ant_env_steps_trained"]),
        _row("point -> point SAIL, weak prior", _load("sail_point_umaze_weak_s0.json"),
             lambda r: r["final"]["success_rate"], lambda r: r.get("env_steps", r.get("sail_env_steps")),
             "point steps, not ant steps"),
        _row("point -> point SAIL, default", _load("sail_point_umaze_default_s0.json"),
             lambda r: r["final"]["success_rate"], lambda r: r.get("env_steps", r.get("sail_env_steps")),
             "point steps, not ant steps"),
    ]
    rows += _variant_rows()
    rows = [r for r in rows if r is not None]
    lines = ["| method | success (100 episodes per seed) | seeds | train env steps | note |",
             "| --- | --- | --- | --- | --- |"]
    for r in rows:
        per_seed = ", ".join(f"{x:.2f}" for x in r["success_per_seed"])
        spread = f"{r['success_mean']:.2f} +- {r['success_std']:.2f}" if len(r["success_per_seed"]) > 1 \
            else f"{r['success_mean']:.2f}"
        lines.append(f"| {r['method']} | {spread} ({per_seed}) | {len(r['success_per_seed'])} | "
                     f"{r['train_env_steps']:,} | {r['note']} |")
    (RESULTS / "antmaze.md").write_text("\n".join(lines) + "\n")
    (RESULTS / "antmaze.json").write_text(json.dumps({"rows": rows}, indent=2) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
