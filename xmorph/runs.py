"""Run folders: ``runs/<name>/`` with the resolved config, metrics and checkpoints of one job.

Layout::

    runs/<name>/config.yaml        the resolved configuration (every default filled in)
    runs/<name>/metrics.jsonl      one JSON object per logged step
    runs/<name>/metrics.csv        the same as a table (columns grow as new metrics appear)
    runs/<name>/tb/                TensorBoard event files
    runs/<name>/checkpoints/       step_<N>.pt and latest.pt, written atomically

Checkpoints are written to a temporary name, fsynced and renamed, so a run killed mid-write keeps its last good
one; a torn latest.pt falls back to the newest intact step_<N>.pt. A training run holds the folder's lock
(`Run.lock`, an OS file lock) for its life, so a second writer is refused. Metrics are valid JSON: a NaN or an
infinity is written as null, and a torn last line (a power loss mid-write) is dropped when the run resumes.
"""

from __future__ import annotations

import csv
import datetime as _dt
import fcntl
import json
import math
import os
import platform
import re
import shutil
import subprocess
import sys
import warnings
from collections.abc import Mapping
from pathlib import Path
from typing import Any, Protocol

import mujoco
import numpy
import torch
import yaml

from xmorph.errors import XmorphError


class Stateful(Protocol):
    """Anything torch-style that checkpoints itself: modules, optimizers, replay buffers."""

    def state_dict(self) -> dict[str, Any]: ...

    def load_state_dict(self, state: dict[str, Any]) -> Any: ...


PRETRAIN_CHECKPOINT = "pretrain.pt"
"""A run's checkpoint between steps of its pre-training, removed by its first iteration's checkpoint."""


def default_run_name(*parts: str) -> str:
    stamp = _dt.datetime.now().strftime("%Y%m%d-%H%M%S")
    return "-".join([p for p in parts if p] + [stamp])


