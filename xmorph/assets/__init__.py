"""What xmorph ships as package data: built-in bodies and mazes, trained experts and controllers, presets and the
paper's reference numbers. Read through these paths (``importlib.resources``), never relative to a clone, so a
wheel installed anywhere finds them."""

from __future__ import annotations

from importlib.resources import files
from pathlib import Path

ROOT = Path(str(files(__name__)))
MORPHOLOGIES_DIR = ROOT / "morphologies"
"""Built-in morphology YAMLs; a body's shipped controller is ``<name>/controller.pt`` beside them."""
MAZES_DIR = ROOT / "mazes"
EXPERTS_DIR = ROOT / "experts"
"""Trained experts of the standard tasks: ``<body>/expert.zip`` and ``expert.json``."""
PRESETS_DIR = ROOT / "presets"
"""Named config presets (`xmorph.config.load_preset`)."""
EXPERIMENTS_DIR = ROOT / "experiments"
"""Named experiments (`xmorph suite NAME`): cells of methods x bodies x mazes x seeds, as YAML."""
REFERENCE_DIR = ROOT / "reference"
"""The paper's reported numbers, beside which tables print ours."""
