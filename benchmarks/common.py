"""What every benchmark result records beside its numbers: the exact command, the commit and the machine."""

from __future__ import annotations

import datetime as dt
import json
import os
import platform
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

RESULTS = Path(__file__).resolve().parent / "results"


def provenance() -> dict[str, Any]:
    def git(*args: str) -> str:
        try:
            return subprocess.run(["git", *args], capture_output=True, text=True, check=True,
                                  cwd=Path(__file__).parent).stdout.strip()
        except (OSError, subprocess.CalledProcessError):
            return "unknown"

    import mujoco
    import numpy
    import torch

    return {
        "command": " ".join(["python", *_script(sys.argv[0]), *sys.argv[1:]]),
        "commit": git("rev-parse", "HEAD"),
        "dirty": bool(git("status", "--porcelain", "--untracked-files=no")),
        "date": dt.datetime.now(dt.timezone.utc).isoformat(timespec="seconds"),
        "machine": {"platform": platform.platform(), "processor": platform.processor() or platform.machine(),
                    # chaotic rollouts (an ant's return) differ between CPU models and instruction sets
                    "cpu_model": _cpu_info("model name"), "cpu_avx512": "avx512f" in _cpu_info("flags").split(),
                    "cpus": os.cpu_count(), "python": platform.python_version(), "torch": torch.__version__,
                    "numpy": numpy.__version__, "mujoco": mujoco.__version__,  # a new MuJoCo moves the numbers
                    "torch_threads": torch.get_num_threads(),
                    # other jobs on the machine slow a timing down: the 1-minute load average when it started
                    "load_average_1min": os.getloadavg()[0]},
    }


def _cpu_info(key: str) -> str:
    """The first `key` line of /proc/cpuinfo (Linux), or '' elsewhere."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith(key):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return ""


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
