"""xmorph installs from a wheel and runs from any folder: bodies, mazes, experts, controllers and presets are
package data, read through `xmorph.assets`, never relative to a clone."""

from __future__ import annotations

import os
import subprocess
import sys
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_a_wheel_installed_outside_the_clone_lists_bodies_and_trains(tmp_path):
    wheels = tmp_path / "wheels"
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q", "-w",
                    str(wheels), str(ROOT)], check=True, capture_output=True, timeout=300)
    wheel, = wheels.glob("xmorph-*.whl")
    names = zipfile.ZipFile(wheel).namelist()
    for asset in ("assets/morphologies/ant.yaml", "assets/mazes/umaze.yaml", "assets/experts/ant/expert.zip",
                  "assets/morphologies/ant/controller.pt", "assets/mazes/large/ant/controller.pt",
                  "assets/presets/cross_body.yaml", "py.typed"):
        assert f"xmorph/{asset}" in names, asset
    site = tmp_path / "site"
    subprocess.run([sys.executable, "-m", "pip", "install", "--no-deps", "-q", "--target", str(site), str(wheel)],
                   check=True, capture_output=True, timeout=300)
    elsewhere = tmp_path / "user"
    elsewhere.mkdir()
    env = {**os.environ, "PYTHONPATH": str(site), "XMORPH_CACHE": str(tmp_path / "cache")}

    def xmorph(*argv: str) -> str:
        proc = subprocess.run([sys.executable, "-m", "xmorph.cli", *argv], cwd=elsewhere, env=env,
                              capture_output=True, text=True, timeout=600)
        assert proc.returncode == 0, proc.stderr[-2000:]
        return proc.stdout

    where = subprocess.run([sys.executable, "-c", "import xmorph; print(xmorph.__file__)"], cwd=elsewhere, env=env,
                           capture_output=True, text=True, check=True).stdout
    assert where.startswith(str(site)), where  # the installed copy, not the clone
    listed = xmorph("morphologies", "list")
    assert "ant" in listed and "heavy_swimmer" in listed
    out = xmorph("train", "--expert", "point", "--imitator", "point", "--iterations", "1", "--num-demos", "2",
                 "--name", "r", "--set", "explore_steps=200", "--set", "steps_per_iteration=128",
                 "--set", "predictor_epochs=1", "--set", "inverse_pretrain_updates=5", "--set", "pretrain_updates=5",
                 "--set", "eval_episodes=1", "--set", "hidden=[16]")
    assert "iteration 1" in out and (elsewhere / "runs" / "r" / "checkpoints" / "latest.pt").is_file()
