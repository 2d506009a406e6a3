"""Nothing lost on a crash: a training killed with SIGKILL at random moments (in pre-training, in an iteration,
while a checkpoint or a metrics line is written) and resumed each time ends as a run never interrupted."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import torch

ITERATIONS = 6
SETTINGS = {"explore_steps": 300, "steps_per_iteration": 128, "predictor_epochs": 2, "inverse_pretrain_updates": 50,
            "pretrain_updates": 50, "inverse_updates": 20, "eval_episodes": 1, "eval_every": 2, "hidden": [16],
            "checkpoint_every": 1}
# Where the ten kills land. "pretrain": a fraction of the time a fresh start takes to its first metrics line.
# A number: once the metrics hold that many lines, within half the shortest iteration, so that at least the last
# iteration is still to run. The kills follow the run's own progress, not the clock, so a faster or a busier
# machine moves them with it.
KILLS = ["pretrain", "pretrain", "pretrain", 1, 1, 2, 2, 3, 4, 4]


def _command(runs: Path, name: str) -> list[str]:
    run = runs / name
    if (run / "config.yaml").is_file():
        return [sys.executable, "-m", "xmorph.cli", "train", "--resume", str(run)]
    return [sys.executable, "-m", "xmorph.cli", "train", "--expert", "point", "--imitator", "point",
            "--iterations", str(ITERATIONS), "--num-demos", "2", "--threads", "1", "--runs-dir", str(runs),
            "--name", name, *[f"--set={k}={v}" for k, v in SETTINGS.items()]]


def _lines(run: Path) -> int:
    path = run / "metrics.jsonl"
    return path.read_bytes().count(b"\n") if path.is_file() else 0


def _rows(run: Path) -> list[dict]:
    rows = [json.loads(line) for line in (run / "metrics.jsonl").read_text().splitlines()]
    return [{k: v for k, v in r.items() if "seconds" not in k} for r in rows]


def _start(runs: Path, name: str, env: dict, log: Path) -> subprocess.Popen:
    with log.open("wb") as err:
        return subprocess.Popen(_command(runs, name), env=env, stdout=subprocess.DEVNULL, stderr=err)


def _wait(proc: subprocess.Popen, until, log: Path, timeout: float = 600.0) -> None:
    """Poll until `until()` holds; the process must not end meanwhile."""
    deadline = time.monotonic() + timeout
    while not until():
        assert proc.poll() is None, f"exit {proc.returncode}: {log.read_text()[-2000:]}"
        assert time.monotonic() < deadline, "timed out"
        time.sleep(0.02)


def test_killed_ten_times_and_resumed_ends_as_one_never_interrupted(tmp_path):
    env = {**os.environ, "XMORPH_CACHE": str(tmp_path / "cache")}
    whole, killed, log = tmp_path / "whole", tmp_path / "killed", tmp_path / "stderr.log"

    # The uninterrupted run, timed line by line: when its first line came, and its shortest iteration.
    began = time.monotonic()
    proc = _start(tmp_path, "whole", env, log)
    seen = []
    while proc.poll() is None or len(seen) < _lines(whole):
        while len(seen) < _lines(whole):
            seen.append(time.monotonic() - began)
        time.sleep(0.02)
    assert proc.returncode == 0, log.read_text()[-2000:]
    assert len(seen) == ITERATIONS + 1
    first_line, shortest = seen[0], float(np.min(np.diff(seen)))

    rng = np.random.default_rng(0)
    for where in KILLS:
        proc = _start(tmp_path, "killed", env, log)
        if where == "pretrain":
            time.sleep(rng.uniform(0.3, 0.9) * first_line)
        else:
            _wait(proc, lambda: _lines(killed) >= where, log)
            time.sleep(rng.uniform(0.0, 0.5) * shortest)
        assert proc.poll() is None, f"ended before its kill: exit {proc.returncode}: {log.read_text()[-2000:]}"
        proc.send_signal(signal.SIGKILL)
        assert proc.wait(timeout=60) == -signal.SIGKILL
    proc = _start(tmp_path, "killed", env, log)
    assert proc.wait(timeout=600) == 0, log.read_text()[-2000:]

    rows = _rows(killed)
    assert [r["step"] for r in rows] == list(range(ITERATIONS + 1))  # every line once
    assert rows == _rows(whole)
    a = torch.load(whole / "checkpoints" / "latest.pt", weights_only=False)
    b = torch.load(killed / "checkpoints" / "latest.pt", weights_only=False)
    for key, value in a["actor_critic"].items():
        assert torch.equal(value, b["actor_critic"][key]), key
    for path in (killed / "checkpoints").glob("*.pt"):
        torch.load(path, weights_only=False)  # every checkpoint left is whole


def test_a_train_killed_while_it_adapts_a_controller_resumes_it(tmp_path):
    """`xmorph train` for a variant with no controller of its own adapts its base's first; killed with SIGKILL in
    the middle of that, `xmorph train --resume RUN` resumes the adaptation and ends with the controller an
    uninterrupted run adapts, weight for weight."""
    bodies = tmp_path / "bodies"
    bodies.mkdir()
    (bodies / "t_kill_ant.yaml").write_text("name: t_kill_ant\nbase: ant\nmodify: {density: 1.5}\n")

    def command(runs: Path) -> list[str]:
        if (runs / "r" / "config.yaml").is_file():
            return [sys.executable, "-m", "xmorph.cli", "train", "--resume", str(runs / "r")]
        return [sys.executable, "-m", "xmorph.cli", "--morphology-dir", str(bodies), "train", "--expert", "point",
                "--imitator", "t_kill_ant", "--iterations", "0", "--num-demos", "2", "--runs-dir", str(runs),
                "--name", "r", "--set", f"controller_adapt_steps={3 * 4096}", "--set", "explore_steps=300",
                "--set", "eval_episodes=1"]

    env = {**os.environ, "XMORPH_MORPHOLOGY_PATH": str(bodies)}  # the resumed run finds the body by name too
    whole, killed = tmp_path / "whole", tmp_path / "killed"
    done = subprocess.run(command(whole), capture_output=True, text=True, env=env, timeout=900)
    assert done.returncode == 0, done.stderr[-2000:]
    controller = killed / "controller-t_kill_ant-s0"
    proc = subprocess.Popen(command(killed), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)
    deadline = time.monotonic() + 600
    while _lines(controller) < 1 and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.05)
    assert proc.poll() is None, "the adaptation finished before it could be killed"
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert not (killed / "r" / "checkpoints" / "pretrained.pt").is_file()
    resumed = subprocess.run(command(killed), capture_output=True, text=True, env=env, timeout=900)
    assert resumed.returncode == 0, resumed.stderr[-2000:]
    assert "resuming, adapting the ant controller" in resumed.stdout + resumed.stderr
    steps = [json.loads(line)["step"] for line in (controller / "metrics.jsonl").read_text().splitlines()]
    assert steps == [1, 2, 3]
    ours, theirs = (torch.load(d / "controller-t_kill_ant-s0" / "checkpoints" / "latest.pt", weights_only=False)
                    for d in (killed, whole))
    for key, value in theirs["policy"]["state_dict"].items():
        assert torch.equal(value, ours["policy"]["state_dict"][key]), key
    assert (killed / "r" / "checkpoints" / "pretrained.pt").is_file()
