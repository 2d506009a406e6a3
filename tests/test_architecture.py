"""The import graph of xmorph/: imports run one way, from bodies and mazes up to the command line, with no cycles
and none hidden inside functions."""

from __future__ import annotations

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "xmorph"

FLOORS = {
    "xmorph.errors": 0,
    # bodies and worlds, and the plumbing every floor uses
    "xmorph.registry": 1, "xmorph.assets": 1, "xmorph.config": 1, "xmorph.runs": 1, "xmorph.morphology": 1,
    "xmorph.bodies": 1, "xmorph.maze": 1, "xmorph.goals": 1, "xmorph.maze_env": 1, "xmorph.registration": 1,
    # data
    "xmorph.demos": 2, "xmorph.experts": 2, "xmorph.evaluate": 2, "xmorph.video": 2, "xmorph.tasks": 2,
    # generic on-policy RL
    "xmorph.rl": 3,
    # methods
    "xmorph.sail": 4, "xmorph.baselines": 4, "xmorph.controller": 4,
    # methods by name, suites
    "xmorph.methods": 5, "xmorph.suite": 5,
    # the public API (the package's __init__) and the command line over it
    "xmorph": 6, "xmorph.cli": 7,
}


def _modules() -> dict[str, Path]:
    out = {}
    for path in PACKAGE.rglob("*.py"):
        parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
        name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
        out[name] = path
    return out


def _floor(module: str) -> int:
    parts = module.split(".")
    for k in range(len(parts), 0, -1):
        if ".".join(parts[:k]) in FLOORS:
            return FLOORS[".".join(parts[:k])]
    raise AssertionError(f"{module} has no floor in FLOORS: add it")


def _imports(modules: dict[str, Path]) -> tuple[dict[str, set[str]], list[str]]:
    """Each module's xmorph imports (module-level), and every xmorph import found inside a function or class."""
    edges: dict[str, set[str]] = {m: set() for m in modules}
    nested = []
    for name, path in modules.items():
        tree = ast.parse(path.read_text())
        top = set(map(id, tree.body))
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                assert node.level == 0, f"{name}: relative import"
                base = node.module or ""
                targets = [f"{base}.{a.name}" if f"{base}.{a.name}" in modules else base for a in node.names]
            else:
                continue
            targets = [t for t in targets if t in modules]
            if targets and id(node) not in top:
                nested.append(f"{name}:{node.lineno} imports {targets[0]}")
            edges[name] |= {t for t in targets if t != name}
    return edges, nested


def test_no_import_of_xmorph_inside_a_function():
    _, nested = _imports(_modules())
    assert nested == []


def test_imports_never_run_upward():
    edges, _ = _imports(_modules())
    upward = [f"{a} (floor {_floor(a)}) imports {b} (floor {_floor(b)})"
              for a, targets in edges.items() for b in targets if _floor(b) > _floor(a)]
    assert upward == []


def test_the_import_graph_has_no_cycle():
    edges, _ = _imports(_modules())
    state: dict[str, int] = {}  # 1: on the path, 2: done
    cycles = []

    def visit(module: str, path: list[str]) -> None:
        state[module] = 1
        for target in sorted(edges[module]):
            if state.get(target) == 1:
                cycles.append(path[path.index(target):] + [target])
            elif target not in state:
                visit(target, path + [target])
        state[module] = 2

    for module in sorted(edges):
        if module not in state:
            visit(module, [module])
    assert cycles == []


def test_the_checks_see_a_violation():
    """The graph reader itself: an upward import and a nested one in a made-up module are found."""
    tree = {"xmorph.errors": "from xmorph.cli import main\n", "xmorph.cli": "def f():\n    import xmorph.errors\n"}
    modules = {}
    tmp = Path(__file__).parent / "_graph_probe"
    try:
        for name, text in tree.items():
            path = tmp / (name.replace(".", "_") + ".py")
            path.parent.mkdir(exist_ok=True)
            path.write_text(text)
            modules[name] = path
        edges, nested = _imports(modules)
        assert edges["xmorph.errors"] == {"xmorph.cli"} and nested == ["xmorph.cli:2 imports xmorph.errors"]
    finally:
        for path in tmp.glob("*.py"):
            path.unlink()
        tmp.rmdir()
