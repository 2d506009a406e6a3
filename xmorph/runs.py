"""Run folders: ``runs/<name>/`` with the resolved config, metrics and checkpoints of one job.

Layout::

    runs/<name>/config.yaml        the resolved configuration (every default filled in)
    runs/<name>/metrics.jsonl      one JSON object per logged step
    runs/<name>/metrics.csv        the same as a table (columns grow as new metrics appear)
    runs/<name>/tb/                TensorBoard event files
    runs/<name>/checkpoints/       step_<N>.pt and latest.pt, written atomically

Checkpoints are written to a temporary name and renamed, so a run killed mid-write keeps its last good one.
"""

from __future__ import annotations

import csv
import datetime as _dt
import json
import os
import re
import shutil
from collections.abc import Mapping
from pathlib import Path
from typing import Any, Protocol

import torch
import yaml

from xmorph.errors import XmorphError


class Stateful(Protocol):
    """Anything torch-style that checkpoints itself: modules, optimizers, replay buffers."""

    def state_dict(self) -> dict[str, Any]: ...

    def load_state_dict(self, state: dict[str, Any]) -> Any: ...


def default_run_name(*parts: str) -> str:
    stamp = _dt.datetime.now().strftime("%Y%m%d-%H%M%S")
    return "-".join([p for p in parts if p] + [stamp])


class Run:
    """One run folder. ``Run(root, name, config)`` creates it; ``resume=True`` reopens an existing one."""

    def __init__(self, path: str | os.PathLike, config: dict[str, Any] | None = None, resume: bool = False,
                 tensorboard: bool = True):
        self.path = Path(path)
        if self.path.exists() and any(self.path.iterdir()) and not resume:
            raise XmorphError(f"run folder {self.path} already exists; pass --resume to continue it or pick "
                              "another --name")
        if resume and not (self.path / "config.yaml").is_file():
            raise XmorphError(f"cannot resume {self.path}: it has no config.yaml")
        (self.path / "checkpoints").mkdir(parents=True, exist_ok=True)
        if resume:
            self.config = yaml.safe_load((self.path / "config.yaml").read_text())
        else:
            self.config = dict(config or {})
            atomic_write_text(self.path / "config.yaml", yaml.safe_dump(self.config, sort_keys=False))
        self._tensorboard = tensorboard
        self._writer = None
        self._csv_columns: list[str] | None = None

    def update_config(self, config: dict[str, Any]) -> None:
        """Rewrite config.yaml once values resolved at start-up (from the data, say) are known."""
        self.config = dict(config)
        atomic_write_text(self.path / "config.yaml", yaml.safe_dump(self.config, sort_keys=False))

    # ---- metrics ------------------------------------------------------------------------------------------
    def log(self, step: int, **metrics: float) -> None:
        row = {"step": int(step), **{k: _plain(v) for k, v in metrics.items()}}
        with open(self.path / "metrics.jsonl", "a") as f:
            f.write(json.dumps(row) + "\n")
        self._append_csv(row)
        if self._tensorboard:
            writer = self._tb()
            for key, value in row.items():
                if key != "step" and isinstance(value, (int, float)):
                    writer.add_scalar(key, value, step)
            writer.flush()

    def metrics(self) -> list[dict[str, Any]]:
        path = self.path / "metrics.jsonl"
        if not path.is_file():
            return []
        return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]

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
        """Save `state` as step_<step>.pt and latest.pt; keep the newest `keep` step files."""
        folder = self.path / "checkpoints"
        path = folder / f"step_{int(step):09d}.pt"
        tmp = folder / f".step_{int(step):09d}.pt.tmp"
        torch.save({**state, "step": int(step)}, tmp)
        os.replace(tmp, path)
        latest_tmp = folder / ".latest.pt.tmp"
        latest_tmp.unlink(missing_ok=True)
        try:
            os.link(path, latest_tmp)  # the same bytes under a second name, no second copy on disk
        except OSError:
            shutil.copyfile(path, latest_tmp)
        os.replace(latest_tmp, folder / "latest.pt")
        for old in sorted(folder.glob("step_*.pt"))[:-keep]:
            old.unlink()
        return path

    def load_checkpoint(self) -> dict[str, Any] | None:
        path = latest_checkpoint(self.path)
        return None if path is None else torch.load(path, map_location="cpu", weights_only=False)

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

    def close(self) -> None:
        if self._writer is not None:
            self._writer.close()
            self._writer = None


def latest_checkpoint(run_path: str | os.PathLike) -> Path | None:
    folder = Path(run_path) / "checkpoints"
    if (folder / "latest.pt").is_file():
        return folder / "latest.pt"
    steps = sorted(folder.glob("step_*.pt"), key=lambda p: int(re.findall(r"\d+", p.stem)[0]))
    return steps[-1] if steps else None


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
