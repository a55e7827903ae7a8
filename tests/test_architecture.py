"""The layering of docs/architecture.md, checked from the source: no import circles, no upward
imports except the documented ones, and a one-line job at the top of every module."""

from __future__ import annotations

import ast
import functools
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent

# Lower numbers sit lower; a module may import its own rank or below. The longest prefix wins.
RANKS: dict[str, int] = {
    "bt_gasket": 9,
    "bt_gasket.errors": 0,
    "bt_gasket.printable": 0,
    "bt_gasket.geometry": 1,
    "bt_gasket.blackboard": 2,
    "bt_gasket.perception": 3,
    "bt_gasket.planning": 3,
    "bt_gasket.backends": 3,
    "bt_gasket.backends.arm": 3,  # the UR arm's model, under both backend packages
    "bt_gasket.evaluation": 4,
    "bt_gasket.backends.shadow": 4,
    "bt_gasket.backends.preview": 4,
    "bt_gasket.backends.factory": 4,
    "bt_gasket.skill": 5,
    "bt_gasket.events": 5,
    "bt_gasket.skills": 6,
    "bt_gasket.tree": 7,
    "bt_gasket.executive": 7,
    "bt_gasket.ticklog": 7,
    "bt_gasket.view": 7,
    "bt_gasket.trials": 8,
    "bt_gasket.bench": 8,
    "bt_gasket.learning": 4,  # the policy's data, networks and schedule: for the skill
    "bt_gasket.learning.demos": 8,  # recording runs a tree
    "bt_gasket.learning.train": 8,
    "bt_gasket.learning.gym_env": 8,
    "bt_gasket.commands": 9,
    "bt_gasket.cli": 9,
}

# Sibling packages of one rank that must not know each other.
APART = [
    ("bt_gasket.backends.arm", "bt_gasket.backends.mujoco"),
    ("bt_gasket.backends.arm", "bt_gasket.backends.ur5"),
    ("bt_gasket.backends.ur5", "bt_gasket.backends.mujoco"),
    ("bt_gasket.backends.mujoco", "bt_gasket.backends.ur5"),
    ("bt_gasket.backends.ur5", "bt_gasket.perception"),
    ("bt_gasket.backends.mujoco", "bt_gasket.perception"),
    ("bt_gasket.backends.mujoco", "bt_gasket.planning"),
    ("bt_gasket.perception", "bt_gasket.backends"),
    ("bt_gasket.perception", "bt_gasket.planning"),
    ("bt_gasket.planning", "bt_gasket.backends.mujoco"),
    ("bt_gasket.planning", "bt_gasket.backends.ur5"),
    ("bt_gasket.planning", "bt_gasket.perception"),
]

# Upward imports that are allowed, each with the reason its module's docstring gives.
ALLOWED: dict[tuple[str, str], str] = {
    # The package's front door offers the factory (it imports the backends lazily).
    ("bt_gasket.backends", "bt_gasket.backends.factory"): "front door",
    ("bt_gasket.backends", "bt_gasket.backends.mujoco.options"): "flags, imported on demand",
    ("bt_gasket.backends.mujoco.options", "bt_gasket.backends.factory"): "create(args), lazy",
    ("bt_gasket.backends.ur5.options", "bt_gasket.backends"): "create(args), lazy",
    ("bt_gasket.backends.ur5.options", "bt_gasket.backends.factory"): "create(args), lazy",
    # Deprecated paths that forward to where a name moved (removed next release).
    ("bt_gasket.backends.mujoco.calibration", "bt_gasket.bench.rope_calibration"): "shim",
    ("bt_gasket.backends.mujoco.script", "bt_gasket.bench.scripted"): "shim",
    ("bt_gasket.backends.ur5.preview", "bt_gasket.backends.preview"): "shim",
    ("bt_gasket.backends.ur5.shadow", "bt_gasket.backends.shadow"): "shim",
    ("bt_gasket.backends.ur5.backend", "bt_gasket.backends.factory"): "shim (load_camera)",
    ("bt_gasket.backends.ur5.camera", "bt_gasket.backends.factory"): "shim (load_camera)",
    # Channel files are read with the tree language's line-marking YAML reader (errors only).
    ("bt_gasket.geometry.channel_files", "bt_gasket.tree.source"): "parse_yaml, lazy",
    ("bt_gasket.backends.mujoco.param_files", "bt_gasket.tree.source"): "parse_yaml, lazy",
    # A node's tag in tree files is the registry's rule; the events only name nodes with it.
    ("bt_gasket.events", "bt_gasket.tree.registry"): "kind_of, lazy",
}

