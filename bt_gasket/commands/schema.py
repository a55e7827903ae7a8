"""`bt-gasket schema [FILE]`: the JSON Schema of the tree language, for editors."""

from __future__ import annotations

import argparse
import json

from bt_gasket.commands._tree_args import add_trust_arguments, tree_kwargs, tree_path


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("schema", help="print the JSON Schema of tree files",
                       description="Print the JSON Schema of the YAML tree language (built-in "
                       "nodes and every registered skill's params). Given a tree FILE, its "
                       "subtrees are included by name.")
    p.add_argument("file", nargs="?", help="a tree file (or shipped tree name) whose subtrees "
                   "to include")
    add_trust_arguments(p, folder_flag=True)
    p.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    from bt_gasket.tree.schema import tree_schema

    subtrees: dict[str, list[str]] = {}
    if args.file:
        from bt_gasket.tree.builder import Builder
        from bt_gasket.tree.trust import Trust

        options = tree_kwargs(args)
        builder = Builder(trust=Trust.of(options["trust"], options["include_dirs"],
                                         options["trust_folder"]))
        builder.load_file(tree_path(args.file))
        subtrees = {name: list(sub.params) for name, sub in builder.subtrees.items()}
    print(json.dumps(tree_schema(subtrees), indent=2, sort_keys=False, default=repr))
    return 0
