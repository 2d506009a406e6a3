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

SETTINGS = {"explore_steps": 300, "steps_per_iteration": 128, "predictor_epochs": 2, "inverse_pretrain_updates": 50,
            "pretrain_updates": 50, "inverse_updates": 20, "eval_episodes": 1, "eval_every": 2, "hidden": [16],
            "checkpoint_every": 1}


def _command(runs: Path, name: str) -> list[str]:
    run = runs / name
    if (run / "config.yaml").is_file():
        return [sys.executable, "-m", "xmorph.cli", "train", "--resume", str(run)]
    return [sys.executable, "-m", "xmorph.cli", "train", "--expert", "point", "--imitator", "point",
            "--iterations", "6", "--num-demos", "2", "--threads", "1", "--runs-dir", str(runs), "--name", name,
            *[f"--set={k}={v}" for k, v in SETTINGS.items()]]


def _rows(run: Path) -> list[dict]:
    rows = [json.loads(line) for line in (run / "metrics.jsonl").read_text().splitlines()]
    return [{k: v for k, v in r.items() if "seconds" not in k} for r in rows]


def test_killed_ten_times_and_resumed_ends_as_one_never_interrupted(tmp_path):
    env = {**os.environ, "XMORPH_CACHE": str(tmp_path / "cache")}
    subprocess.run(_command(tmp_path, "whole"), env=env, check=True, capture_output=True, timeout=600)
    rng = np.random.default_rng(0)
    kills = 0
    for _ in range(30):  # at most: every start but the last is killed
        proc = subprocess.Popen(_command(tmp_path, "killed"), env=env, stdout=subprocess.DEVNULL,
                                stderr=subprocess.PIPE)
        if kills < 10:
            time.sleep(rng.uniform(2.0, 9.0))  # past the imports, anywhere in the run
            if proc.poll() is None:
                proc.send_signal(signal.SIGKILL)
                kills += 1
        _, err = proc.communicate(timeout=600)
        if proc.returncode == 0:
            break
        assert proc.returncode == -signal.SIGKILL, err.decode()[-2000:]  # killed, not failed
    assert kills == 10 and proc.returncode == 0
    whole, killed = tmp_path / "whole", tmp_path / "killed"
    rows = _rows(killed)
    assert [r["step"] for r in rows] == list(range(7))  # every line once
    assert rows == _rows(whole)
    a = torch.load(whole / "checkpoints" / "latest.pt", weights_only=False)
    b = torch.load(killed / "checkpoints" / "latest.pt", weights_only=False)
    for key, value in a["actor_critic"].items():
        assert torch.equal(value, b["actor_critic"][key]), key
    for path in (killed / "checkpoints").glob("*.pt"):
        torch.load(path, weights_only=False)  # every checkpoint left is whole
