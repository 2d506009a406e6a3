"""Every method by name, as the command line, suites and sweeps name them."""

from __future__ import annotations

import dataclasses
import difflib
from collections.abc import Iterable, Mapping
from typing import Any

from xmorph.baselines.airl import AIRL
from xmorph.baselines.bc import BC
from xmorph.baselines.dense_ppo import PPO
from xmorph.baselines.gail import GAIL, BCGAIL
from xmorph.config import ConfigError
from xmorph.controller import GoalController
from xmorph.errors import UnknownNameError
from xmorph.rl.algorithm import Algorithm
from xmorph.sail.algorithm import SAIL

METHODS: dict[str, type[Algorithm]] = {"sail": SAIL, "bc": BC, "gail": GAIL, "bc_gail": BCGAIL, "airl": AIRL,
                                       "ppo": PPO, "controller": GoalController}
"""The imitation methods of the paper's tables, plain PPO on a maze's dense reward, and a body's controller."""


def method_class(name: str) -> type[Algorithm]:
    try:
        return METHODS[name]
    except KeyError:
        raise UnknownNameError("method", name, METHODS) from None


def config_fields(name: str) -> set[str]:
    """The config fields of a method (nested ones as ``ppo.NAME``)."""
    cls = method_class(name).config_class
    out = set()
    for f in dataclasses.fields(cls):
        out.add(f.name)
        if dataclasses.is_dataclass(f.default_factory() if f.default_factory is not dataclasses.MISSING else None):
            out |= {f"{f.name}.{g.name}" for g in dataclasses.fields(f.default_factory())}
    return out


def for_method(name: str, values: Mapping[str, Any]) -> dict[str, Any]:
    """The part of `values` (fields set for several methods at once) that the method's config has."""
    fields = config_fields(name)
    out: dict[str, Any] = {}
    for key, value in values.items():
        if isinstance(value, Mapping) and any(f.startswith(f"{key}.") for f in fields):
            out[key] = {k: v for k, v in value.items() if f"{key}.{k}" in fields}
        elif key in fields:
            out[key] = value
    return out


def check_fields(values: Mapping[str, Any], methods: Iterable[str], flag: str = "--set") -> None:
    """Every field in `values` belongs to at least one of the methods' configs; else a did-you-mean error."""
    methods = list(methods)
    known = set().union(*(config_fields(m) for m in methods))
    for key, value in values.items():
        names = [f"{key}.{k}" for k in value] if isinstance(value, Mapping) else [key]
        for name in names:
            if name not in known:
                close = difflib.get_close_matches(name, sorted(known), n=1)
                hint = f"; did you mean {close[0]!r}?" if close else ""
                raise ConfigError(f"{flag} {name}: not a field of {' / '.join(methods)}{hint}")
