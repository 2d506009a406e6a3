"""Sweeps of training runs ("cells") as Ray tasks: the dynamics-mismatch suite, and any user sweep.

A cell is one (method, config) pair with its own run folder under the suite folder. A cell whose folder holds
`result.json` is done and is not run again; a cell with a half-finished run resumes it; so a killed suite
started again finishes only what is missing, and one started again with a larger budget extends its cells'
runs (a cell asked for with any other setting changed is refused, not answered with the old result). Cells run
as Ray tasks, one CPU each: a local Ray instance by default, or the cluster at `address` (``ray start --head``
on one machine, ``--address`` on the others), with no scheduling of our own. Each cell evaluates its final
policy over `eval_episodes` episodes and records the mean and spread of the return (the standard tasks) or the
success rate (mazes).

The mismatch suite (the paper's appendix, Tables 4-5): every imitator in `MISMATCH` against the expert of its
standard body, with SAIL, BC, GAIL, BC-initialised GAIL and AIRL on the same demonstrations (recorded once per
expert from the shipped `<body>/expert.zip`, see `xmorph expert train`). A user's body built on a standard one
(`base: ant` in its YAML, any depth) joins the suite the same way, against the expert of the body at the root of
its bases (`expert_body`).
"""

from __future__ import annotations

import datetime
import itertools
import json
import os
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch
import yaml

from xmorph.assets import EXPERTS_DIR, REFERENCE_DIR
from xmorph.demos import collect_demonstrations, save_minari
from xmorph.errors import XmorphError
from xmorph.experts.trained import load_expert_policy
from xmorph.maze import PATH_ENV_VAR as MAZE_PATH, REGISTRY as MAZES
from xmorph.methods import check_fields, config_fields, for_method, method_class
from xmorph.morphology import PATH_ENV_VAR as MORPHOLOGY_PATH, REGISTRY as MORPHOLOGIES, get_morphology
from xmorph.registration import make_task_env
from xmorph.registry import read_yaml
from xmorph.rl.ppo import PPOConfig
from xmorph.runs import atomic_write_text
from xmorph.tasks import make_task

_REFERENCE = read_yaml(REFERENCE_DIR / "mismatch.yaml")["bodies"]
MISMATCH = {body: row["expert"] for body, row in _REFERENCE.items()}
"""The paper's mismatch bodies and the standard body whose expert teaches each."""
PAPER = {body: (row["sail"], row["expert_return"]) for body, row in _REFERENCE.items()}
"""The paper's SAIL return and expert return for each (appendix, Tables 4-5)."""
MISMATCH_METHODS = ("sail", "bc", "gail", "bc_gail", "airl")


def expert_body(imitator: str) -> str:
    """The standard body whose expert teaches `imitator`: the paper's pairing for its six bodies, else the root
    of the imitator's `base` chain (a registered morphology built on ant, swimmer, ...)."""
    if imitator in MISMATCH:
        return MISMATCH[imitator]
    body = get_morphology(imitator)
    while body.base:
        body = get_morphology(body.base)
    if body.name == imitator:
        raise XmorphError(f"{imitator!r} has no base body whose expert could teach it: a mismatch body is built on "
                          f"a standard one (`base: ant` in its YAML); the paper's are {', '.join(MISMATCH)}")
    return body.name


@dataclass
class Cell:
    name: str
    """Its run folder under the suite folder."""
    method: str
    """A name of `xmorph.methods.METHODS`."""
    config: dict[str, Any] = field(default_factory=dict)
    """Fields of the method's config."""
    eval_episodes: int = 20


def run_cell(cell: Cell, root: str | Path) -> dict[str, Any]:
    """Train and evaluate one cell into root/<name>/ (or return its result.json if it is done)."""
    torch.set_num_threads(1)  # one CPU per cell: torch's spinning threads would fight the other cells
    run_dir = Path(root) / cell.name
    done = run_dir / "result.json"
    _reconcile(cell, run_dir)
    if done.is_file():
        return json.loads(done.read_text())
    model = _model(cell)
    model.learn(run_dir=run_dir, resume=(run_dir / "config.yaml").is_file(), progress=False)
    cfg = model.config
    task = make_task(cfg.imitator, cfg.maze)
    try:
        evaluation = task.evaluate(model.actor(), cell.eval_episodes)
    finally:
        task.close()
    result = {"name": cell.name, "method": cell.method, "config": cell.config, "evaluation": evaluation}
    run_dir.mkdir(parents=True, exist_ok=True)
    atomic_write_text(done, json.dumps(result, indent=2) + "\n")
    return result


