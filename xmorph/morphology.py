"""Morphologies: a body (an MJCF model), how it is simulated, and how its state maps onto the shared goal space.

A morphology is declared in a YAML file (built-ins live in the repository's `morphologies/` folder), in a user
folder named by `--morphology-dir` or `$XMORPH_MORPHOLOGY_PATH`, or by one call to `register_morphology`.
Variants of a body are *modifiers* on a base, applied to a real MJCF object model (dm_control's `mjcf`), never
copied XML::

    name: long_leg_ant
    base: ant
    modify:
      length: {front_left_leg: 1.3, front_right_leg: 1.3, back_leg: 1.3, right_back_leg: 1.3}

Modifiers are multipliers. Each takes one number (the whole body) or a mapping from names to numbers:

- ``density``: geom densities, per named body this scales the geoms of that body's subtree.
- ``mass``: everything that sets mass (densities, explicit geom masses, explicit inertials), per body subtree.
- ``gear``: actuator gears, per actuator name or per the name of the joint it drives.
- ``length``: a limb's length, per body: every position in the named body's subtree is scaled about the body's
  own origin (geom ``fromto``/``pos``, child bodies, joints, sites), so the limb stays attached and its segments
  stay connected; radii are kept. The whole-body form scales every limb of the root body.
- ``segment_length``: one segment's length, per body: the body's own geoms and the attachment points of its
  children are scaled, the children themselves are not (the paper's disabled swimmer shortens one segment).
"""

from __future__ import annotations

import copy
import dataclasses
import importlib
import inspect
import math
import os
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
from dm_control import mjcf

from xmorph.assets import MORPHOLOGIES_DIR
from xmorph.errors import SpecError, UnknownNameError, XmorphError
from xmorph.registry import SpecRegistry, read_yaml

#: The built-in morphology folder of this repository (an editable install keeps it next to the package).
#: Extra folders to load, separated by os.pathsep.
PATH_ENV_VAR = "XMORPH_MORPHOLOGY_PATH"

MODIFIER_KINDS = ("density", "mass", "gear", "length", "segment_length")
_DEFAULT_DENSITY = 1000.0  # MuJoCo's own default geom density


class MJCFCompileError(XmorphError):
    """The body's MJCF does not compile in MuJoCo."""