class Run:
    """One run folder. ``Run(root, name, config)`` creates it; ``resume=True`` reopens an existing one."""

    def __init__(self, path: str | os.PathLike, config: dict[str, Any] | None = None, resume: bool = False,
                 tensorboard: bool = True):
        self.path = Path(path)
        if self.path.exists() and not self.path.is_dir():
            raise XmorphError(f"run folder {self.path} is a file, not a folder")
        if self.path.exists() and any(self.path.iterdir()) and not resume:
            if not _abandoned_start(self.path):
                raise XmorphError(f"run folder {self.path} already exists; pass --resume to continue it or pick "
                                  "another --name")
            shutil.rmtree(self.path)  # a training that failed before its first checkpoint: nothing to keep
        if resume and not (self.path / "config.yaml").is_file():
            raise XmorphError(f"cannot resume {self.path}: it has no config.yaml")
        try:
            (self.path / "checkpoints").mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise XmorphError(f"cannot create run folder {self.path}: {exc.strerror}") from None
        if resume:
            self.config = yaml.safe_load((self.path / "config.yaml").read_text())
        else:
            self.config = dict(config or {})
            atomic_write_text(self.path / "config.yaml", yaml.safe_dump(self.config, sort_keys=False))
        self._tensorboard = tensorboard
        self._writer = None
        self._csv_columns: list[str] | None = None
        self._lock = None
        self._warned_non_finite = False

    def lock(self) -> None:
        """Hold the folder's exclusive lock until `close` (a training run writes here); a second writer gets one
        line naming the process that holds it."""
        handle = open(self.path / ".lock", "a+")
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            handle.seek(0)
            holder = handle.read().strip() or "another process"
            handle.close()
            raise XmorphError(f"run folder {self.path} is in use by process {holder}: wait for it to finish, or "
                              "pick another folder") from None
        handle.seek(0)
        handle.truncate()
        handle.write(str(os.getpid()))
        handle.flush()
        self._lock = handle

    def update_config(self, config: dict[str, Any]) -> None:
        """Rewrite config.yaml once values resolved at start-up (from the data, say) are known."""
        self.config = dict(config)
        atomic_write_text(self.path / "config.yaml", yaml.safe_dump(self.config, sort_keys=False))

    # ---- metrics ------------------------------------------------------------------------------------------
    def log(self, step: int, **metrics: float) -> None:
        row = {"step": int(step), **{k: self._finite(k, _plain(v)) for k, v in metrics.items()}}
        with open(self.path / "metrics.jsonl", "a") as f:
            f.write(json.dumps(row, allow_nan=False) + "\n")
        self._append_csv(row)
        if self._tensorboard:  # on an axis of env steps, as Stable-Baselines3 logs, where a row has them
            writer = self._tb()
            x = int(row["env_steps"]) if isinstance(row.get("env_steps"), (int, float)) else int(step)
            for key, value in row.items():
                if key not in ("step", "env_steps") and isinstance(value, (int, float)):
                    writer.add_scalar(key, value, x)
            writer.flush()

    def _finite(self, key: str, value: Any) -> Any:
        """`value`, or None (null in JSON) for a NaN or an infinity, with a warning the first time."""
        if isinstance(value, float) and not math.isfinite(value):
            if not self._warned_non_finite:
                warnings.warn(f"{self.path}: metric {key} is {value}; written as null", stacklevel=3)
                self._warned_non_finite = True
            return None
        return value

    def metrics(self) -> list[dict[str, Any]]:
        """Every logged row; a torn last line (the process died mid-write) is left out."""
        path = self.path / "metrics.jsonl"
        if not path.is_file():
            return []
        lines = [line for line in path.read_text().splitlines() if line.strip()]
        rows = []
        for k, line in enumerate(lines):
            try:
                rows.append(json.loads(line))
            except json.JSONDecodeError:
                if k < len(lines) - 1:
                    raise XmorphError(f"{path}: line {k + 1} is not JSON") from None
        return rows

    def truncate_metrics(self, last_step: int) -> None:
        """Drop rows logged after `last_step` (a resumed run repeats the iterations after its checkpoint)."""
        rows = [r for r in self.metrics() if r["step"] <= last_step]
        atomic_write_text(self.path / "metrics.jsonl", "".join(json.dumps(r) + "\n" for r in rows))
        columns: list[str] = []
        for r in rows:
            columns += [k for k in r if k not in columns]
        with open(self.path / "metrics.csv", "w", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=columns or ["step"])
            writer.writeheader()
            writer.writerows(rows)
        self._csv_columns = columns or ["step"]

    def _append_csv(self, row: dict[str, Any]) -> None:
        path = self.path / "metrics.csv"
        if self._csv_columns is None and path.is_file():
            with open(path, newline="") as f:
                self._csv_columns = next(csv.reader(f), [])
        columns = self._csv_columns or []
        if any(key not in columns for key in row):
            # A new metric appeared: rewrite the table with a wider header from the JSONL log (it has every row).
            columns = columns + [key for key in row if key not in columns]
            with open(path, "w", newline="") as f:
                writer = csv.DictWriter(f, fieldnames=columns)
                writer.writeheader()
                writer.writerows(self.metrics())
        else:
            with open(path, "a", newline="") as f:
                csv.DictWriter(f, fieldnames=columns).writerow(row)
        self._csv_columns = columns

    def _tb(self):
        if self._writer is None:
            from torch.utils.tensorboard import SummaryWriter

            self._writer = SummaryWriter(str(self.path / "tb"))
        return self._writer

    # ---- files --------------------------------------------------------------------------------------------
    def write_json(self, name: str, data: Any) -> Path:
        path = self.path / name
        atomic_write_text(path, json.dumps(data, indent=2, default=_plain) + "\n")
        return path

    def save_checkpoint(self, state: dict[str, Any], step: int, keep: int = 3) -> Path:
        """Save `state` as step_<step>.pt and latest.pt; keep the newest `keep` step files. The first one
        supersedes the pre-training checkpoint."""
        folder = self.path / "checkpoints"
        path = _durable_save({**state, "step": int(step)}, folder / f"step_{int(step):09d}.pt")
        latest_tmp = folder / ".latest.pt.tmp"
        latest_tmp.unlink(missing_ok=True)
        try:
            os.link(path, latest_tmp)  # the same bytes under a second name, no second copy on disk
        except OSError:
            shutil.copyfile(path, latest_tmp)
        os.replace(latest_tmp, folder / "latest.pt")
        for old in sorted(folder.glob("step_*.pt"))[:-keep]:
            old.unlink()
        (folder / PRETRAIN_CHECKPOINT).unlink(missing_ok=True)
        _fsync_dir(folder)
        return path

    def save_pretrain_state(self, parts: Mapping[str, Stateful], **values: Any) -> Path:
        """Checkpoint a trainer between two steps of its pre-training (before its first iteration)."""
        folder = self.path / "checkpoints"
        path = _durable_save({**{name: part.state_dict() for name, part in parts.items()}, **values},
                             folder / PRETRAIN_CHECKPOINT)
        _fsync_dir(folder)
        return path

    def load_pretrain_state(self, parts: Mapping[str, Stateful]) -> dict[str, Any] | None:
        """Load the pre-training checkpoint into `parts`; None when there is none or it is torn (a torn one
        means pre-training starts again)."""
        path = self.path / "checkpoints" / PRETRAIN_CHECKPOINT
        if not path.is_file():
            return None
        try:
            state = torch.load(path, map_location="cpu", weights_only=False)
        except Exception as exc:  # a torn file raises whatever its unpickling meets
            warnings.warn(f"{path} is unreadable ({type(exc).__name__}); pre-training starts again", stacklevel=2)
            return None
        for name, part in parts.items():
            part.load_state_dict(state[name])
        return state

    def load_checkpoint(self) -> dict[str, Any] | None:
        """The latest checkpoint; a torn or unreadable latest.pt falls back to the newest intact step_<N>.pt."""
        folder = self.path / "checkpoints"
        candidates = [folder / "latest.pt"] + sorted(folder.glob("step_*.pt"), key=_step_number, reverse=True)
        for k, path in enumerate(p for p in candidates if p.is_file()):
            try:
                state = torch.load(path, map_location="cpu", weights_only=False)
            except Exception as exc:  # a torn file raises whatever its unpickling meets
                warnings.warn(f"{path} is unreadable ({type(exc).__name__}); trying an older checkpoint",
                              stacklevel=2)
                continue
            if k:
                warnings.warn(f"{self.path}: resuming from {path.name}", stacklevel=2)
            return state
        return None

    def save_training_state(self, step: int, parts: Mapping[str, Stateful], **values: Any) -> Path:
        """Checkpoint a trainer: each part's state_dict under its name, beside plain `values` (counters, the
        policy's entry for `xmorph evaluate`)."""
        return self.save_checkpoint({**{name: part.state_dict() for name, part in parts.items()}, **values}, step)

    def load_training_state(self, parts: Mapping[str, Stateful]) -> dict[str, Any] | None:
        """Load the latest checkpoint into `parts` and drop the metrics logged after it (they will be logged
        again); returns the checkpoint for its plain values, or None when there is none."""
        state = self.load_checkpoint()
        if state is None:
            return None
        for name, part in parts.items():
            part.load_state_dict(state[name])
        self.truncate_metrics(state["step"])
        return state

    def discard(self) -> bool:
        """Close the run and remove its folder if it never reached a checkpoint (`_abandoned_start`): a run that
        failed to start holds nothing worth keeping. Whether the folder was removed."""
        self.close()
        if self.path.is_dir() and _abandoned_start(self.path):
            shutil.rmtree(self.path, ignore_errors=True)
            return True
        return False

    def close(self) -> None:
        if self._writer is not None:
            self._writer.close()
            self._writer = None
        if self._lock is not None:
            self._lock.close()  # closing the file releases the lock
            self._lock = None


