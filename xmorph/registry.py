"""What the morphology and maze registries share: named specs, loaded lazily from a built-in folder and the
folders in an environment variable, plus YAML reading with errors that name the file."""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path
from typing import Any, Generic, TypeVar

import yaml

from xmorph.errors import UnknownNameError, XmorphError

T = TypeVar("T")


class SpecRegistry(Generic[T]):
    def __init__(self, kind: str, builtin_dir: Path, env_var: str, load_dir: Callable[[Path], Any]):
        self.kind, self.builtin_dir, self.env_var = kind, builtin_dir, env_var
        self._load_dir = load_dir
        self.specs: dict[str, T] = {}
        self._loaded: set[Path] = set()

    def mark_loaded(self, directory: str | os.PathLike) -> Path:
        """Resolve a folder about to be loaded and remember it (so it is loaded once)."""
        path = Path(directory).resolve()
        if not path.is_dir():
            raise XmorphError(f"{self.kind} folder {path} does not exist")
        self._loaded.add(path)
        return path

    def ensure_loaded(self) -> None:
        dirs = [self.builtin_dir] + [Path(p) for p in os.environ.get(self.env_var, "").split(os.pathsep) if p]
        for d in dirs:
            if d.resolve() not in self._loaded:
                self._load_dir(d)

    def add(self, spec: T) -> T:
        self.specs[spec.name] = spec  # type: ignore[attr-defined]
        return spec

    def get(self, name: str) -> T:
        self.ensure_loaded()
        try:
            return self.specs[name]
        except KeyError:
            raise UnknownNameError(self.kind, name, self.specs) from None

    def names(self) -> list[str]:
        self.ensure_loaded()
        return sorted(self.specs)


def read_yaml(path: Path) -> dict[str, Any]:
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" line {mark.line + 1}" if mark else ""
        raise XmorphError(f"{path}:{where} is not valid YAML ({getattr(exc, 'problem', exc)})") from None
    except OSError as exc:
        raise XmorphError(f"{path}: cannot read ({exc.strerror})") from None
    if not isinstance(data, dict):
        raise XmorphError(f"{path}: expected a mapping of fields at the top level")
    return data