# --------------------------------------------------------------------------------------------------------------
# The specification
# --------------------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Morphology:
    """A registered body. Build its MJCF with `mjcf_model()`, its compiled model with `compile()`."""

    name: str
    mjcf: str
    """The body's MJCF: ``package:relative/path.xml`` inside an installed Python package, or a file path
    (relative paths are relative to the YAML file that declared it)."""
    env: str = "xmorph.bodies:BodyEnv"
    """The Gymnasium MuJoCo env class that simulates the bare body (``module:Class``); it must accept
    ``xml_file=``. Ant uses Gymnasium's own `AntEnv` so that its physics match AntMaze's."""
    env_kwargs: Mapping[str, Any] = field(default_factory=dict)
    frame_skip: int = 1
    """Physics steps per control step; control period = MJCF timestep * frame_skip."""
    goal_index: tuple[int, int] = (0, 1)
    """Which entries of the body env's observation are the root's x and y (in metres)."""
    goal_in_observation: bool = True
    """Keep x, y in the policy observation (PointMaze does) or drop them (AntMaze does)."""
    root_joint: str | None = None
    """The joint whose first two qpos entries place the body in the maze (free joint, or x slide joint)."""
    maze_cell_size: float = 1.0
    """Metres per maze cell when this body runs a maze (PointMaze: 1, AntMaze: 4)."""
    maze_wall_height: float = 0.5
    """Wall height in cells, as gymnasium-robotics' `maze_height`."""
    upright_body: str | None = None
    """If set, the episode ends as a failure when this body's z axis points below `min_upright` (a flip)."""
    min_upright: float = 0.0
    task: str | None = None
    """The body's standard Gymnasium task (e.g. ``Ant-v5``): `xmorph.make_task_env` runs it on this body's
    compiled XML, ``gym.make(task, xml_file=...)``; the dynamics-mismatch suite uses it."""
    task_state_dims: int | None = None
    """How many leading entries of the task's observation are the body's state (what SAIL's critic, state
    predictor and inverse model and the GAIL/AIRL discriminators compare); None: all of them. Ant-v5 observes
    27 entries of qpos and qvel and then 78 contact forces, which are not state: they follow from state and
    action and scale with the body's mass, so a critic on them separates a heavy ant from the expert whatever it
    does. The paper's Ant-v2 under mujoco-py 2 observed them as zeros (openai/gym#1636, #2593)."""
    modify: Mapping[str, Any] = field(default_factory=dict)
    base: str | None = None
    description: str = ""
    source: str = "<python>"
    """Where the spec came from (a YAML path or ``<python>``), for error messages."""

    # ---- MJCF ---------------------------------------------------------------------------------------------
    def mjcf_path(self) -> Path:
        return resolve_mjcf_path(self.mjcf, self.source)

    def mjcf_model(self) -> mjcf.RootElement:
        """A fresh MJCF object model of the body with the modifiers applied."""
        path = self.mjcf_path()
        try:
            model = mjcf.from_path(str(path))
        except Exception as exc:  # mjcf raises a variety of parser errors
            raise MJCFCompileError(f"morphology {self.name!r}: cannot parse MJCF {path}: {exc}") from exc
        apply_modifiers(model, self.modify, source=self.source)
        return model

    def compile(self) -> mujoco.MjModel:
        """The compiled MuJoCo model of the modified body."""
        return compile_mjcf(self.mjcf_model(), what=f"morphology {self.name!r}")

    def write_xml(self, directory: str | os.PathLike, filename: str | None = None) -> Path:
        """Write the modified body (with its assets) to `directory`; returns the XML path.

        Gymnasium's own tasks take the result, e.g. ``gym.make("Ant-v5", xml_file=str(path))``.
        """
        model = self.mjcf_model()
        compile_mjcf(model, what=f"morphology {self.name!r}")  # a clear error here, not deep inside an env
        filename = filename or f"{self.name}.xml"
        mjcf.export_with_assets(model, str(directory), out_file_name=filename)
        return Path(directory) / filename

    @property
    def control_dt(self) -> float:
        return float(self.compile().opt.timestep) * self.frame_skip

    def env_class(self) -> type:
        return import_object(self.env, f"{self.source}: field 'env'")

    def uprightness(self, model: mujoco.MjModel, data: mujoco.MjData) -> Callable[[], float] | None:
        """``uprightness()`` for a simulation of this body, or None when it names no `upright` body: the z
        component of that body's z axis in world coordinates (1 upright, 0 on its side, < 0 flipped)."""
        if not self.upright_body:
            return None
        part = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, self.upright_body)
        if part < 0:
            raise XmorphError(f"morphology {self.name!r}: its upright body {self.upright_body!r} is not in its "
                              f"simulated model")
        return lambda: float(data.xmat[part, 8])

    def upside_down_test(self, model: mujoco.MjModel, data: mujoco.MjData) -> Callable[[], bool] | None:
        """``upside_down()`` for a simulation of this body, or None when it names no `upright` body:
        `uprightness` below `min_upright`."""
        upright = self.uprightness(model, data)
        if upright is None:
            return None
        return lambda: upright() < self.min_upright

    def make_body_env(self, xml_file: str, render_mode: str | None = None, **kwargs: Any):
        """Instantiate the bare-body env on a given XML (which may contain a maze around the body)."""
        cls = self.env_class()
        params = inspect.signature(cls.__init__).parameters
        kw: dict[str, Any] = dict(self.env_kwargs)
        kw.update(kwargs)
        if "frame_skip" in params:
            kw.setdefault("frame_skip", self.frame_skip)
        env = cls(xml_file=xml_file, render_mode=render_mode, **kw)
        if getattr(env, "frame_skip", self.frame_skip) != self.frame_skip:
            raise SpecError(self.source, "frame_skip", f"{self.env} runs at frame_skip {env.frame_skip}, "
                                                       f"the spec says {self.frame_skip}")
        return env

    def state_dims(self, obs_dim: int) -> int:
        """How many leading entries of its standard task's `obs_dim`-entry observation are the body's state
        (`task_state_dims`, default all of them)."""
        dims = self.task_state_dims or obs_dim
        if dims > obs_dim:
            raise XmorphError(f"morphology {self.name!r}: task_state_dims {dims} is more than the {obs_dim} "
                              f"entries its task {self.task} observes")
        return dims

    def summary(self) -> dict[str, Any]:
        """A plain-data description for `xmorph morphologies show`."""
        model = self.compile()
        return {
            "name": self.name,
            "description": self.description,
            "source": self.source,
            "base": self.base,
            "mjcf": str(self.mjcf_path()),
            "env": self.env,
            "frame_skip": self.frame_skip,
            "control_dt": float(model.opt.timestep) * self.frame_skip,
            "control_hz": 1.0 / (float(model.opt.timestep) * self.frame_skip),
            "action_dim": int(model.nu),
            "total_mass": float(model.body_mass.sum()),
            "goal_index": list(self.goal_index),
            "maze_cell_size": self.maze_cell_size,
            "task": self.task,
            "task_state_dims": self.task_state_dims,
            "modify": dict(self.modify),
        }