def _model(cell: Cell):
    """The cell's model, its config from the cell's fields (one torch thread)."""
    values = dict(cell.config)
    if "torch_threads" in config_fields(cell.method):
        values["torch_threads"] = 1
    return method_class(cell.method)(values)


def _reconcile(cell: Cell, run_dir: Path) -> None:
    """Check a cell folder left by an earlier suite against the cell asked for now.

    A cell folder holds one training run: a different setting (another `--set`, other demonstrations, a default
    that a newer xmorph changed) must not be answered with the old result, so any field of the cell's resolved
    config that differs from the folder's is an error.

    A larger budget (more iterations) extends the run: its config is rewritten, the old result dropped and the
    training resumes from its last checkpoint, which gives what a run of the larger budget from scratch gives
    (each iteration draws its randomness from the seed and its index alone). A smaller one is refused."""
    done = run_dir / "result.json"
    if not (run_dir / "config.yaml").is_file():
        return
    saved = yaml.safe_load((run_dir / "config.yaml").read_text())
    wanted = _model(cell).config_record()
    differ = []
    # every setting the folder recorded, so that a default changed by a newer xmorph is caught too; a field the
    # folder lacks (added since) is not compared; what a run resolves from its data is not compared either
    skip = {"iterations", "torch_threads"} | ({"lookahead"} if wanted.get("subgoal_cells") else set())
    if wanted.get("controller") == "auto":
        skip.add("controller")
    for key, value in wanted.items():
        if key in skip or key not in saved:
            continue
        if key == "ppo":  # a PPO field the folder lacks (added since) ran at its default, as old versions did
            ran = {**asdict(PPOConfig()), **saved["ppo"]}
            differ += [f"ppo.{k}" for k in value if k in ran and value[k] != ran[k]]
        elif key == "demos" and value and saved[key]:
            if os.path.realpath(value) != os.path.realpath(saved[key]):
                differ.append(key)
        elif value != saved[key]:
            differ.append(key)
    if differ:
        shown = ", ".join(f"{k} (folder: {_lookup(saved, k)!r}, asked: {_lookup(wanted, k)!r})" for k in differ)
        raise XmorphError(f"cell {cell.name} in {run_dir.parent} was run with other settings: {shown}; use another "
                          "suite folder, or delete the cell's folder to run it again")
    if "iterations" not in wanted or "iterations" not in saved:
        return
    before, after = int(saved["iterations"]), int(wanted["iterations"])
    if after < before:
        raise XmorphError(f"cell {cell.name} in {run_dir.parent} was trained for {before} iterations, more than the "
                          f"{after} asked for: use another suite folder for a smaller budget")
    if after > before and saved.get("ppo", {}).get("lr_schedule", "constant") != "constant":
        raise XmorphError(f"cell {cell.name} in {run_dir.parent} anneals its learning rate over {before} iterations: "
                          "a larger budget is another run; use another suite folder")
    if after > before:
        atomic_write_text(run_dir / "config.yaml", yaml.safe_dump({**saved, "iterations": after}, sort_keys=False))
        done.unlink(missing_ok=True)


def _lookup(config: dict[str, Any], dotted: str) -> Any:
    head, _, rest = dotted.partition(".")
    return _lookup(config.get(head, {}), rest) if rest else config.get(head)


def _user_spec_paths() -> dict[str, str]:
    """The morphology and maze folders this process loaded (`--morphology-dir`, `--maze-dir`, the environment
    variables), as the environment variables a Ray worker reads them from, so the cells see the same bodies and
    mazes. On a cluster the folders must exist at the same paths on every node. Bodies registered by a Python
    call live in this process only; put them in a YAML folder to run them as cells."""

    paths = {}
    for registry, var in ((MORPHOLOGIES, MORPHOLOGY_PATH), (MAZES, MAZE_PATH)):
        registry.ensure_loaded()
        if folders := registry.user_dirs():
            paths[var] = os.pathsep.join(str(d) for d in folders)
    return paths