def latest_checkpoint(run_path: str | os.PathLike) -> Path | None:
    folder = Path(run_path) / "checkpoints"
    if (folder / "latest.pt").is_file():
        return folder / "latest.pt"
    steps = sorted(folder.glob("step_*.pt"), key=_step_number)
    return steps[-1] if steps else None


def _step_number(path: Path) -> int:
    return int(re.findall(r"\d+", path.stem)[0])


_RUN_FILES = {"config.yaml", ".config.yaml.tmp", "metrics.jsonl", ".metrics.jsonl.tmp", "metrics.csv", "tb",
              "checkpoints", ".lock"}


def _abandoned_start(path: Path) -> bool:
    """A training run's folder that never reached its first checkpoint (it failed or was killed at start-up,
    perhaps while an earlier one was being cleared), and that no process holds: a rerun under the same name may
    take it over."""
    if any(p.name not in _RUN_FILES for p in path.iterdir()) or any((path / "checkpoints").glob("*.pt")):
        return False
    config = path / "config.yaml"
    try:
        if config.is_file() and "method" not in (yaml.safe_load(config.read_text()) or {}):
            return False  # not a training run (an evaluation folder, say)
    except yaml.YAMLError:
        return False
    lock = path / ".lock"
    if lock.is_file():
        with open(lock) as handle:
            try:
                fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                return False
    return True


