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
import re
import time
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch
import yaml

from xmorph.assets import EXPERIMENTS_DIR, EXPERTS_DIR, REFERENCE_DIR
from xmorph.demos import collect_demonstrations, save_minari
from xmorph.config import merge, unflatten
from xmorph.errors import UnknownNameError, XmorphError
from xmorph.experts.trained import load_expert_policy
from xmorph.maze import PATH_ENV_VAR as MAZE_PATH, REGISTRY as MAZES
from xmorph.methods import check_fields, config_fields, for_method, method_class
from xmorph.morphology import PATH_ENV_VAR as MORPHOLOGY_PATH, REGISTRY as MORPHOLOGIES, get_morphology
from xmorph.registration import make_task_env
from xmorph.registry import read_yaml
from xmorph.rl.policy import Actor, load_policy_module
from xmorph.rl.ppo import PPOConfig
from xmorph.runs import atomic_write_text, provenance
from xmorph.tasks import make_task

_REFERENCE = read_yaml(REFERENCE_DIR / "mismatch.yaml")["bodies"]
MISMATCH = {body: row["expert"] for body, row in _REFERENCE.items()}
"""The paper's mismatch bodies and the standard body whose expert teaches each."""
PAPER = {body: (row["sail"], row["expert_return"]) for body, row in _REFERENCE.items()}
"""The paper's SAIL return and expert return for each (appendix, Tables 4-5)."""
MISMATCH_METHODS = ("sail", "bc", "gail", "bc_gail", "airl")


def expert_body(imitator: str) -> str:
    """The standard body whose expert teaches `imitator`: the paper's pairing for its six bodies, else the root
    of the imitator's `base` chain (a registered morphology built on ant, swimmer, ...); a standard body (one
    with a Gymnasium task of its own and no base) is taught by its own expert, the standard imitation setting."""
    if imitator in MISMATCH:
        return MISMATCH[imitator]
    body = get_morphology(imitator)
    while body.base:
        body = get_morphology(body.base)
    if body.name == imitator and not body.task:
        raise XmorphError(f"{imitator!r} has no base body whose expert could teach it, nor a standard task of its "
                          "own: a mismatch body is built on a standard one (`base: ant` in its YAML); the paper's "
                          f"are {', '.join(MISMATCH)}")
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
    """Episodes of the final policy's evaluation."""
    score_init: bool = False
    """Also evaluate the policy the method pre-trained (SAIL's init, the paper's "our init") over as many."""
    variant: str = ""
    """What sets the cell apart from the others of its (imitator, maze, method) beside the seed: its group's label
    or grid values; rows of the table are per variant."""


def run_cell(cell: Cell, root: str | Path) -> dict[str, Any]:
    """Train and evaluate one cell into root/<name>/ (or return its result.json if it is done)."""
    torch.set_num_threads(1)  # one CPU per cell: torch's spinning threads would fight the other cells
    run_dir = Path(root) / cell.name
    done = run_dir / "result.json"
    _reconcile(cell, run_dir)
    if done.is_file():
        return json.loads(done.read_text())
    model = _model(cell)
    started = time.perf_counter()
    model.learn(run_dir=run_dir, resume=(run_dir / "config.yaml").is_file(), progress=False)
    wall = time.perf_counter() - started
    cfg = model.config
    task = make_task(_cell_body(cell.config), cfg.maze, eval_envs=getattr(cfg, "num_envs", 1))
    result = {"name": cell.name, "method": cell.method, "variant": cell.variant, "config": cell.config}
    try:
        result["evaluation"] = task.evaluate(model.actor(), cell.eval_episodes)
        pretrained = run_dir / "checkpoints" / "pretrained.pt"
        if cell.score_init and pretrained.is_file():
            result["init_evaluation"] = task.evaluate(Actor(load_policy_module(pretrained)), cell.eval_episodes)
    finally:
        task.close()
    # Seconds per phase, kept across a resume (collect_in_env is within collect); a method that keeps no phases
    # (BC, offline) is timed by the wall clock of its learn().
    timings = getattr(model, "timings", {})
    train_seconds = sum(v for k, v in timings.items() if k != "collect_in_env") if timings else wall
    result.update(env_steps=getattr(model, "env_steps", 0), train_seconds=float(train_seconds),
                  learning_curve=learning_curve(run_dir))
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
    """The morphology and maze folders and YAML files this process loaded (`--morphology-dir`, `--maze-dir`, the
    environment variables, a call with a path), as the environment variables a Ray worker reads them from, so
    the cells see the same bodies and mazes, and no file beside them that this process did not read. On a
    cluster they must exist at the same paths on every node. Bodies registered by a Python call with fields
    live in this process only; put them in a YAML to run them as cells."""

    paths = {}
    for registry, var in ((MORPHOLOGIES, MORPHOLOGY_PATH), (MAZES, MAZE_PATH)):
        registry.ensure_loaded()
        if sources := registry.user_sources():
            paths[var] = os.pathsep.join(str(p) for p in sources)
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


