"""What every benchmark result records beside its numbers: the exact command, the commit and the machine."""

from __future__ import annotations

import contextlib
import datetime as dt
import json
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from xmorph import runs

RESULTS = Path(__file__).resolve().parent / "results"
ROOT = RESULTS.parent.parent


@contextlib.contextmanager
def checkout(rev: str) -> Iterator[Path]:
    """A temporary git worktree of `rev` (for measuring an earlier commit beside this checkout), removed after."""
    with tempfile.TemporaryDirectory() as tmp:
        tree = Path(tmp) / "against"
        subprocess.run(["git", "worktree", "add", "--detach", str(tree), rev], cwd=ROOT, check=True,
                       capture_output=True)
        try:
            yield tree
        finally:
            subprocess.run(["git", "worktree", "remove", "--force", str(tree)], cwd=ROOT, capture_output=True)


def provenance() -> dict[str, Any]:
    """xmorph's record of a result (command, commit, date, machine), the command as a benchmark's."""
    return runs.provenance(" ".join(["python", *_script(sys.argv[0]), *sys.argv[1:]]))


def env_step_rate(body: str, maze: str, steps: int = 2048, action_scale: float = 1.0) -> float:
    """Bare env steps per second of a maze env under uniform random actions (no policy)."""
    import numpy as np

    import xmorph

    env = xmorph.make_maze_env(body, maze)
    env.reset(seed=0)
    actions = np.random.default_rng(0).uniform(-action_scale, action_scale, (steps, env.action_space.shape[0]))
    start = time.perf_counter()
    for a in actions:
        _, _, terminated, truncated, _ = env.step(a)
        if terminated or truncated:
            env.reset()
    env.close()
    return steps / (time.perf_counter() - start)


def physics_rate(env, steps: int, threads: int, rng) -> float:
    """Steps/s of the body's physics alone (`mj_step` over the env's frame skip, which releases the GIL) in
    `threads` threads at once, each on its own copy of the env's state under random controls: the most that
    collecting in that many envs could reach on this machine, with no Python at all between the steps."""
    import copy
    import threading

    import mujoco

    maze = env.unwrapped
    model, frame_skip = maze.model, maze.body_env.frame_skip
    controls = rng.uniform(-1.0, 1.0, (steps // threads, model.nu))
    datas = [copy.copy(maze.data) for _ in range(threads)]

    def run(data) -> None:
        for u in controls:
            data.ctrl[:] = u
            mujoco.mj_step(model, data, nstep=frame_skip)

    workers = [threading.Thread(target=run, args=(d,)) for d in datas]
    start = time.perf_counter()
    for w in workers:
        w.start()
    for w in workers:
        w.join()
    return len(controls) * threads / (time.perf_counter() - start)


def physics_ceiling(body: str, maze: str, threads: int, steps: int = 8192, rounds: int = 3) -> dict[str, Any]:
    """The best of `rounds` measurements of `physics_rate` for `body` in `maze`: the rate that no collection in
    `threads` envs can pass here, so that a phase's floor is its env steps over it."""
    import numpy as np

    import xmorph

    env = xmorph.make_maze_env(body, maze)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    rates = [physics_rate(env, steps, threads, rng) for _ in range(rounds)]
    env.close()
    return {"threads": threads, "steps": steps, "rounds_steps_per_second": rates, "steps_per_second": max(rates)}


def _script(path: str) -> list[str]:
    """How to run the script again: ``-m benchmarks.name`` for a benchmark (its imports need the package)."""
    relative = _relative(path)
    if relative.startswith("benchmarks/") and relative.endswith(".py"):
        return ["-m", relative[:-3].replace("/", ".")]
    return [relative]


def _relative(path: str) -> str:
    try:
        return str(Path(path).resolve().relative_to(Path(__file__).resolve().parent.parent))
    except ValueError:
        return path


_AT_START: dict[str, Any] | None = None


def record_start() -> None:
    """Snapshot the commit and command when the benchmark starts (its code is imported then; commits made while
    it runs must not be credited with its results)."""
    global _AT_START
    _AT_START = provenance()


def write_result(name: str, data: dict[str, Any]) -> Path:
    RESULTS.mkdir(parents=True, exist_ok=True)
    path = RESULTS / f"{name}.json"
    info = dict(_AT_START or provenance())
    info["date_finished"] = dt.datetime.now(dt.timezone.utc).isoformat(timespec="seconds")
    path.write_text(json.dumps({**info, **data}, indent=2) + "\n")
    return path