# --------------------------------------------------------------------------------------------------------------
# Registry (shaped like gymnasium.register / gymnasium.make)
# --------------------------------------------------------------------------------------------------------------

def _load_dir(directory: Path) -> None:
    load_morphology_dir(directory)


def _load_file(path: Path) -> None:
    _register_yaml(path)


REGISTRY: SpecRegistry[Morphology] = SpecRegistry("morphology", MORPHOLOGIES_DIR, PATH_ENV_VAR, _load_dir,
                                                  _load_file)


def register_morphology(spec: Morphology | Mapping[str, Any] | str | os.PathLike | None = None, /,
                        **fields: Any) -> Morphology:
    """Register a morphology from a `Morphology`, a mapping of YAML fields, keyword fields, or a YAML path.

    ``register_morphology(name="long_ant", base="ant", modify={"length": 1.3})`` is the one-call form.
    Registering a name again replaces it. Gymnasium maze ids for the new body are registered as well.
    """
    if isinstance(spec, (str, os.PathLike)):
        return _register_yaml(Path(spec))
    if spec is None:
        spec = fields
    elif fields:
        raise TypeError("pass either a spec or keyword fields, not both")
    morph = spec if isinstance(spec, Morphology) else morphology_from_dict(dict(spec), source="<python>")
    return REGISTRY.add(morph)


def get_morphology(name: str | Morphology) -> Morphology:
    """The registered morphology `name` (a `Morphology` is returned as it is); an unknown name raises."""
    return name if isinstance(name, Morphology) else REGISTRY.get(name)


def list_morphologies() -> list[str]:
    """The names of every registered morphology, sorted."""
    return REGISTRY.names()


def load_morphology_dir(directory: str | os.PathLike) -> list[Morphology]:
    """Register every ``*.yaml`` in a folder (bases first, whatever the file order)."""
    directory = REGISTRY.mark_loaded(directory)
    raw = {}
    for path in sorted(directory.glob("*.yaml")) + sorted(directory.glob("*.yml")):
        data = read_yaml(path)
        raw[_require(data, "name", str(path))] = (data, path)
    registered = []
    pending = dict(raw)
    while pending:  # a base defined in the same folder is registered before the bodies built on it
        ready = [n for n, (d, _) in pending.items() if d.get("base") not in pending]
        if not ready:
            name, (data, path) = next(iter(pending.items()))
            raise SpecError(str(path), "base", f"circular base reference through {data.get('base')!r}")
        for name in ready:
            data, path = pending.pop(name)
            registered.append(register_morphology(morphology_from_dict(data, source=str(path))))
    return registered


def _register_yaml(path: Path) -> Morphology:
    return register_morphology(morphology_from_dict(read_yaml(path), source=str(path)))


# --------------------------------------------------------------------------------------------------------------
# Parsing
# --------------------------------------------------------------------------------------------------------------

_FIELDS = {f.name for f in dataclasses.fields(Morphology)}