SHIMS = {"bt_gasket.metrics", "bt_gasket.vision_metrics", "bt_gasket.zipper",
         "bt_gasket.executors", "bt_gasket.trial_records", "bt_gasket.trial_progress",
         "bt_gasket.trial_preload", "bt_gasket.results_table"}


def _modules() -> dict[str, Path]:
    found: dict[str, Path] = {}
    for path in sorted((ROOT / "bt_gasket").rglob("*.py")):
        parts = list(path.relative_to(ROOT).with_suffix("").parts)
        found[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path
    for path in sorted((ROOT / "skills").glob("*.py")):
        found["bt_gasket.skills" + ("" if path.stem == "__init__" else f".{path.stem}")] = path
    return found


MODULES = _modules()


def _resolve(name: str) -> str | None:
    while name and name not in MODULES:
        name = name.rpartition(".")[0]
    return name or None


def _imports(path: Path) -> list[tuple[str, bool]]:
    """(module, lazy) for every bt_gasket import; TYPE_CHECKING blocks do not count."""
    out: list[tuple[str, bool]] = []

    def visit(nodes: list[ast.stmt], lazy: bool) -> None:
        for node in nodes:
            if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
                continue
            if isinstance(node, ast.Import):
                out.extend((a.name, lazy) for a in node.names if a.name.startswith("bt_gasket"))
            elif isinstance(node, ast.ImportFrom):
                if node.level == 0 and node.module and node.module.startswith("bt_gasket"):
                    for alias in node.names:
                        full = f"{node.module}.{alias.name}"
                        out.append((full if full in MODULES else node.module, lazy))
            else:
                inner = lazy or isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef)
                for field in ("body", "orelse", "finalbody"):
                    block = getattr(node, field, None)
                    if isinstance(block, list):
                        visit(block, inner)
                for handler in getattr(node, "handlers", []):
                    visit(handler.body, inner)

    visit(ast.parse(path.read_text()).body, False)
    return out


def _rank(module: str) -> int:
    best = max((p for p in RANKS if module == p or module.startswith(p + ".")), key=len)
    return RANKS[best]


@functools.cache
def _edges(lazy_too: bool) -> frozenset[tuple[str, str]]:
    edges = set()
    for name, path in MODULES.items():
        for target, lazy in _imports(path):
            resolved = _resolve(target)
            if resolved and resolved != name and (lazy_too or not lazy):
                edges.add((name, resolved))
    return frozenset(edges)


def test_the_module_import_graph_has_no_circles() -> None:
    graph: dict[str, set[str]] = {}
    for a, b in _edges(lazy_too=False):
        graph.setdefault(a, set()).add(b)
    state: dict[str, int] = {}
    cycles: list[list[str]] = []

    def walk(node: str, stack: list[str]) -> None:
        state[node] = 1
        for nxt in sorted(graph.get(node, ())):
            if state.get(nxt) == 1:
                cycles.append([*stack[stack.index(nxt):], nxt])
            elif nxt not in state:
                walk(nxt, [*stack, nxt])
        state[node] = 2

    for start in sorted(graph):
        if start not in state:
            walk(start, [start])
    assert cycles == []


def test_imports_go_downward_except_where_documented() -> None:
    upward = sorted((a, b) for a, b in _edges(lazy_too=True)
                    if a not in SHIMS and (a, b) not in ALLOWED
                    and not (a.startswith(b + ".") or b.startswith(a + "."))
                    and _rank(b) > _rank(a))
    assert upward == []


@pytest.mark.parametrize(("low", "high"), APART)
def test_parts_that_must_not_know_each_other_do_not(low: str, high: str) -> None:
    crossing = sorted((a, b) for a, b in _edges(lazy_too=True)
                      if (a == low or a.startswith(low + "."))
                      and (b == high or b.startswith(high + "."))
                      and (a, b) not in ALLOWED)
    assert crossing == []


def test_the_allowed_exceptions_still_exist() -> None:
    """An exception nobody needs any more is removed from the list, not kept as a loophole."""
    edges = _edges(lazy_too=True)
    assert sorted(set(ALLOWED) - edges) == []


def test_every_module_opens_with_its_job() -> None:
    missing = [name for name, path in MODULES.items()
               if not (ast.get_docstring(ast.parse(path.read_text())) or "").strip()]
    assert missing == []
