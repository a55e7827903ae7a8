"""`bt-gasket replay run.jsonl`: show a recorded run again, in the live view or as lines."""

from __future__ import annotations

import argparse
import sys


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("replay", help="replay a tick log recorded with `run --log`",
                       description="Replay a tick log in the live view (or one line per "
                       "status change) at a speed factor of backend time.")
    p.add_argument("log", metavar="RUN.jsonl", help="the tick log")
    p.add_argument("--speed", type=float, default=1.0, metavar="X",
                   help="speed factor over backend time (default 1; 0: as fast as possible)")
    p.add_argument("--pause-at-failures", action="store_true",
                   help="stop at each FAILURE until Enter is pressed (terminal only)")
    p.add_argument("--no-live", action="store_true",
                   help="print one line per status change instead of the live view")
    p.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    from bt_gasket.errors import ConfigError
    from bt_gasket.printable import printable
    from bt_gasket.ticklog import read_log, replay
    from bt_gasket.view import LineView, LiveView

    if not args.speed >= 0:
        raise ConfigError(f"--speed must be >= 0, got {args.speed}")
    log = read_log(args.log)
    live = sys.stdout.isatty() and not args.no_live
    view = LiveView() if live else LineView()
    replay(log, view, speed=args.speed, pause_at_failures=args.pause_at_failures)
    if log.end is not None:  # the log is a file like any other: its text is escaped
        print(printable(f"{log.end.get('status')}: {log.end.get('tick')} ticks, "
                        f"{float(log.end.get('t', 0.0)):.2f} s backend time"
                        + (f"; reason: {log.end['reason']}" if log.end.get("reason") else "")))
    else:
        print("the log has no end record (the run was cut short)")
    return 0