def _refuse_bodies_workers_cannot_see(cells: list[Cell]) -> None:
    """A body registered by a Python call lives in this process only: a cell on a Ray worker would not find it."""

    MORPHOLOGIES.ensure_loaded()
    for cell in cells:
        for key in ("expert", "imitator"):
            body = MORPHOLOGIES.specs.get(cell.config.get(key))
            if body is not None and body.source.startswith("<"):
                raise XmorphError(f"{body.name!r} was registered by a Python call, which the suite's Ray workers do "
                                  "not see: put its YAML in a folder and pass --morphology-dir (or "
                                  "$XMORPH_MORPHOLOGY_PATH)")


def run_cells(cells: list[Cell], root: str | Path, address: str | None = None,
              num_cpus: int | None = None) -> list[dict[str, Any]]:
    """Every cell as a Ray task (one CPU each) on a local Ray instance or the cluster at `address`."""
    import ray

    _refuse_bodies_workers_cannot_see(cells)
    Path(root).mkdir(parents=True, exist_ok=True)
    for cell in cells:  # a changed setting is refused before anything runs (each task checks again)
        _reconcile(cell, Path(root) / cell.name)
    started = not ray.is_initialized()
    # Ray runs task workers at niceness 15 unless told otherwise: here the cells are the job, not background
    # work, and anything else on the machine would take their CPU (a cluster's nodes read it at `ray start`).
    os.environ.setdefault("RAY_worker_niceness", "0")
    if started:
        runtime_env = {"env_vars": _user_spec_paths()}
        if address:
            ray.init(address=address, log_to_driver=False, runtime_env=runtime_env)
        else:
            ray.init(num_cpus=num_cpus or os.cpu_count(), include_dashboard=False, log_to_driver=False,
                     runtime_env=runtime_env)
    try:
        task = ray.remote(num_cpus=1)(run_cell)
        futures = {task.remote(cell, str(Path(root).resolve())): cell for cell in cells}
        results, failed = {}, {}
        pending = list(futures)
        began = time.monotonic()
        print(f"{len(cells)} cells on {int(ray.available_resources().get('CPU', 0))} CPUs", flush=True)
        while pending:  # as cells finish, so that one failing cell does not stop the others
            ready, pending = ray.wait(pending, num_returns=1)
            cell = futures[ready[0]]
            try:
                results[cell.name] = ray.get(ready[0])
                status = f"done: {cell.name}"
            except Exception as exc:  # a Ray task error wraps the cell's own
                failed[cell.name] = getattr(exc, "cause", None) or exc
                status = f"failed: {cell.name}: {failed[cell.name]}"
            print(f"{_progress(len(results) + len(failed), len(cells), time.monotonic() - began)} {status}",
                  flush=True)
        if failed:
            raise XmorphError(f"{len(failed)} of {len(cells)} cells failed ({', '.join(sorted(failed))}); the "
                              f"others finished and are kept: fix the cause and run again to resume. First: "
                              f"{next(iter(failed.values()))}")
        return [results[cell.name] for cell in cells]
    finally:
        if started:
            ray.shutdown()


def _progress(done: int, total: int, elapsed: float) -> str:
    """``[3/12 cells, 0:04:10 elapsed, ETA 0:12:30]``: the ETA assumes the cells left take as long as those done."""
    clock = lambda seconds: str(datetime.timedelta(seconds=int(seconds)))  # noqa: E731
    eta = f", ETA {clock(elapsed / done * (total - done))}" if done < total else ""
    return f"[{done}/{total} cells, {clock(elapsed)} elapsed{eta}]"


