"""`bt-gasket show FILE`: the tree as the live view draws it, or as Graphviz (`--dot`)."""

from __future__ import annotations

import argparse

from bt_gasket.commands._tree_args import add_trust_arguments, tree_kwargs, tree_path


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("show", help="draw a tree file without running it",
                       description="Draw a YAML tree as the live view does, or print Graphviz "
                       "dot text with --dot (render with `dot -Tsvg`).")
    p.add_argument("file", help="the YAML tree file, or the name of a shipped tree")
    p.add_argument("--dot", action="store_true", help="print Graphviz dot text")
    add_trust_arguments(p, folder_flag=True)
    p.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    from bt_gasket.printable import printable
    from bt_gasket.tree import load_tree
    from bt_gasket.view import TreeModel, dot_text, render

    root = load_tree(tree_path(args.file), **tree_kwargs(args))
    model = TreeModel.from_root(root)
    if args.dot:
        print(dot_text(model, title=args.file), end="")
        return 0
    from rich.console import Console

    # soft wrap: a long path must not be broken across lines (the line is for copying)
    Console(highlight=False).print(render(model, f"{printable(args.file)}: {len(model.rows)} "
                                          "nodes"),
                                   soft_wrap=True)
    return 0
