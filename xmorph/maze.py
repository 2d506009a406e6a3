"""Mazes: grid maps that any registered morphology can be put in.

A maze is declared in YAML (built-ins in the repository's `mazes/` folder, users' in `--maze-dir` or
`$XMORPH_MAZE_PATH`) or by `register_maze(...)`. The map uses gymnasium-robotics' encoding: rows from the top,
``1`` a wall, ``0`` free, ``r`` a start cell, ``g`` a goal cell, ``c`` either. A cell's size in metres belongs to
the body (`Morphology.maze_cell_size`: point 1 m, ant 4 m) unless the maze overrides it per morphology.

Coordinates here are in the shared goal space: maze-cell units, origin at the map centre, x to the right and
y up, which is gymnasium-robotics' metric layout divided by the cell size.
"""

from __future__ import annotations

import math
import os
from collections import deque
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from xmorph.assets import MAZES_DIR
from xmorph.config import list_presets
from xmorph.errors import SpecError
from xmorph.registry import SpecRegistry, read_yaml

PATH_ENV_VAR = "XMORPH_MAZE_PATH"

Cell = tuple[int, int]  # (row i, column j)
_SYMBOLS = {0, 1, "r", "g", "c"}


@dataclass(frozen=True)
class Maze:
    name: str
    map: tuple[tuple[Any, ...], ...]
    title: str = ""
    description: str = ""
    max_episode_steps: Mapping[str, int] = field(default_factory=lambda: {"default": 1000})
    """Time limit per morphology name, with a ``default`` for bodies not listed."""
    cell_size: Mapping[str, float] = field(default_factory=dict)
    """Per-morphology override of the body's own `maze_cell_size`."""
    presets: Mapping[str, Mapping[str, Mapping[str, Any]]] = field(default_factory=dict)
    """Per preset (``cross_body``, ...) and per imitating morphology (with an optional ``default``), the settings
    this maze changes: applied over the preset's own values and under the user's (a slow body in a maze with long
    corridors may want subgoals further ahead)."""
    source: str = "<python>"

    # ---- grid ---------------------------------------------------------------------------------------------
    @property
    def shape(self) -> tuple[int, int]:
        return len(self.map), len(self.map[0])

    def is_free(self, cell: Cell) -> bool:
        i, j = cell
        rows, cols = self.shape
        return 0 <= i < rows and 0 <= j < cols and self.map[i][j] != 1

    @property
    def free_cells(self) -> list[Cell]:
        rows, cols = self.shape
        return [(i, j) for i in range(rows) for j in range(cols) if self.map[i][j] != 1]

    def cells_marked(self, *symbols: str) -> list[Cell]:
        return [c for c in self.free_cells if self.map[c[0]][c[1]] in symbols]

    @property
    def start_cells(self) -> list[Cell]:
        return self.cells_marked("r", "c") or self.free_cells

    @property
    def goal_cells(self) -> list[Cell]:
        return self.cells_marked("g", "c") or self.free_cells

    def gym_map(self) -> list[list[Any]]:
        """The map as gymnasium-robotics' `Maze.make_maze` expects it."""
        return [list(row) for row in self.map]

    # ---- goal-space geometry (cell units) -----------------------------------------------------------------
    def cell_center(self, cell: Cell) -> np.ndarray:
        rows, cols = self.shape
        return np.array([cell[1] + 0.5 - cols / 2.0, rows / 2.0 - (cell[0] + 0.5)])

    def cell_of(self, xy: Sequence[float]) -> Cell:
        rows, cols = self.shape
        return math.floor(rows / 2.0 - xy[1]), math.floor(xy[0] + cols / 2.0)

    def shortest_path(self, start: Cell, goal: Cell) -> list[Cell]:
        """Cells from `start` to `goal` inclusive, 4-connected, by breadth-first search; [] if unreachable."""
        if not (self.is_free(start) and self.is_free(goal)):
            return []
        parent: dict[Cell, Cell | None] = {start: None}
        queue = deque([start])
        while queue:
            cell = queue.popleft()
            if cell == goal:
                path = [cell]
                while parent[path[-1]] is not None:
                    path.append(parent[path[-1]])
                return path[::-1]
            for di, dj in ((1, 0), (-1, 0), (0, 1), (0, -1)):
                nxt = (cell[0] + di, cell[1] + dj)
                if nxt not in parent and self.is_free(nxt):
                    parent[nxt] = cell
                    queue.append(nxt)
        return []

    # ---- per-morphology settings --------------------------------------------------------------------------
    def time_limit(self, morphology: str) -> int:
        return int(self.max_episode_steps.get(morphology, self.max_episode_steps["default"]))

    def cell_size_for(self, morphology) -> float:
        """The side of this maze's cells, in metres, for a `Morphology`: the maze's override, else the body's own."""
        return float(self.cell_size.get(morphology.name, morphology.maze_cell_size))

    def preset_settings(self, preset: str, morphology: str) -> dict[str, Any]:
        """What this maze changes in `preset` for an imitating `morphology` (its own entry, else ``default``)."""
        bodies = self.presets.get(preset, {})
        return dict(bodies.get(morphology, bodies.get("default", {})))

    def summary(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "title": self.title,
            "description": self.description,
            "source": self.source,
            "shape": list(self.shape),
            "start_cells": [list(c) for c in self.start_cells],
            "goal_cells": [list(c) for c in self.goal_cells],
            "max_episode_steps": dict(self.max_episode_steps),
            "cell_size": dict(self.cell_size),
            "presets": {name: {body: dict(values) for body, values in bodies.items()}
                        for name, bodies in self.presets.items()},
            "map": "\n".join("".join({1: "#", 0: ".", "r": "S", "g": "G", "c": "*"}[x] for x in row)
                             for row in self.map),
        }


