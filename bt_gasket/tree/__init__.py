"""The YAML tree language: `load_tree(path)` builds a py_trees tree or raises TreeError.

Modules: source (YAML with line/column marks), builtins (the built-in node types), settings
(checks of their plain settings), nodes (Recovery, RoundRobin, backend-time Timeout, Guard,
counted Retry), registry (where skills come from), subtrees (parameters and substitution),
builder (documents, includes, defaults, nodes), schema (JSON Schema), hints (messages),
trust (which modules a tree may import, which folders it may include), shipped (the trees
that come with the package, by name).

A tree is untrusted data: a dotted path imports only bt_gasket, py_trees, installed
entry-point packages and the modules named in `trust` (plus, for `load_tree` with
`trust_folder=True`, those a bt_gasket_trust.yaml beside the tree lists).
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path

from py_trees.behaviour import Behaviour

from bt_gasket.tree.builder import Builder
from bt_gasket.tree.trust import Trust

__all__ = ["load_tree", "load_tree_string"]


def load_tree(path: str | Path, *, trust: Iterable[str] = (),
              include_dirs: Iterable[str | Path] = (), trust_folder: bool = True) -> Behaviour:
    """Build the tree of a YAML file (includes are resolved relative to it).

    `trust` names modules its dotted paths may import, `include_dirs` folders besides its own
    it may include from; `trust_folder` reads the bt_gasket_trust.yaml beside it too.
    """
    return Builder(trust=Trust.of(trust, include_dirs, trust_folder)).load_file(Path(path))


def load_tree_string(text: str, file: str = "<string>", base: str | Path = ".", *,
                     trust: Iterable[str] = (),
                     include_dirs: Iterable[str | Path] = ()) -> Behaviour:
    """Build a tree from YAML text; `file` names it in errors, `base` anchors includes
    (which stay inside base and include_dirs); `trust` as for load_tree."""
    return Builder(trust=Trust.of(trust, include_dirs)).load_string(text, file, Path(base))
