"""`bt-gasket bench SUITE [--json]`: speed figures, one module per suite in bt_gasket/bench/."""

from __future__ import annotations

import argparse
import importlib
import json

from bt_gasket.commands import at_least

SUITES = ("executive", "twin", "perception", "trials", "policy", "arm")


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("bench", help="measure speed: executive, twin, perception, trials, "
                       "policy, arm")
    p.add_argument("suite", choices=SUITES)
    p.add_argument("--json", action="store_true", help="print the figures as JSON")
    p.add_argument("--quick", action="store_true", help="fewer repetitions (a smoke run)")
    p.add_argument("--seed", type=at_least(0), default=0)
    p.add_argument("--jobs", type=at_least(1), default=2, help="parallel workers (trials suite)")
    p.add_argument("-n", type=at_least(1), default=None, help="repetitions / scenes / trials")
    p.add_argument("--channel", action="append", metavar="NAME|FILE", default=[],
                   help="the channels the perception and trials suites use (repeatable; "
                   "default: the built-in three)")
    p.add_argument("--twin-param", action="append", default=[], metavar="KEY=VALUE",
                   help="a twin parameter for every run of the arm suite (repeatable)")
    p.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    module = importlib.import_module(f"bt_gasket.bench.{args.suite}")
    figures: dict = module.run(args)
    if args.json:
        print(json.dumps(figures, indent=2, sort_keys=True))
    else:
        from rich.console import Console
        from rich.table import Table

        table = Table(title=f"bench {args.suite}")
        table.add_column("figure")
        table.add_column("value", justify="right")
        for key, value in _flatten(figures):
            table.add_row(key, f"{value:.4g}" if isinstance(value, float) else str(value))
        Console().print(table)
    return 0


def _flatten(d: dict, prefix: str = "") -> list[tuple[str, object]]:
    rows: list[tuple[str, object]] = []
    for key, value in d.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            rows.extend(_flatten(value, name + "."))
        else:
            rows.append((name, value))
    return rows
