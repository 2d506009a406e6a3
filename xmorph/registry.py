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
        self.listeners: list[Callable[[str], None]] = []
        """Called with a spec's name once it is registered (`xmorph.registration` adds the Gymnasium ids)."""
        self._loaded: set[Path] = set()
        self._loading = False

    def mark_loaded(self, directory: str | os.PathLike) -> Path:
        """Resolve a folder about to be loaded and remember it (so it is loaded once)."""
        path = Path(directory).resolve()
        if not path.is_dir():
            raise XmorphError(f"{self.kind} folder {path} does not exist")
        self._loaded.add(path)
        return path

    def user_dirs(self) -> list[Path]:
        """The folders besides the built-in one whose YAML files registered the specs held now (loaded by a
        `--*-dir` option, the environment variable or a call), for processes that must see the same specs (a
        suite's Ray workers). A folder whose files failed to load registered nothing and is left out."""
        builtin = self.builtin_dir.resolve()
        folders = {Path(spec.source).resolve().parent for spec in self.specs.values()  # type: ignore[attr-defined]
                   if not spec.source.startswith("<")}  # type: ignore[attr-defined]
        return sorted(d for d in folders if d != builtin)

    def ensure_loaded(self) -> None:
        if self._loading:  # a spec registered while a folder loads asks again: finish the folders in order
            return
        dirs = [self.builtin_dir] + [Path(p) for p in os.environ.get(self.env_var, "").split(os.pathsep) if p]
        self._loading = True
        try:
            for d in dirs:
                if d.resolve() not in self._loaded:
                    self._load_dir(d)
        finally:
            self._loading = False

    def add(self, spec: T) -> T:
        self.specs[spec.name] = spec  # type: ignore[attr-defined]
        for listener in self.listeners:
            listener(spec.name)  # type: ignore[attr-defined]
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
