"""The trees that come with the package, found by name (`binary_plus`) from anywhere.

A wheel carries trees/*.yaml as the data package `bt_gasket.trees`; a checkout (an editable
install) has them in trees/ beside the package. A name that is an existing path stays a path.
"""

from __future__ import annotations

import re
from pathlib import Path

import bt_gasket
from bt_gasket.errors import TreeError

TREE_NAME = re.compile(r"^[A-Za-z0-9_][A-Za-z0-9_-]*(\.yaml)?$")


def shipped_dir() -> Path | None:
    """The folder of the shipped trees: in the package (a wheel), else in the checkout."""
    package = Path(bt_gasket.__file__).resolve().parent
    checkout = (package.parent / "pyproject.toml").is_file()
    for folder in (package / "trees", *([package.parent / "trees"] if checkout else [])):
        if folder.is_dir() and any(folder.glob("*.yaml")):
            return folder
    return None


def shipped_trees() -> dict[str, Path]:
    """Shipped tree name -> its file, sorted by name."""
    folder = shipped_dir()
    if folder is None:
        return {}
    return {p.stem: p for p in sorted(folder.glob("*.yaml"))}


def resolve_tree(arg: str) -> Path:
    """A tree argument as a file: an existing path as given, else a shipped tree's name."""
    path = Path(arg)
    if path.exists() or not TREE_NAME.match(arg):
        return path
    trees = shipped_trees()
    name = arg.removesuffix(".yaml")
    if name in trees:
        return trees[name]
    from bt_gasket.tree.hints import did_you_mean

    known = ", ".join(trees) or "none found"
    raise TreeError(f"no such tree file, nor a shipped tree of that name{did_you_mean(name, trees)}"
                    f"; shipped trees: {known} (`bt-gasket trees` describes them)", arg, 1, 1)


def description(path: Path) -> str:
    """The first sentence of the comment that opens a tree file."""
    words: list[str] = []
    for line in path.read_text(encoding="utf-8").splitlines():
        if not line.startswith("#"):
            break
        words.append(line.lstrip("#").strip())
    text = " ".join(w for w in words if w)
    end = re.search(r"[.!?](\s|$)", text)
    return text[: end.start() + 1] if end else text
