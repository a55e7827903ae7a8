"""`bt-gasket validate FILE...`: load each tree; exit 0 when all are valid, 2 otherwise."""

from __future__ import annotations

import argparse
import sys

from bt_gasket.commands._tree_args import add_trust_arguments, tree_kwargs, tree_path


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("validate", help="check tree files without running them",
                       description="Load each YAML tree (includes, subtrees, skill params) and "
                       "report the first error of each as FILE:LINE:COL: message.")
    p.add_argument("files", nargs="+", metavar="FILE",
                   help="YAML tree files, or names of shipped trees (`bt-gasket trees`)")
    add_trust_arguments(p, folder_flag=True)
    p.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    from bt_gasket.errors import TreeError
    from bt_gasket.events import walk
    from bt_gasket.printable import printable
    from bt_gasket.tree import load_tree

    failed = 0
    for name in args.files:
        try:
            root = load_tree(tree_path(name), **tree_kwargs(args))
        except TreeError as exc:
            print(f"bt-gasket: {exc}", file=sys.stderr)
            failed += 1
            continue
        count = sum(1 for _ in walk(root))
        print(f"{printable(name)}: ok ({count} nodes)")
    return 2 if failed else 0