def morphology_from_dict(data: dict[str, Any], source: str) -> Morphology:
    """Validate YAML fields and resolve `base:` inheritance (fields override, modifiers multiply)."""
    data = dict(data)
    unknown = sorted(set(data) - _FIELDS - {"goal", "maze", "upright"})
    if unknown:
        raise SpecError(source, unknown[0], f"unknown field; known fields: {', '.join(sorted(_FIELDS))}")
    name = _require(data, "name", source)
    if not isinstance(name, str) or not name.replace("_", "").replace("-", "").isalnum():
        raise SpecError(source, "name", f"must be a word of letters, digits, '_' or '-', got {name!r}")
    # Nested YAML groups are a friendlier spelling of flat fields.
    nested = {"goal": {"index": "goal_index", "in_observation": "goal_in_observation"},
              "maze": {"cell_size": "maze_cell_size", "wall_height": "maze_wall_height"},
              "upright": {"body": "upright_body", "min": "min_upright"}}
    for group, mapping in nested.items():
        if group in data:
            sub = data.pop(group)
            if not isinstance(sub, dict):
                raise SpecError(source, group, f"must be a mapping, got {sub!r}")
            for key, value in sub.items():
                if key not in mapping:
                    raise SpecError(source, f"{group}.{key}", f"unknown field; known: {', '.join(mapping)}")
                data[mapping[key]] = value

    base_name = data.get("base")
    if base_name is not None:
        if base_name not in REGISTRY.specs:
            REGISTRY.ensure_loaded()
        base = REGISTRY.specs.get(base_name)
        if base is None:
            raise SpecError(source, "base", str(UnknownNameError("morphology", base_name, REGISTRY.specs)))
        merged = {f.name: getattr(base, f.name) for f in dataclasses.fields(Morphology)}
        merged["modify"] = compose_modifiers(base.modify, data.pop("modify", {}) or {}, source)
        merged["description"] = ""
        if "mjcf" not in data:  # keep the base's file resolvable from the base's own folder
            merged["mjcf"] = str(base.mjcf_path())
        merged.update(data)
        data = merged
    if "mjcf" not in data:
        raise SpecError(source, "mjcf", "missing (an MJCF file, or `base:` another morphology)")
    data["source"] = source

    # Types and values.
    numbers = {"frame_skip": ("frame_skip", int), "maze_cell_size": ("maze.cell_size", float),
               "maze_wall_height": ("maze.wall_height", float), "min_upright": ("upright.min", float)}
    for key, (shown, kind) in numbers.items():
        if key in data:
            try:
                data[key] = kind(data[key])
            except (TypeError, ValueError):
                raise SpecError(source, shown, f"must be a number, got {data[key]!r}") from None
    if data.get("frame_skip", 1) < 1:
        raise SpecError(source, "frame_skip", "must be >= 1")
    dims = data.get("task_state_dims")
    if dims is not None and (isinstance(dims, bool) or not isinstance(dims, int) or dims < 1):
        raise SpecError(source, "task_state_dims", f"must be a whole number >= 1 (or left out: the whole "
                                                   f"observation), got {dims!r}")
    if data.get("maze_cell_size", 1.0) <= 0:
        raise SpecError(source, "maze.cell_size", "must be > 0")
    gi = data.get("goal_index", (0, 1))
    if not (isinstance(gi, (list, tuple)) and len(gi) == 2 and all(isinstance(i, int) for i in gi)):
        raise SpecError(source, "goal.index", f"must be two integer indices (x, y), got {gi!r}")
    data["goal_index"] = tuple(gi)
    if not isinstance(data.get("env_kwargs", {}), dict):
        raise SpecError(source, "env_kwargs", "must be a mapping")
    if not isinstance(data.get("env", ""), str) or ":" not in data.get("env", "x:y"):
        raise SpecError(source, "env", "must be 'module:Class'")
    data["modify"] = validate_modifiers(data.get("modify", {}) or {}, source)
    morph = Morphology(**data)
    morph.mjcf_model()  # fail at registration on a missing file or a modifier naming nothing in the body
    return morph


def resolve_mjcf_path(spec: str, source: str) -> Path:
    if ":" in spec and not Path(spec).exists() and not (len(spec) > 1 and spec[1] == ":"):
        package, rel = spec.split(":", 1)
        try:
            module = importlib.import_module(package)
        except ImportError:
            raise SpecError(source, "mjcf", f"package {package!r} is not installed") from None
        path = Path(module.__file__).parent / rel
    else:
        path = Path(spec)
        if not path.is_absolute() and source not in ("<python>",):
            path = Path(source).parent / path
    if not path.is_file():
        raise SpecError(source, "mjcf", f"file {path} does not exist")
    return path


