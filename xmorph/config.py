"""Run configs: dataclasses with one way to set a field, everywhere.

Every method's config (`SAILConfig`, `AdversarialConfig`, ...) is a dataclass deriving from `Config`. A field is
set the same way from Python keywords, a ``--set NAME=VALUE`` on the command line, a preset YAML and a sweep
grid: `Config.from_dict(data, strict=True)` checks every name against the dataclass (an unknown one is an error
with a did-you-mean) and every value against the field's type. A run folder's ``config.yaml`` is read back with
`strict=False`, so a folder written by an older xmorph still resumes (fields it lacks take their defaults).

Presets are named YAML files of field values shipped in ``xmorph/assets/presets/`` (`load_preset`).
"""

from __future__ import annotations

import dataclasses
import difflib
import os
import re
import types
import typing
from collections.abc import Iterable, Mapping
from typing import Any, ClassVar

import yaml

from xmorph.assets import PRESETS_DIR
from xmorph.errors import XmorphError
from xmorph.registry import read_yaml


class ConfigError(XmorphError):
    """A config field that does not exist, or a value of the wrong type."""


class Config:
    """`to_dict` / `from_dict` / `replace` for the run config dataclasses."""

    bounds: ClassVar[Mapping[str, str]] = {}
    """The allowed range of each of the class's own numeric fields ('>= 0', '> 0', '>= 1', or an interval such
    as '(0, 1]'), checked on every config built; a list field's every item is checked, None always passes.
    Subclasses list their own fields (an unannotated class attribute, so not a dataclass field)."""

    def __post_init__(self):
        """Checks of a config's values; each config calls its bases' (a chain through `super()`), which ends
        here with every class's `bounds`."""
        for cls in type(self).__mro__:
            for name, bound in vars(cls).get("bounds", {}).items():
                value = getattr(self, name)
                several = isinstance(value, (list, tuple))
                for item in value if several else [value]:
                    if item is not None and not within(item, bound):
                        shown = bound if bound[0] in "<>" else f"in {bound}"
                        raise ConfigError(f"{name}{': each item' if several else ''} must be {shown}, got "
                                          f"{_plain(value)}")

    def to_dict(self) -> dict[str, Any]:
        """The config as plain YAML-friendly data (tuples become lists, nested configs mappings)."""
        return _plain(dataclasses.asdict(self))  # type: ignore[call-overload]

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], strict: bool = True):
        """A config from a mapping of field values; nested configs (``ppo``) may be partial mappings, which
        set only their own fields over the nested config's defaults. `strict` refuses unknown names."""
        return _build(cls, data, strict, where="")

    def replace(self, **overrides: Any):
        """A copy with `overrides` (checked as `from_dict` checks them); nested mappings update nested configs."""
        return type(self).from_dict(merge(self.to_dict(), overrides))


def within(value: float, bound: str) -> bool:
    """Whether `value` lies in `bound`: '>= x', '> x', '<= x', '< x', or an interval '[a, b]', '(a, b]', ...
    NaN lies in none."""
    interval = re.fullmatch(r"([\[(])\s*(\S+?)\s*,\s*(\S+?)\s*([\])])", bound)
    if interval:
        low, high = float(interval[2]), float(interval[3])
        above = value > low if interval[1] == "(" else value >= low
        return above and (value < high if interval[4] == ")" else value <= high)
    op, limit = bound.split()
    return {">=": value >= float(limit), ">": value > float(limit), "<=": value <= float(limit),
            "<": value < float(limit)}[op]


def merge(base: Mapping[str, Any], overrides: Mapping[str, Any]) -> dict[str, Any]:
    """`base` updated by `overrides`, nested mappings merged key by key."""
    out = dict(base)
    for key, value in overrides.items():
        if isinstance(value, Mapping) and isinstance(out.get(key), Mapping):
            out[key] = merge(out[key], value)
        else:
            out[key] = value
    return out


def parse_assignments(items: Iterable[str], flag: str = "--set") -> dict[str, Any]:
    """``NAME=VALUE`` strings as a flat mapping, the values parsed as YAML (numbers, lists, booleans, null)."""
    flat: dict[str, Any] = {}
    for item in items:
        if "=" not in item:
            raise ConfigError(f"{flag} {item}: expected NAME=VALUE")
        key, value = item.split("=", 1)
        flat[key.strip()] = yaml_value(value)
    return flat


def parse_overrides(items: Iterable[str], flag: str = "--set") -> dict[str, Any]:
    """``NAME=VALUE`` strings as a mapping (`parse_assignments`); a dotted NAME (``ppo.target_kl``) sets a field
    of a nested config."""
    return unflatten(parse_assignments(items, flag), flag)


def unflatten(values: Mapping[str, Any], flag: str = "--set") -> dict[str, Any]:
    """Dotted names as nested mappings: ``{"ppo.target_kl": 0.02}`` as ``{"ppo": {"target_kl": 0.02}}``,
    merged with the nested ones already there."""
    out: dict[str, Any] = {}
    for key, value in values.items():
        *parents, name = str(key).split(".")
        node = out
        for parent in parents:
            node = node.setdefault(parent, {})
            if not isinstance(node, dict):
                raise ConfigError(f"{flag} {key}: {parent} is set to a value and also has fields")
        node[name] = merge(node[name], value) if isinstance(node.get(name), dict) and isinstance(value, Mapping) \
            else value
    return out


