"""`bt-gasket run TREE`: load a tree, build the backend, tick until done, print the outcome."""

from __future__ import annotations

import argparse
import math
import sys
from typing import TYPE_CHECKING

from bt_gasket.backends import add_backend_arguments
from bt_gasket.commands._tree_args import add_trust_arguments, tree_kwargs, tree_path

if TYPE_CHECKING:
    from bt_gasket.executive import RunResult


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("run", help="tick a tree on the twin or the robot",
                       description="Tick a YAML tree on a backend until it succeeds, fails, "
                       "reaches the time limit (backend time) or is interrupted (exit 130).")
    p.add_argument("tree", help="the YAML tree file, or the name of a shipped tree")
    add_backend_arguments(p)
    p.add_argument("--time-limit", type=float, default=600.0, metavar="S",
                   help="run time limit in seconds of backend time (default 600, as the paper)")
    p.add_argument("--period", type=float, default=0.02, metavar="S",
                   help="control period: backend seconds per tick (default 0.02)")
    p.add_argument("--no-live", action="store_true",
                   help="print one line per status change instead of the live view")
    p.add_argument("--log", metavar="FILE.jsonl",
                   help="record every status change and blackboard write (see `replay`)")
    p.add_argument("--substitute", action="append", default=[], metavar="PATTERN=SPEC",
                   help="replace the nodes whose path (names from the root joined by '/'; "
                   "'*' matches any characters) matches PATTERN by a stand-in: "
                   "always_success, always_failure, running, success_after:N, "
                   "failure_after:N (repeatable; a pattern matching nothing is an error)")
    add_trust_arguments(p, folder_flag=False)
    p.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    from bt_gasket.backends import create_backend
    from bt_gasket.errors import BtGasketError, ConfigError
    from bt_gasket.executive import run_tree
    from bt_gasket.tree import load_tree
    from bt_gasket.tree.substitution import parse_rule, substitute
    from bt_gasket.view import LineView, LiveView

    if not args.period > 0:
        raise ConfigError(f"--period must be > 0 s, got {args.period}")
    if not (args.time_limit > 0 and math.isfinite(args.time_limit)):
        raise ConfigError(f"--time-limit must be > 0 s and finite, got {args.time_limit}")
    rules = [parse_rule(text) for text in args.substitute]
    root = load_tree(tree_path(args.tree), **tree_kwargs(args))
    if rules:
        root = substitute(root, rules)
    try:
        backend = create_backend(args)
    except BtGasketError:
        raise
    except (NotImplementedError, ImportError, OSError, RuntimeError, ValueError) as exc:
        raise BtGasketError(f"cannot start the {args.backend} backend: "
                            f"{type(exc).__name__}: {exc}") from None
    live = sys.stdout.isatty() and not args.no_live
    view = LiveView() if live else LineView()
    try:
        result = run_tree(root, backend, period=args.period, time_limit=args.time_limit,
                          view=view, log_path=args.log)
    finally:
        try:
            backend.close()
        except Exception as exc:  # the outcome matters more than a failed clean-up
            print(f"bt-gasket: closing the backend failed: {type(exc).__name__}: {exc}",
                  file=sys.stderr)
    print_result(result)
    return result.exit_code


def print_result(result: RunResult) -> None:
    """The outcome line, the backend's summary with its scored outcome, and the counters."""
    rate = result.backend_time / result.wall_time if result.wall_time > 0 else float("inf")
    print(f"{result.status}: {result.ticks} ticks, {result.backend_time:.2f} s backend time, "
          f"{result.wall_time:.2f} s wall (x{rate:.1f} real time)")
    from bt_gasket.printable import printable  # a reason quotes node names and feedback

    if result.reason:
        print(f"reason: {printable(result.reason)}")
    for key, value in result.summary.items():
        shown = f"{value:.4g}" if isinstance(value, float) else str(value)
        print(f"  {key}: {printable(shown)}")
    print("counters: " + " ".join(f"{k}={v}" for k, v in result.counters.items()))
