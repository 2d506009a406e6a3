"""What the morphology and maze registries share: named specs, loaded lazily from a built-in folder and the
folders (or single YAML files) in an environment variable, plus YAML reading with errors that name the file."""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path
from typing import Any, Generic, TypeVar

import yaml

from xmorph.errors import UnknownNameError, XmorphError

T = TypeVar("T")


class SpecRegistry(Generic[T]):
    def __init__(self, kind: str, builtin_dir: Path, env_var: str, load_dir: Callable[[Path], Any],
                 load_file: Callable[[Path], Any]):
        self.kind, self.builtin_dir, self.env_var = kind, builtin_dir, env_var
        self._load_dir, self._load_file = load_dir, load_file
        """Register every YAML of a folder; register one YAML file."""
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

    def user_sources(self) -> list[Path]:
        """Where the specs held now came from, besides the built-in folder, for processes that must see the same
        specs (a suite's Ray workers, through the environment variable): each folder that was loaded whole (a
        `--*-dir` option, the environment variable, a folder call) and each YAML file registered on its own,
        not its folder, whose other files this process never read. In the order they were registered, so a
        base comes before the bodies built on it. A folder whose files failed to load registered nothing and is
        left out."""
        builtin = self.builtin_dir.resolve()
        sources: list[Path] = []
        for spec in self.specs.values():
            if spec.source.startswith("<"):  # type: ignore[attr-defined]
                continue  # registered by a Python call: no file to hand on
            path = Path(spec.source).resolve()  # type: ignore[attr-defined]
            source = path.parent if path.parent in self._loaded else path
            if source != builtin and source not in sources:
                sources.append(source)
        return sources

    def ensure_loaded(self) -> None:
        if self._loading:  # a spec registered while a folder loads asks again: finish the folders in order
            return
        paths = [self.builtin_dir] + [Path(p) for p in os.environ.get(self.env_var, "").split(os.pathsep) if p]
        self._loading = True
        try:
            for path in paths:
                if path.resolve() in self._loaded:
                    continue
                if path.is_file():  # one YAML, remembered as a folder is, so that it is loaded once
                    self._loaded.add(path.resolve())
                    self._load_file(path)
                else:
                    self._load_dir(path)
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
