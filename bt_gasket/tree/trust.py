"""What a tree file may reach: the modules its dotted paths import and the folders it includes.

A tree file is data, and may come from anyone; importing a module runs its top level, and a
node type is called to build the node. So a dotted path `pkg.mod:Class` imports only a module
the user trusts: bt-gasket and py_trees themselves, the packages installed under the
`bt_gasket.skills` entry points, the modules named on the command line (`--trust MODULE`) or
through the Python API (`trust=`), and, where the caller allows it, those a
`bt_gasket_trust.yaml` beside the tree lists. Includes stay inside the tree's own folder and
the folders the user names the same ways.
"""

from __future__ import annotations

import importlib.metadata
import re
from collections.abc import Iterable
from dataclasses import dataclass, field, replace
from pathlib import Path

from bt_gasket.errors import ConfigError

TRUST_FILE = "bt_gasket_trust.yaml"
TRUST_KEYS = ("trusted_modules", "include_dirs")
BUILT_IN = ("bt_gasket", "py_trees")
ENTRY_POINT_GROUP = "bt_gasket.skills"
MODULE_NAME = re.compile(r"^[A-Za-z_]\w*(\.[A-Za-z_]\w*)*$")


@dataclass(frozen=True)
class Trust:
    """The user's statement of trust for one load; `folder_file` says whether to read theirs."""

    modules: frozenset[str] = frozenset()
    include_dirs: tuple[Path, ...] = ()
    folder_file: bool = False
    listed_beside: frozenset[str] = field(default=frozenset())  # listed but not honoured

    @classmethod
    def of(cls, modules: Iterable[str] = (), include_dirs: Iterable[str | Path] = (),
           folder_file: bool = False) -> Trust:
        names = frozenset(modules)
        for name in names:
            if not MODULE_NAME.match(name):
                raise ConfigError(f"--trust {name!r}: not a module name such as "
                                  "mypkg.behaviours")
        return cls(names, tuple(Path(d).resolve() for d in include_dirs), folder_file)

    def allows(self, module: str) -> bool:
        """Whether importing module (and so its parent packages) is allowed."""
        return any(module == t or module.startswith(t + ".")
                   for t in (*BUILT_IN, *self.modules, *entry_point_modules()))

    def refusal(self, module: str) -> str:
        """Why module is not imported, and how to allow it."""
        hint = (f"; {TRUST_FILE} beside the tree lists it, but this command reads that file "
                "only with --trust-folder" if module in self.listed_beside else "")
        return (f"module {module!r} is not trusted, so it is not imported (importing runs its "
                f"code): trust it with --trust {module} or `trusted_modules: [{module}]` in "
                f"{TRUST_FILE} beside the tree{hint}")

    def beside(self, tree: Path) -> Trust:
        """This trust, plus what the trust file in the tree's folder states (if read)."""
        path = tree.parent / TRUST_FILE
        if not path.is_file():
            return self
        modules, dirs = read_trust_file(path)
        if not self.folder_file:
            return replace(self, listed_beside=frozenset(modules))
        return replace(self, modules=self.modules | frozenset(modules),
                       include_dirs=(*self.include_dirs, *dirs))


def read_trust_file(path: Path) -> tuple[list[str], list[Path]]:
    """(trusted_modules, include_dirs) of a trust file; TreeError at the bad entry."""
    from bt_gasket.tree.source import YList, YMap, parse_yaml, read_text

    data, mark = parse_yaml(read_text(path), str(path))
    if not isinstance(data, YMap):
        raise mark.error(f"{TRUST_FILE} is a mapping with keys {', '.join(TRUST_KEYS)}")
    modules: list[str] = []
    dirs: list[Path] = []
    for key, value in data.items():
        if key not in TRUST_KEYS:
            raise data.key_mark(key).error(f"unknown key in {TRUST_FILE}; allowed: "
                                           f"{', '.join(TRUST_KEYS)}")
        if not isinstance(value, YList):
            raise data.value_mark(key).error(f"{key} takes a list")
        for i, item in enumerate(value):
            if not isinstance(item, str) or (key == "trusted_modules"
                                             and not MODULE_NAME.match(item)):
                raise value.item_mark(i).error(f"{key} entries are "
                                               + ("module names such as mypkg.behaviours"
                                                  if key == "trusted_modules" else "folders"))
            if key == "trusted_modules":
                modules.append(item)
            else:
                dirs.append((path.parent / item).resolve())
    return modules, dirs


def entry_point_modules() -> tuple[str, ...]:
    """The modules named by the installed `bt_gasket.skills` entry points."""
    return tuple(ep.value.partition(":")[0].strip()
                 for ep in importlib.metadata.entry_points(group=ENTRY_POINT_GROUP))


def inside(path: Path, roots: Iterable[Path]) -> bool:
    """Whether the resolved path lies in one of the (resolved) roots."""
    return any(path == root or path.is_relative_to(root) for root in roots)
