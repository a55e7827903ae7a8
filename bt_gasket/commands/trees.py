"""`bt-gasket trees`: the trees shipped with the package, each with its one-line description."""

from __future__ import annotations

import argparse


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("trees", help="list the shipped trees (run any of them by name)",
                       description="List the trees that come with bt-gasket. Every command that "
                       "takes a tree file also takes one of these names, e.g. "
                       "`bt-gasket run binary_plus`.")
    p.add_argument("--paths", action="store_true", help="print each tree's file too")
    p.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    from rich.console import Console
    from rich.table import Table
    from rich.text import Text

    from bt_gasket.errors import BtGasketError
    from bt_gasket.printable import printable
    from bt_gasket.tree.shipped import description, shipped_trees

    trees = shipped_trees()
    if not trees:
        raise BtGasketError("no shipped trees found: this installation lacks bt_gasket/trees")
    table = Table(show_header=False, box=None, padding=(0, 2, 0, 0))
    table.add_column(style="bold", no_wrap=True)
    table.add_column()
    for name, path in trees.items():
        about = printable(description(path))
        table.add_row(Text(name), Text(f"{about}\n{path}" if args.paths else about))
    Console(highlight=False).print(table)
    return 0