def run_cells(cells: list[Cell], root: str | Path, address: str | None = None, num_cpus: int | None = None,
              heartbeat: float = 120.0) -> list[dict[str, Any]]:
    """Every cell as a Ray task (one CPU each) on a local Ray instance or the cluster at `address`; a line as
    each cell ends, and every `heartbeat` seconds in between, where the running cells are (`running_status`)."""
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
            # "local": a Ray instance of its own, even where another process runs one on this machine
            ray.init(address="local", num_cpus=num_cpus or os.cpu_count(), include_dashboard=False,
                     log_to_driver=False, runtime_env=runtime_env)
    try:
        task = ray.remote(num_cpus=1)(run_cell)
        futures = {task.remote(cell, str(Path(root).resolve())): cell for cell in cells}
        results, failed = {}, {}
        pending = list(futures)
        began = time.monotonic()
        print(f"{len(cells)} cells on {int(ray.cluster_resources().get('CPU', 0))} CPUs", flush=True)
        while pending:  # as cells finish, so that one failing cell does not stop the others
            ready, pending = ray.wait(pending, num_returns=1, timeout=heartbeat)
            if not ready:
                running = running_status([futures[f] for f in pending], root)
                print(f"{_progress(len(results) + len(failed), len(cells), time.monotonic() - began)} "
                      f"{running or 'waiting for the first cell to start'}", flush=True)
                continue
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


def running_status(cells: list[Cell], root: str | Path) -> str:
    """Where the started ones of `cells` stand, from their run folders under `root`: ``heavy_ant-umaze-sail-s0
    iteration 40/100``, or the controller it trains first (``controller-heavy_ant-s0 iteration 88/244``)."""
    shown = []
    for cell in cells:
        run_dir = Path(root) / cell.name
        if not (run_dir / "config.yaml").is_file():
            continue  # queued
        where = _iteration(run_dir)
        controller = Path(root) / f"controller-{cell.config.get('imitator')}-s{cell.config.get('seed', 0)}"
        if where is None and (controller / "config.yaml").is_file():
            where = f"{controller.name} {_iteration(controller) or 'starting'}"
        shown.append(f"{cell.name} {where or 'pre-training'}")
    return "running: " + "; ".join(shown) if shown else ""


def _iteration(run_dir: Path) -> str | None:
    """``iteration 40/100`` from a run folder's last metrics line and its config; None before the first."""
    metrics = run_dir / "metrics.jsonl"
    lines = metrics.read_text().splitlines() if metrics.is_file() else []
    if not lines:
        return None
    total = yaml.safe_load((run_dir / "config.yaml").read_text()).get("iterations")
    return f"iteration {json.loads(lines[-1]).get('step', 0)}{f'/{total}' if total else ''}"


def _progress(done: int, total: int, elapsed: float) -> str:
    """``[3/12 cells, 0:04:10 elapsed, ETA 0:12:30]``: the ETA assumes the cells left take as long as those done."""
    clock = lambda seconds: str(datetime.timedelta(seconds=int(seconds)))  # noqa: E731
    eta = f", ETA {clock(elapsed / done * (total - done))}" if 0 < done < total else ""
    return f"[{done}/{total} cells, {clock(elapsed)} elapsed{eta}]"