# --------------------------------------------------------------------------------------------------------------
# Registry
# --------------------------------------------------------------------------------------------------------------

def _load_dir(directory: Path) -> None:
    load_maze_dir(directory)


def _load_file(path: Path) -> None:
    register_maze(path)


REGISTRY: SpecRegistry[Maze] = SpecRegistry("maze", MAZES_DIR, PATH_ENV_VAR, _load_dir, _load_file)


def register_maze(spec: Maze | Mapping[str, Any] | str | os.PathLike | None = None, /, **fields: Any) -> Maze:
    """Register a maze from a `Maze`, a mapping of YAML fields, keyword fields, or a YAML path."""
    if isinstance(spec, (str, os.PathLike)):
        path = Path(spec)
        maze = maze_from_dict(read_yaml(path), source=str(path))
    else:
        if spec is None:
            spec = fields
        maze = spec if isinstance(spec, Maze) else maze_from_dict(dict(spec), source="<python>")
    return REGISTRY.add(maze)


def get_maze(name: str | Maze) -> Maze:
    """The registered maze `name` (a `Maze` is returned as it is); an unknown name raises, listing the known."""
    return name if isinstance(name, Maze) else REGISTRY.get(name)


def list_mazes() -> list[str]:
    """The names of every registered maze, sorted."""
    return REGISTRY.names()


def load_maze_dir(directory: str | os.PathLike) -> list[Maze]:
    directory = REGISTRY.mark_loaded(directory)
    return [register_maze(p) for p in sorted(directory.glob("*.yaml")) + sorted(directory.glob("*.yml"))]