# ---- the dynamics-mismatch suite -------------------------------------------------------------------------------
def mismatch_cells(demos: dict[str, str], imitators: list[str], methods: list[str], seeds: list[int],
                   steps: int, steps_per_iteration: int = 2048, eval_episodes: int = 20,
                   overrides: dict[str, Any] | None = None) -> list[Cell]:
    """Cells for every (imitator, method, seed); `demos[expert]` is the expert's Minari dataset; `overrides`
    are config fields set in every cell whose method has them (a field no method has is an error)."""
    overrides = overrides or {}
    check_fields(overrides, methods)
    iterations = max(1, steps // steps_per_iteration)
    cells = []
    for imitator, method, seed in itertools.product(imitators, methods, seeds):
        expert = expert_body(imitator)
        base = {"expert": expert, "imitator": imitator, "maze": None, "demos": demos[expert], "seed": seed,
                "iterations": iterations, "steps_per_iteration": steps_per_iteration, **overrides}
        cells.append(Cell(f"{imitator}-{method}-s{seed}", method, for_method(method, base), eval_episodes))
    return cells


def mismatch_table(results: list[dict[str, Any]], expert_returns: dict[str, float],
                   expert_as_is: dict[str, float] | None = None) -> tuple[str, dict]:
    """Markdown and JSON: mean +- std over seeds of each cell's mean return, percent of the expert, the paper's;
    with `expert_as_is` (imitator -> return), also the expert's own policy run on the imitator's body unchanged:
    what a user gets without imitation learning."""
    groups: dict[tuple[str, str], list[dict[str, float]]] = {}
    for r in results:
        key = (r["config"]["imitator"], r["method"])
        groups.setdefault(key, []).append(r["evaluation"])
    rows = []
    for (imitator, method), evaluations in sorted(groups.items()):
        returns = [e["mean_return"] for e in evaluations]
        expert = expert_returns[expert_body(imitator)]
        paper_sail, paper_expert = PAPER.get(imitator, (None, None))
        rows.append({"imitator": imitator, "method": method, "seeds": len(returns),
                     "mean_return": float(np.mean(returns)), "std_return": float(np.std(returns)),
                     # an ant that falls ends its episode early: its return says less than its length does
                     "mean_episode_length": float(np.mean([e["mean_length"] for e in evaluations])),
                     # how its episodes failed: ended early by the task (an ant's torso out of range), flipped
                     "ended_early_percent": _mean_percent(evaluations, "terminated_rate"),
                     "flipped_percent": _mean_percent(evaluations, "flip_rate"),
                     "expert_return": expert, "percent_of_expert": 100.0 * float(np.mean(returns)) / expert,
                     "paper_sail_percent_of_expert": 100.0 * paper_sail / paper_expert if paper_sail else None,
                     **({"expert_as_is_return": expert_as_is[imitator]} if expert_as_is else {})})
    as_is = bool(expert_as_is)
    lines = ["| imitator | method | return (mean +- std over seeds) | episode length | ended early / flipped "
             "| % of expert | paper SAIL % |" + (" expert as is |" if as_is else ""),
             "| --- | --- | --- | --- | --- | --- | --- |" + (" --- |" if as_is else "")]
    for r in rows:
        lines.append(f"| {r['imitator']} | {r['method']} | {r['mean_return']:.1f} +- {r['std_return']:.1f} "
                     f"({r['seeds']}) | {r['mean_episode_length']:.0f} | {percent_text(r['ended_early_percent'])} / "
                     f"{percent_text(r['flipped_percent'])} | {r['percent_of_expert']:.0f}% | "
                     f"{percent_text(r['paper_sail_percent_of_expert'])} |"
                     + (f" {r['expert_as_is_return']:.1f} |" if as_is else ""))
    return "\n".join(lines) + "\n", {"rows": rows}


def percent_text(value: float | None) -> str:
    return "-" if value is None else f"{value:.0f}%"


def _mean_percent(evaluations: list[dict[str, Any]], key: str) -> float | None:
    """The mean of a per-cell evaluation field in percent; None when a cell lacks it (evaluated before it
    was recorded, or a body with no upright part)."""
    if not all(key in e for e in evaluations):
        return None
    return 100.0 * float(np.mean([e[key] for e in evaluations]))


def expert_as_is(expert_zip: str | Path, imitator: str, episodes: int, cache: Path) -> float:
    """The mean return of the expert's own policy on the imitator's body (no imitation), cached in `cache`."""
    if cache.is_file():
        return json.loads(cache.read_text())["mean_return"]

    task = make_task(imitator, None)
    try:
        evaluation = task.evaluate(load_expert_policy(expert_zip), episodes)
    finally:
        task.close()
    cache.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(cache, json.dumps(evaluation, indent=2) + "\n")
    return evaluation["mean_return"]


def run_mismatch_suite(out: str | Path, experts_dir: str | Path = EXPERTS_DIR, imitators: list[str] | None = None,
                       methods: list[str] | None = None, seeds: list[int] | None = None, steps: int = 300_000,
                       steps_per_iteration: int = 2048, num_demos: int = 20, eval_episodes: int = 20,
                       address: str | None = None, overrides: dict[str, Any] | None = None,
                       num_cpus: int | None = None) -> dict[str, Any]:
    """Record each expert's demonstrations once, run every cell on Ray, run each expert unchanged on each of its
    imitators' bodies (the 'expert as is' column), write mismatch.md and mismatch.json."""

    out = Path(out)
    imitators = imitators or list(MISMATCH)
    methods, seeds = methods or list(MISMATCH_METHODS), seeds or [0]
    demos, expert_returns = {}, {}
    for expert in sorted({expert_body(i) for i in imitators}):
        zip_path = Path(experts_dir) / expert / "expert.zip"
        if not zip_path.is_file():
            raise XmorphError(f"no {expert} expert at {zip_path}: train one with `xmorph expert train "
                              f"--morphology {expert}` (or pass --experts-dir)")
        expert_returns[expert] = json.loads((zip_path.parent / "expert.json").read_text())["evaluation"]["mean_return"]
        dataset_id = f"xmorph/{expert}-expert-v0"
        folder = out / "demos" / dataset_id
        if not (folder / "data" / "metadata.json").is_file():  # recorded once, reused by every cell and rerun
            env = make_task_env(expert)
            trajectories = collect_demonstrations(env, load_expert_policy(zip_path), num_demos, seed=0,
                                                  only_successful=False, progress=False)
            folder = save_minari(trajectories, dataset_id, env, out / "demos",
                                 description=f"{num_demos} episodes of {zip_path}")
            env.close()
        demos[expert] = str(folder)
    cells = mismatch_cells(demos, imitators, methods, seeds, steps, steps_per_iteration, eval_episodes, overrides)
    results = run_cells(cells, out / "cells", address=address, num_cpus=num_cpus)
    as_is = {i: expert_as_is(Path(experts_dir) / expert_body(i) / "expert.zip", i, eval_episodes,
                             out / "expert_as_is" / f"{i}.json") for i in imitators}
    markdown, table = mismatch_table(results, expert_returns, as_is)
    table.update(steps_per_cell=steps, seeds=seeds, num_demos=num_demos, eval_episodes=eval_episodes,
                 overrides=overrides or {})
    (out / "mismatch.md").write_text(markdown)
    (out / "mismatch.json").write_text(json.dumps(table, indent=2) + "\n")
    return table


# ---- user sweeps -----------------------------------------------------------------------------------------------
def sweep_cells(spec: dict[str, Any]) -> list[Cell]:
    """Cells from a sweep YAML: ``method`` (default sail), ``base`` (config fields), ``grid`` (field -> list of
    values, every combination), ``seeds`` (list), ``eval_episodes``."""
    method = spec.get("method", "sail")
    method_class(method)
    base, grid = dict(spec.get("base", {})), dict(spec.get("grid", {}))
    check_fields({**base, **grid}, [method], flag="sweep field")
    seeds = spec.get("seeds", [0])
    cells = []
    for values in itertools.product(*grid.values()) if grid else [()]:
        combo = dict(zip(grid, values))
        for seed in seeds:
            label = "-".join(f"{k}={v}" for k, v in combo.items()) or method
            cells.append(Cell(f"{label}-s{seed}", method, {**base, **combo, "seed": seed},
                              spec.get("eval_episodes", 20)))
    return cells