# ---- experiments ------------------------------------------------------------------------------------------------
EXPERIMENT_KEYS = {
    "description": "what the experiment measures (shown in its table's header)",
    "methods": "methods by name (xmorph.methods.METHODS)",
    "expert": "the demonstrating body (default: the method's, point); with `demos: expert` each imitator's own",
    "imitators": "imitating bodies",
    "mazes": "maze names, or null for the body's standard task (default: the method's maze)",
    "demos": "'expert': record num_demos episodes of each expert body's shipped expert.zip once, as a Minari "
             "dataset shared by every cell; 'generated' (default): each cell makes its own (the point's planner); "
             "or a Minari dataset's folder",
    "num_demos": "demonstrations (with `demos: expert`, recorded once per expert and count; default 20)",
    "seeds": "seeds, a cell each",
    "steps": "env steps per cell (iterations = steps // steps_per_iteration)",
    "iterations": "PPO iterations per cell (instead of steps)",
    "steps_per_iteration": "env steps per PPO iteration",
    "eval_episodes": "episodes of each cell's final evaluation",
    "score_init": "also evaluate each cell's pre-trained policy (SAIL's init)",
    "set": "config fields for every cell (nested ones as `ppo: {target_kl: 0.02}` or `ppo.target_kl: 0.02`)",
    "grid": "config field -> list of values: a cell for every combination",
    "label": "a group's name in its cells' names and the table's rows",
    "groups": "a list of groups, each of the keys above, overriding the experiment's own for its cells",
}
"""The keys of an experiment YAML (``xmorph suite EXPERIMENT``), with what each means."""
_EXPERIMENT_DEFAULTS = {"methods": ["sail"], "seeds": [0], "demos": "generated", "eval_episodes": 20,
                        "score_init": False}


def experiment_names() -> list[str]:
    """The experiments xmorph ships (``xmorph suite NAME``)."""
    return sorted(p.stem for p in EXPERIMENTS_DIR.glob("*.yaml"))


def load_experiment(spec: str | os.PathLike | dict[str, Any]) -> dict[str, Any]:
    """An experiment from a shipped name, a YAML file or a dict, its keys checked; `name` is the file's stem."""
    if isinstance(spec, dict):
        data, name = dict(spec), spec.get("name", "experiment")
    else:
        path = Path(spec)
        if not path.is_file() and not str(spec).endswith((".yaml", ".yml")):
            if str(spec) not in experiment_names():
                raise UnknownNameError("experiment", str(spec), experiment_names())
            path = EXPERIMENTS_DIR / f"{spec}.yaml"
        data, name = read_yaml(path), path.stem
        if not isinstance(data, dict):
            raise XmorphError(f"{path}: an experiment is a mapping of {', '.join(EXPERIMENT_KEYS)}")
    data.pop("name", None)
    for group in [data, *data.get("groups", [])]:
        unknown = set(group) - set(EXPERIMENT_KEYS) - ({"groups"} if group is data else set())
        if unknown or (group is not data and "groups" in group):
            bad = sorted(unknown) or ["groups"]
            raise XmorphError(f"experiment {name}: unknown key {bad[0]!r} (keys: {', '.join(EXPERIMENT_KEYS)})")
    return {"name": name, **data}


def select_groups(experiment: dict[str, Any], labels: list[str]) -> dict[str, Any]:
    """The experiment with only its groups of these labels (one table of an experiment that holds several)."""
    known = [g["label"] for g in experiment.get("groups", []) if "label" in g]
    missing = [label for label in labels if label not in known]
    if missing:
        raise XmorphError(f"experiment {experiment['name']}: no group labelled {missing[0]!r} (labels: "
                          f"{', '.join(known) or 'none'})")
    return {**experiment, "groups": [g for g in experiment["groups"] if g.get("label") in labels]}