def import_object(spec: str, where: str) -> Any:
    module_name, _, attr = spec.partition(":")
    try:
        return getattr(importlib.import_module(module_name), attr)
    except (ImportError, AttributeError) as exc:
        raise XmorphError(f"{where}: cannot import {spec!r} ({exc})") from None


def _require(data: Mapping[str, Any], key: str, source: str) -> Any:
    if key not in data:
        raise SpecError(source, key, "missing")
    return data[key]


# --------------------------------------------------------------------------------------------------------------
# Modifiers on a real MJCF model
# --------------------------------------------------------------------------------------------------------------

Modifiers = dict[str, dict[str, float]]  # kind -> {"*" (whole body) or a name -> multiplier}


def validate_modifiers(modify: Mapping[str, Any], source: str) -> Modifiers:
    """Normalise ``{kind: number | {name: number}}`` to ``{kind: {name or '*': float}}``."""
    if not isinstance(modify, Mapping):
        raise SpecError(source, "modify", f"must be a mapping of {', '.join(MODIFIER_KINDS)}")
    out: Modifiers = {}
    for kind, value in modify.items():
        if kind not in MODIFIER_KINDS:
            raise SpecError(source, f"modify.{kind}", f"unknown modifier; known: {', '.join(MODIFIER_KINDS)}")
        table = {"*": value} if not isinstance(value, Mapping) else dict(value)
        for key, factor in table.items():
            if isinstance(factor, bool) or not isinstance(factor, (int, float)) or not 0 < factor < math.inf:
                raise SpecError(source, f"modify.{kind}.{key}" if key != "*" else f"modify.{kind}",
                                f"must be a finite positive number, got {factor!r}")
            table[key] = float(factor)
        if kind == "segment_length" and "*" in table:
            raise SpecError(source, "modify.segment_length", "needs body names ({body: factor})")
        out[kind] = table
    return out


def compose_modifiers(first: Mapping[str, Any], second: Mapping[str, Any], source: str) -> Modifiers:
    """Modifiers of a derived morphology on top of its base's: multipliers on the same target multiply."""
    a, b = validate_modifiers(first, source), validate_modifiers(second, source)
    out = copy.deepcopy(a)
    for kind, table in b.items():
        for key, factor in table.items():
            out.setdefault(kind, {})[key] = out.get(kind, {}).get(key, 1.0) * factor
    return out


def apply_modifiers(model: mjcf.RootElement, modify: Mapping[str, Any], source: str = "<python>") -> None:
    """Apply validated modifiers in place. Unknown body, joint or actuator names raise `SpecError`."""
    modify = validate_modifiers(modify, source)
    for kind in ("density", "mass"):
        for key, factor in modify.get(kind, {}).items():
            for body in _target_bodies(model, key, kind, source):
                _scale_mass(model, body, factor, density_only=(kind == "density"))
    for key, factor in modify.get("gear", {}).items():
        actuators = _target_actuators(model, key, source)
        for act in actuators:
            gear = np.atleast_1d(np.asarray(act.gear if act.gear is not None else [1.0], dtype=float))
            act.gear = gear * factor
    for key, factor in modify.get("length", {}).items():
        if key == "*":
            for root in model.worldbody.body:
                for limb in root.body:
                    _scale_subtree(limb, factor, include_children=True)
        else:
            _scale_subtree(_find(model, "body", key, "modify.length", source), factor, include_children=True)
    for key, factor in modify.get("segment_length", {}).items():
        _scale_subtree(_find(model, "body", key, "modify.segment_length", source), factor, include_children=False)


def compile_mjcf(model: mjcf.RootElement, what: str) -> mujoco.MjModel:
    try:
        return mujoco.MjModel.from_xml_string(model.to_xml_string(), model.get_assets())
    except ValueError as exc:
        raise MJCFCompileError(f"{what}: MJCF does not compile: {str(exc).strip().splitlines()[0]}") from None


_PLURALS = {"body": "bodies"}