def maze_from_dict(data: dict[str, Any], source: str) -> Maze:
    known = {"name", "map", "title", "description", "max_episode_steps", "cell_size", "presets"}
    for key in data:
        if key not in known:
            raise SpecError(source, key, f"unknown field; known fields: {', '.join(sorted(known))}")
    for key in ("name", "map"):
        if key not in data:
            raise SpecError(source, key, "missing")
    name = data["name"]
    if not isinstance(name, str) or not name.replace("_", "").replace("-", "").isalnum():
        raise SpecError(source, "name", f"must be a word of letters, digits, '_' or '-', got {name!r}")
    grid = data["map"]
    if not (isinstance(grid, list) and grid and all(isinstance(r, list) and r for r in grid)):
        raise SpecError(source, "map", "must be a non-empty list of rows, each a list of 1, 0, r, g or c")
    width = len(grid[0])
    for i, row in enumerate(grid):
        if len(row) != width:
            raise SpecError(source, "map", f"row {i} has {len(row)} cells, row 0 has {width}")
        for j, sym in enumerate(row):
            if sym not in _SYMBOLS or isinstance(sym, bool):
                raise SpecError(source, "map", f"cell ({i}, {j}) is {sym!r}; use 1 (wall), 0, r, g or c")
    for i, row in enumerate(grid):  # gymnasium-robotics' mazes are walled in; an open edge lets a body walk off
        for j, sym in enumerate(row):
            if sym != 1 and (i in (0, len(grid) - 1) or j in (0, width - 1)):
                raise SpecError(source, "map", f"cell ({i}, {j}) is on the map's edge and is {sym!r}: the edge "
                                               f"must be walls (1), or a body can walk off the maze")
    steps = data.get("max_episode_steps", {"default": 1000})
    if isinstance(steps, int):
        steps = {"default": steps}
    if not isinstance(steps, dict) or "default" not in steps or not all(
            isinstance(v, int) and v > 0 for v in steps.values()):
        raise SpecError(source, "max_episode_steps", "must be a positive integer or {morphology: steps, "
                                                     "default: steps}")
    cell_size = data.get("cell_size", {}) or {}
    if not isinstance(cell_size, dict) or not all(isinstance(v, (int, float)) and v > 0
                                                  for v in cell_size.values()):
        raise SpecError(source, "cell_size", "must map morphology names to positive sizes in metres")
    presets = data.get("presets", {}) or {}
    if not isinstance(presets, dict) or not all(isinstance(bodies, dict) and all(isinstance(v, dict)
                                                                                 for v in bodies.values())
                                                for bodies in presets.values()):
        raise SpecError(source, "presets", "must map preset names to morphologies (or default) to settings, e.g. "
                                           "{cross_body: {ant: {subgoal_cells: 0.8}}}")
    unknown = sorted(set(presets) - set(list_presets()))
    if unknown:
        raise SpecError(source, "presets", f"unknown preset {unknown[0]!r}; known: {', '.join(list_presets())}")
    presets = {preset: {body: _resolve_controller(values, preset, body, source) for body, values in bodies.items()}
               for preset, bodies in presets.items()}
    maze = Maze(name=name, map=tuple(tuple(r) for r in grid), title=data.get("title") or _camel(name),
                description=data.get("description", ""), max_episode_steps=steps, cell_size=cell_size,
                presets=presets, source=source)
    if not maze.free_cells:
        raise SpecError(source, "map", "has no free cell")
    if all(s == g for s in maze.start_cells for g in maze.goal_cells):
        # gymnasium-robotics redraws the start until it is away from the goal: this would never end.
        raise SpecError(source, "map", "needs a start cell that differs from a goal cell")
    for s in maze.start_cells:
        if not any(maze.shortest_path(s, g) for g in maze.goal_cells if g != s):
            raise SpecError(source, "map", f"no goal cell can be reached from start cell {s}")
    return maze


def _resolve_controller(values: Mapping[str, Any], preset: str, body: str, source: str) -> dict[str, Any]:
    """A body's preset settings with a `controller` path made absolute: a relative one is read beside the maze's
    YAML (a controller trained for this maze ships with it). A missing file is refused here, at registration."""
    values = dict(values)
    path = values.get("controller")
    if isinstance(path, str) and path != "auto":
        resolved = Path(path)
        if not resolved.is_absolute() and not source.startswith("<"):
            resolved = Path(source).parent / resolved
        if not resolved.is_file():
            raise SpecError(source, "presets", f"{preset}.{body}.controller: {resolved}: no such file")
        values["controller"] = str(resolved)
    return values


def _camel(name: str) -> str:
    return "".join(part.capitalize() for part in name.replace("-", "_").split("_"))