def select_grid(experiment: dict[str, Any], values: dict[str, Any]) -> dict[str, Any]:
    """The experiment with each named grid field's values replaced, wherever a grid holds that field (one beta
    of an ablation's grid: ``{"beta": [0.1]}``); a single value counts as a list of one. A field that no grid
    holds is an error: the run would otherwise be the whole grid."""
    values = {field: list(v) if isinstance(v, (list, tuple)) else [v] for field, v in values.items()}
    grids = [g.get("grid") or {} for g in [experiment, *experiment.get("groups", [])]]
    held = sorted({field for grid in grids for field in grid})
    missing = [field for field in values if field not in held]
    if missing:
        raise XmorphError(f"experiment {experiment['name']}: no grid holds {missing[0]!r} (grid fields: "
                          f"{', '.join(held) or 'none'})")

    def narrowed(group: dict[str, Any]) -> dict[str, Any]:
        grid = group.get("grid")
        return {**group, "grid": {f: values.get(f, v) for f, v in grid.items()}} if grid else group

    out = narrowed(experiment)
    if "groups" in experiment:
        out["groups"] = [narrowed(g) for g in experiment["groups"]]
    return out


def experiment_groups(experiment: dict[str, Any], overrides: dict[str, Any] | None = None) -> list[dict[str, Any]]:
    """The experiment's groups, each with every key resolved (its own, else the experiment's, else the default);
    `overrides` (the command line's) replace a key in every group, except `set`, which is merged; a budget given
    there (`steps` or `iterations`) replaces a group's budget of either kind."""
    overrides = dict(overrides or {})
    extra_set = unflatten(overrides.pop("set", {}) or {})
    top = {k: v for k, v in experiment.items() if k not in ("name", "groups")}
    groups = []
    for group in experiment.get("groups") or [{}]:
        merged = {**_EXPERIMENT_DEFAULTS, **top, **group}
        for budget, other in (("steps", "iterations"), ("iterations", "steps")):
            if budget in overrides:
                merged.pop(other, None)
        merged.update(overrides)
        merged["set"] = merge(merge(unflatten(top.get("set") or {}), unflatten(group.get("set") or {})),
                                   extra_set)
        if "steps" in merged and "iterations" in merged:
            raise XmorphError(f"experiment {experiment['name']}: give steps or iterations, not both")
        if not merged.get("imitators"):
            raise XmorphError(f"experiment {experiment['name']}: a group has no imitators")
        groups.append(merged)
    return groups


