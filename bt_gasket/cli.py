"""The `bt-gasket` command: one module per subcommand in bt_gasket/commands/.

Each command module defines `register(subparsers)` (cheap: argparse only) and imports what it
needs inside its handler, so `bt-gasket --help` stays fast. Errors of bt-gasket's own kinds
are printed as one line on stderr with their exit code; anything else that escapes a command
(a file that is not text, an unwritable output path) is one line with exit 1 too, and
BT_GASKET_DEBUG=1 lets its traceback through for a bug report.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
from collections.abc import Sequence

from bt_gasket.errors import BtGasketError
from bt_gasket.printable import printable

COMMANDS = (
    "run",
    "validate",
    "skills",
    "schema",
    "show",
    "replay",
    "perceive",
    "calibrate",
    "calibrate-rope",
    "calibrate-colours",
    "trials",
    "table",
    "steps",
    "bench",
    "trees",
    "channels",
    "demos",
    "train-policy",
    "check-cell",
)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="bt-gasket",
        description="Behaviour-tree executive for robotic gasket assembly.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name in COMMANDS:
        importlib.import_module(f"bt_gasket.commands.{name.replace('-', '_')}").register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except BtGasketError as exc:
        print(f"bt-gasket: {printable(exc)}", file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt:
        print("bt-gasket: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        return 0
    except Exception as exc:  # unforeseen bad input or a bug: one line, not a traceback
        if os.environ.get("BT_GASKET_DEBUG"):
            raise
        print(f"bt-gasket {args.command}: {type(exc).__name__}: {printable(exc)} "
              "(BT_GASKET_DEBUG=1 shows the traceback)", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