def yaml_value(text: str) -> Any:
    """`text` parsed as YAML, except that a number YAML 1.1 leaves a string (``1e-4``, no dot) is a float."""
    try:
        value = yaml.safe_load(text)
    except yaml.YAMLError:
        return text
    if isinstance(value, str) and re.fullmatch(r"[-+]?(\d+\.?\d*|\.\d+)[eE][-+]?\d+", value.strip()):
        return float(value)
    return value


def list_presets() -> list[str]:
    return sorted(p.stem for p in PRESETS_DIR.glob("*.yaml"))


def load_preset(name: str) -> dict[str, Any]:
    """The field values of the preset `name` (``xmorph/assets/presets/<name>.yaml``, its `fields` mapping)."""
    path = PRESETS_DIR / f"{name}.yaml"
    if not path.is_file():
        raise ConfigError(f"unknown preset {name!r}; known: {', '.join(list_presets())}")
    fields = read_yaml(path).get("fields") or {}
    if not isinstance(fields, dict):
        raise ConfigError(f"{path}: 'fields' must be a mapping of config fields")
    return fields


def _build(cls: type, data: Mapping[str, Any], strict: bool, where: str):
    if not isinstance(data, Mapping):
        raise ConfigError(f"{where.rstrip('.') or cls.__name__}: expected a mapping of fields, got {data!r}")
    fields = {f.name: f for f in dataclasses.fields(cls)}
    hints = typing.get_type_hints(cls)
    kwargs = {}
    for name, value in data.items():
        if name not in fields:
            if strict:
                raise ConfigError(_unknown(cls, where + str(name), name, fields))
            continue
        kwargs[name] = _check(hints[name], value, fields[name], strict, where + name)
    try:
        return cls(**kwargs)
    except ConfigError as exc:  # a nested config's check names its field as the user wrote it: ppo.lr
        if where:
            raise ConfigError(f"{where}{exc}") from None
        raise
    except XmorphError:
        raise
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"{cls.__name__}: {exc}") from None


def _unknown(cls: type, shown: str, name: str, fields: Mapping[str, Any]) -> str:
    close = difflib.get_close_matches(str(name), list(fields), n=1)
    hint = f"; did you mean {close[0]!r}?" if close else f"; known: {', '.join(sorted(fields))}"
    return f"{shown}: not a field of {cls.__name__}{hint}"


def _check(hint: Any, value: Any, field: dataclasses.Field, strict: bool, shown: str) -> Any:
    """`value` as the field's type wants it (a list for a tuple, an int for a float), or a `ConfigError`."""
    if dataclasses.is_dataclass(hint):
        if isinstance(value, hint):
            return value
        default = field.default_factory() if field.default_factory is not dataclasses.MISSING else hint()
        return _build(hint, merge(default.to_dict(), value) if isinstance(value, Mapping) else value, strict,
                      shown + ".")
    options = _options(hint)
    if value is None:
        if type(None) in options:
            return None
        raise ConfigError(f"{shown}: must be {_describe(options)}, got null")
    for option in options:
        converted = _as(option, value)
        if converted is not _NO:
            return converted
    raise ConfigError(f"{shown}: must be {_describe(options)}, got {value!r}")


_NO = object()


def _options(hint: Any) -> list[Any]:
    if typing.get_origin(hint) in (typing.Union, types.UnionType):
        return list(typing.get_args(hint))
    return [hint]


def _as(option: Any, value: Any) -> Any:
    origin = typing.get_origin(option)
    if option is Any:
        return value
    if option is bool:
        return value if isinstance(value, bool) else _NO
    if option is int:
        return value if isinstance(value, int) and not isinstance(value, bool) else _NO
    if option is float:
        ok = isinstance(value, (int, float)) and not isinstance(value, bool)
        return float(value) if ok else _NO
    if option is str:
        if isinstance(value, os.PathLike):  # a path given for a file field (demos, controller)
            return os.fspath(value)
        return value if isinstance(value, str) else _NO
    if origin is tuple:
        if not isinstance(value, (list, tuple)):
            return _NO
        (item, *_rest) = typing.get_args(option) or (Any,)
        items = [_as(item, v) for v in value]
        return _NO if any(v is _NO for v in items) else tuple(items)
    if origin is dict or option is dict:
        return dict(value) if isinstance(value, Mapping) else _NO
    if option is type(None):
        return _NO
    return value


def _describe(options: list[Any]) -> str:
    names = {bool: "true or false", int: "an integer", float: "a number", str: "a string",
             type(None): "null"}
    out = []
    for option in options:
        if typing.get_origin(option) is tuple:
            item = (typing.get_args(option) or (Any,))[0]
            plural = {int: "integers", float: "numbers", str: "strings"}.get(item, "values")
            out.append(f"a list of {plural}")
        else:
            out.append(names.get(option, getattr(option, "__name__", str(option))))
    return " or ".join(out)


def _plain(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return value