def experiment_cells(groups: list[dict[str, Any]], demos: dict[tuple[str, int], str] | None = None) -> list[Cell]:
    """A cell per (imitator, maze, method, grid values, seed) of each group; `demos[expert]` is the dataset
    recorded for the groups with ``demos: expert``. A cell's name says what it is: imitator[-maze]-method
    [-label][-grid values][-d<expert episodes>]-s<seed>; two cells of one name (groups not told apart by a label)
    are an error."""
    cells: dict[str, Cell] = {}
    for g in groups:
        methods = list(g["methods"])
        for method in methods:
            method_class(method)
        grid = dict(g.get("grid") or {})
        check_fields({**g["set"], **unflatten(grid)}, methods, flag="experiment field")
        mazes = g["mazes"] if "mazes" in g else [_DEFAULT]
        combos = [dict(zip(grid, values)) for values in itertools.product(*grid.values())] if grid else [{}]
        for imitator, maze, method, combo, seed in itertools.product(g["imitators"], mazes, methods, combos,
                                                                      g["seeds"]):
            base: dict[str, Any] = {_body_field(method): imitator, "seed": seed}
            if g["demos"] == "expert":
                expert, count = expert_body(imitator), _expert_demos(g)
                base.update(expert=expert, maze=None, demos=demos[(expert, count)], num_demos=count)
            else:
                base.update({k: g[k] for k in ("expert", "num_demos") if g.get(k) is not None})
                if g["demos"] != "generated":
                    base["demos"] = str(g["demos"])
                if maze is not _DEFAULT:
                    base["maze"] = None if maze in (None, "none") else maze
            per_iteration = g.get("steps_per_iteration") or _steps_per_iteration(method)
            if per_iteration:
                base["steps_per_iteration"] = per_iteration
            if "steps" in g and per_iteration:
                base["iterations"] = max(1, int(g["steps"]) // int(per_iteration))
            elif "iterations" in g:
                base["iterations"] = int(g["iterations"])
            config = for_method(method, {**base, **merge(g["set"], unflatten(combo))})
            variant = "-".join([g.get("label", ""), *(f"{k}={v}" for k, v in combo.items())]).strip("-")
            demos_tag = f"d{_expert_demos(g)}" if g["demos"] == "expert" else ""  # the count of expert episodes
            name = "-".join(str(p) for p in (imitator, "" if maze in (_DEFAULT, None, "none") else maze, method,
                                             variant, demos_tag, f"s{seed}") if p != "")
            if name in cells and (cells[name].method, cells[name].config) == (method, config):
                continue  # two groups asking for the same cell (a command line that set what told them apart)
            if name in cells:
                raise XmorphError(f"two cells are named {name}: give each group a `label`")
            cells[name] = Cell(name, method, config, int(g["eval_episodes"]), bool(g["score_init"]), variant)
    return list(cells.values())


_DEFAULT = object()  # a group without `mazes`: the method's own maze


def _body_field(method: str) -> str:
    """The config field naming a cell's body: `imitator` for the imitation methods, `morphology` for plain PPO
    and a controller."""
    return "imitator" if "imitator" in config_fields(method) else "morphology"


def _cell_body(config: Mapping[str, Any]) -> str:
    """The body a cell trains, from its config (whichever field its method names it by)."""
    return config.get("imitator") or config["morphology"]


def _expert_demos(group: dict[str, Any]) -> int:
    """How many expert episodes a `demos: expert` group learns from (20 unless it says)."""
    return int(group.get("num_demos") or 20)


def _steps_per_iteration(method: str) -> int | None:
    """The method's default env steps per iteration (None: it does not iterate on env steps, as BC)."""
    return getattr(method_class(method).config_class(), "steps_per_iteration", None)


def record_expert_demos(wanted: set[tuple[str, int]], experts_dir: str | Path, out: Path) -> tuple[dict, dict]:
    """Each (expert, number of episodes) recorded once from the expert's shipped policy as a Minari dataset under
    out/demos (reused on a rerun), and each expert's committed return: ({(expert, n): folder}, {expert: return})."""
    demos, returns = {}, {}
    for expert, episodes in sorted(wanted):
        zip_path = Path(experts_dir) / expert / "expert.zip"
        if not zip_path.is_file():
            raise XmorphError(f"no {expert} expert at {zip_path}: train one with `xmorph expert train "
                              f"--morphology {expert}` (or pass --experts-dir)")
        returns[expert] = json.loads((zip_path.parent / "expert.json").read_text())["evaluation"]["mean_return"]
        dataset_id = f"xmorph/{expert}-expert-{episodes}-v0"
        folder = out / "demos" / dataset_id
        if not (folder / "data" / "metadata.json").is_file():
            env = make_task_env(expert)
            trajectories = collect_demonstrations(env, load_expert_policy(zip_path), episodes, seed=0,
                                                  only_successful=False, progress=False)
            folder = save_minari(trajectories, dataset_id, env, out / "demos",
                                 description=f"{episodes} episodes of {zip_path}")
            env.close()
        demos[(expert, episodes)] = str(folder)
    return demos, returns


def run_experiment(spec: str | os.PathLike | dict[str, Any], out: str | Path, experts_dir: str | Path = EXPERTS_DIR,
                   overrides: dict[str, Any] | None = None, address: str | None = None,
                   num_cpus: int | None = None) -> dict[str, Any]:
    """Run an experiment's cells as Ray tasks into out/cells/ (resumable) and write its table as out/<name>.md
    and its summary (the experiment as run, where and from what, every cell's result, the table's rows) as
    out/<name>.json: the run summary a results table is made from."""
    experiment = load_experiment(spec)
    out = Path(out)
    groups = experiment_groups(experiment, overrides)
    by_demos = [g for g in groups if g["demos"] == "expert"]
    wanted = {(expert_body(i), _expert_demos(g)) for g in by_demos for i in g["imitators"]}
    demos, expert_returns = record_expert_demos(wanted, experts_dir, out)
    started = provenance()
    results = run_cells(experiment_cells(groups, demos), out / "cells", address=address, num_cpus=num_cpus)
    if by_demos and all(r["config"]["imitator"] == r["config"]["expert"] for r in results):
        markdown, table = standard_table(results, expert_returns)
    elif by_demos:
        imitators = sorted({r["config"]["imitator"] for r in results})
        episodes = max(g["eval_episodes"] for g in by_demos)
        as_is = {i: expert_as_is(Path(experts_dir) / expert_body(i) / "expert.zip", i, episodes,
                                 out / "expert_as_is" / f"{i}.json") for i in imitators}
        markdown, table = mismatch_table(results, expert_returns, as_is)
    else:
        markdown, table = cells_table(results)
    uniform = lambda key: groups[0].get(key) if len({str(g.get(key)) for g in groups}) == 1 else None  # noqa: E731
    summary = {"experiment": experiment["name"], "description": experiment.get("description", ""),
               "groups": groups, "steps_per_cell": uniform("steps"), "eval_episodes": uniform("eval_episodes"),
               **started, "date_finished": provenance()["date"], "cells": results, **table}
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_text(out / f"{experiment['name']}.md", markdown)
    atomic_write_text(out / f"{experiment['name']}.json", json.dumps(summary, indent=2, default=str) + "\n")
    return summary


def learning_curve(run_dir: Path) -> list[list[float]]:
    """[iteration, evaluation score] from a run's metrics (iteration 0: the pre-trained init, if scored): the
    success rate in a maze, else the mean return."""
    path = run_dir / "metrics.jsonl"
    rows = [json.loads(line) for line in path.read_text().splitlines() if line.strip()] if path.is_file() else []
    curve = []
    for row in rows:
        for prefix in ("init/", "eval/"):
            key = next((f"{prefix}{m}" for m in ("success_rate", "mean_return") if f"{prefix}{m}" in row), None)
            if key:
                curve.append([row["step"], row[key]])
    return curve


# ---- tables ---------------------------------------------------------------------------------------------------
def mismatch_table(results: list[dict[str, Any]], expert_returns: dict[str, float],
                   expert_as_is: dict[str, float] | None = None) -> tuple[str, dict]:
    """Markdown and JSON: mean +- std over seeds of each cell's mean return, percent of the expert, the paper's;
    with `expert_as_is` (imitator -> return), also the expert's own policy run on the imitator's body unchanged:
    what a user gets without imitation learning."""
    groups: dict[tuple[str, str], list[dict[str, float]]] = {}
    for r in results:
        key = (r["config"]["imitator"], _method_label(r))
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


_STANDARD = read_yaml(REFERENCE_DIR / "standard.yaml")
"""The paper's standard benchmark (appendix, Tables 6-11): per task, the expert's and each method's return."""


def standard_table(results: list[dict[str, Any]], expert_returns: dict[str, float]) -> tuple[str, dict]:
    """Markdown and JSON for the standard setting (each body imitating its own expert), a row per (task, number
    of demonstrations, method): the mean return over seeds (each seed's own mean over its episodes) +- the std
    over seeds, percent of the expert, and the paper's figure and percent of its expert beside it. A cell that
    scored its init (SAIL) adds a row `sail_init`, the paper's "our init"."""
    groups: dict[tuple[str, int, str], list[float]] = {}
    for r in results:
        body, count = r["config"]["imitator"], _dataset_episodes(r)
        groups.setdefault((body, count, _method_label(r)), []).append(r["evaluation"]["mean_return"])
        if "init_evaluation" in r:
            groups.setdefault((body, count, f"{_method_label(r)}_init"), []).append(
                r["init_evaluation"]["mean_return"])
    rows = []
    for (body, count, method), returns in sorted(groups.items()):
        paper = _STANDARD.get(body, {})
        figure = paper.get("methods", {}).get(method, {}).get(count)
        rows.append({"task": body, "num_demos": count, "method": method, "seeds": len(returns),
                     "per_seed": returns, "mean_return": float(np.mean(returns)), "std_return": float(np.std(returns)),
                     "expert_return": expert_returns[body],
                     "percent_of_expert": 100.0 * float(np.mean(returns)) / expert_returns[body],
                     "paper_return": figure[0] if figure else None,
                     "paper_percent_of_expert": 100.0 * figure[0] / paper["expert"][0] if figure else None})
    return standard_markdown(rows), {"rows": rows}


def standard_markdown(rows: list[dict[str, Any]]) -> str:
    """The standard table's rows (`standard_table`'s JSON) as Markdown."""
    lines = ["| task | demos | method | return (mean +- std over seeds) | % of expert | paper | paper % of its expert |",
             "| --- | --- | --- | --- | --- | --- | --- |"]
    for r in rows:
        paper = "-" if r["paper_return"] is None else f"{r['paper_return']:.1f}"
        lines.append(f"| {r['task']} | {r['num_demos']} | {r['method']} | {r['mean_return']:.1f} +- "
                     f"{r['std_return']:.1f} ({r['seeds']}) | {r['percent_of_expert']:.0f}% | {paper} | "
                     f"{percent_text(r['paper_percent_of_expert'])} |")
    if not rows:
        lines.append("| (not measured yet) | | | | | | |")
    return "\n".join(lines) + "\n"


def _dataset_episodes(result: dict[str, Any]) -> int:
    """The number of demonstrations a cell learnt from, from its dataset's name (xmorph/<body>-expert-<n>-v0)."""
    match = re.search(r"-expert-(\d+)-v0", str(result["config"].get("demos", "")))
    return int(match.group(1)) if match else int(result["config"].get("num_demos") or 0)


def _method_label(result: dict[str, Any]) -> str:
    """A row's method: its name, with the cell's variant (its group's label, its grid values) if it has one."""
    return f"{result['method']} ({result['variant']})" if result.get("variant") else result["method"]


def cells_table(results: list[dict[str, Any]]) -> tuple[str, dict]:
    """Markdown and JSON, a row per (imitator, maze, method and variant): the success rate in a maze (else the
    mean return) of the final policy, mean +- std over seeds and per seed, the init's where it was scored, the
    env steps and minutes of training."""
    groups: dict[tuple, list[dict[str, Any]]] = {}
    for r in results:
        groups.setdefault((_cell_body(r["config"]), r["config"].get("maze") or "-", _method_label(r)), []).append(r)
    rows = []
    for (imitator, maze, method), cells in sorted(groups.items()):
        metric = "success_rate" if "success_rate" in cells[0]["evaluation"] else "mean_return"
        final = [c["evaluation"][metric] for c in cells]
        init = [c["init_evaluation"][metric] for c in cells if "init_evaluation" in c]
        rows.append({"imitator": imitator, "maze": maze, "method": method, "metric": metric,
                     "seeds": [c["config"].get("seed") for c in cells], "per_seed": final,
                     "mean": float(np.mean(final)), "std": float(np.std(final)),
                     "init_per_seed": init, "init_mean": float(np.mean(init)) if init else None,
                     "episodes": cells[0]["evaluation"].get("episodes"),
                     "env_steps": int(np.mean([c.get("env_steps", 0) for c in cells])),
                     "train_minutes": float(np.mean([c.get("train_seconds", 0.0) for c in cells])) / 60})
    lines = ["| imitator | maze | method | final: mean +- std over seeds (per seed) | init | env steps | minutes |",
             "| --- | --- | --- | --- | --- | --- | --- |"]
    for r in rows:
        digits = 2 if r["metric"] == "success_rate" else 1
        per_seed = ", ".join(f"{x:.{digits}f}" for x in r["per_seed"])
        init = "-" if r["init_mean"] is None else f"{r['init_mean']:.{digits}f}"
        lines.append(f"| {r['imitator']} | {r['maze']} | {r['method']} | {r['mean']:.{digits}f} +- "
                     f"{r['std']:.{digits}f} ({per_seed}) | {init} | {r['env_steps']:,} | {r['train_minutes']:.1f} |")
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