def _durable_save(state: dict[str, Any], path: Path) -> Path:
    """torch.save through a temporary file, fsynced before the rename makes it `path`."""
    tmp = path.with_name(f".{path.name}.tmp")
    with open(tmp, "wb") as f:
        torch.save(state, f)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)
    return path


def _fsync_dir(folder: Path) -> None:
    """Make the folder's renames durable (a no-op where a folder cannot be opened)."""
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def atomic_write_text(path: Path, text: str) -> None:
    """Write `text` to `path` through a temporary file, so a crash leaves the old file or the new one, whole."""
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


def _plain(value: Any) -> Any:
    """JSON-friendly scalars from numpy/torch values."""
    if hasattr(value, "item") and getattr(value, "ndim", 0) == 0:
        return value.item()
    if hasattr(value, "tolist"):
        return value.tolist()
    if isinstance(value, Path):
        return str(value)
    return value


# ---- provenance ---------------------------------------------------------------------------------------------
def provenance(command: str | None = None) -> dict[str, Any]:
    """What a result records beside its numbers: the command (default: this process's), the commit of the code
    (when it runs from a git checkout), the date and the machine."""
    if command is None:
        program = Path(sys.argv[0])
        cli = program.name == "xmorph" or program.parts[-2:] == ("xmorph", "cli.py")  # `python -m xmorph.cli`
        command = " ".join(["xmorph" if cli else f"python {sys.argv[0]}", *sys.argv[1:]])
    return {
        "command": command,
        "commit": _git("rev-parse", "HEAD"),
        "dirty": bool(_git("status", "--porcelain", "--untracked-files=no").replace("unknown", "")),
        "date": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
        "machine": {"platform": platform.platform(), "processor": platform.processor() or platform.machine(),
                    # chaotic rollouts (an ant's return) differ between CPU models and instruction sets
                    "cpu_model": _cpu_info("model name"), "cpu_avx512": "avx512f" in _cpu_info("flags").split(),
                    "cpus": os.cpu_count(), "python": platform.python_version(), "torch": torch.__version__,
                    "numpy": numpy.__version__, "mujoco": mujoco.__version__,  # a new MuJoCo moves the numbers
                    "torch_threads": torch.get_num_threads(),
                    # other jobs on the machine slow a timing down: the 1-minute load average when it started
                    "load_average_1min": os.getloadavg()[0]},
    }


def _git(*args: str) -> str:
    try:
        return subprocess.run(["git", *args], capture_output=True, text=True, check=True,
                              cwd=Path(__file__).parent).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def _cpu_info(key: str) -> str:
    """The first `key` line of /proc/cpuinfo (Linux), or '' elsewhere."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith(key):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return ""
