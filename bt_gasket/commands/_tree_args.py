"""The tree arguments the commands share: shipped tree names, `--trust`, `--include-dir`.

Not a command (the leading underscore keeps it out of the command list).
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any


def add_trust_arguments(parser: argparse.ArgumentParser, folder_flag: bool) -> None:
    """--trust and --include-dir; with folder_flag, --trust-folder too (validate, show,
    schema: they read no bt_gasket_trust.yaml unless told)."""
    group = parser.add_argument_group(
        "trust", "a tree is data: its dotted paths import only bt_gasket, py_trees, installed "
        "bt_gasket.skills entry points and the modules trusted here (docs/cli.md, Trust)")
    group.add_argument("--trust", action="append", default=[], metavar="MODULE",
                       help="let dotted paths import MODULE and its submodules (repeatable)")
    group.add_argument("--include-dir", action="append", default=[], metavar="DIR",
                       help="let includes read files under DIR too, besides the tree's own "
                       "folder (repeatable)")
    if folder_flag:
        group.add_argument("--trust-folder", action="store_true",
                           help="also honour the bt_gasket_trust.yaml beside the tree")


def tree_kwargs(args: argparse.Namespace) -> dict[str, Any]:
    """The load_tree keyword arguments of the trust flags (run reads the folder's file)."""
    return {"trust": args.trust, "include_dirs": args.include_dir,
            "trust_folder": getattr(args, "trust_folder", True)}


def tree_path(arg: str) -> Path:
    """A tree argument: a file, or the name of a shipped tree (`binary_plus`)."""
    from bt_gasket.tree.shipped import resolve_tree

    return resolve_tree(arg)