def _find(model: mjcf.RootElement, tag: str, name: str, field_name: str, source: str):
    element = model.find(tag, name)
    if element is None:
        names = sorted(e.name for e in model.find_all(tag) if e.name and not e.name.startswith("//"))
        plural = _PLURALS.get(tag, tag + "s")
        raise SpecError(source, f"{field_name}.{name}", f"no {tag} named {name!r}; {plural}: {', '.join(names)}")
    return element


def _target_bodies(model: mjcf.RootElement, key: str, kind: str, source: str) -> list:
    if key == "*":
        return [model.worldbody]
    return [_find(model, "body", key, f"modify.{kind}", source)]


def _target_actuators(model: mjcf.RootElement, key: str, source: str) -> list:
    actuators = model.find_all("actuator")
    if key == "*":
        return actuators
    chosen = [a for a in actuators
              if a.name == key or (getattr(a, "joint", None) is not None and _ref_name(a.joint) == key)]
    if not chosen:
        names = sorted({a.name for a in actuators if a.name} | {_ref_name(a.joint) for a in actuators
                                                                 if getattr(a, "joint", None) is not None})
        raise SpecError(source, f"modify.gear.{key}", f"no actuator or actuated joint named {key!r}; "
                                                      f"known: {', '.join(names)}")
    return chosen


def _ref_name(ref: Any) -> str:
    return ref if isinstance(ref, str) else ref.name


def _walk_bodies(body) -> Iterator:
    yield body
    for child in body.body:
        yield from _walk_bodies(child)


def _default_chain(element) -> Iterator:
    """The default classes that apply to `element`, nearest first, ending at the root default."""
    dclass = element.dclass
    if dclass is None:
        parent = element.parent
        while parent is not None and parent.tag == "body" and parent.childclass is None:
            parent = parent.parent
        dclass = parent.childclass if parent is not None and parent.tag == "body" else None
    if dclass is None:
        dclass = element.root.default
    while dclass is not None and dclass.tag == "default":
        yield dclass
        dclass = dclass.parent


def _effective(element, attribute: str, default: float) -> float:
    value = getattr(element, attribute)
    if value is not None:
        return value
    for dclass in _default_chain(element):
        sub = getattr(dclass, element.tag)
        if sub is not None and getattr(sub, attribute) is not None:
            return getattr(sub, attribute)
    return default


def _scale_mass(model: mjcf.RootElement, top, factor: float, density_only: bool) -> None:
    for body in _walk_bodies(top):
        for geom in body.geom:
            if not density_only and _effective(geom, "mass", None) is not None:
                geom.mass = _effective(geom, "mass", None) * factor
            else:
                geom.density = _effective(geom, "density", _DEFAULT_DENSITY) * factor
        if not density_only and body.tag == "body" and body.inertial is not None:
            body.inertial.mass = body.inertial.mass * factor
            for attr in ("diaginertia", "fullinertia"):
                if getattr(body.inertial, attr) is not None:
                    setattr(body.inertial, attr, np.asarray(getattr(body.inertial, attr)) * factor)


def _scale_subtree(body, factor: float, include_children: bool) -> None:
    """Scale positions inside `body` about its origin; recurse into children if `include_children`."""
    for geom in body.geom:
        if geom.fromto is not None:
            geom.fromto = np.asarray(geom.fromto) * factor
        if geom.pos is not None:
            geom.pos = np.asarray(geom.pos) * factor
        gtype = _effective(geom, "type", "sphere")
        if geom.fromto is None and gtype in ("capsule", "cylinder") and geom.size is not None \
                and len(geom.size) > 1:
            size = np.asarray(geom.size, dtype=float).copy()
            size[1] *= factor  # half-length; the radius stays
            geom.size = size
    for element in list(body.site) + list(body.joint) + list(body.camera):
        if element.pos is not None:
            element.pos = np.asarray(element.pos) * factor
    if body.inertial is not None and body.inertial.pos is not None:
        body.inertial.pos = np.asarray(body.inertial.pos) * factor
    for child in body.body:
        if child.pos is not None:
            child.pos = np.asarray(child.pos) * factor
        if include_children:
            _scale_subtree(child, factor, include_children=True)
