"""`bt-gasket steps RESULTS`: how each trial got to its outcome, from the twin's truth trace."""

from __future__ import annotations

import argparse


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "steps", help="each trial's insertion after every skill that moved the rope",
        description="One line per trial (peak insertion, final, and the skill that lost the "
        "most), or with --key the whole trace of one trial: the twin's truth after every "
        "skill that moved the rope, with the inserted share of each eighth of the rope.")
    p.add_argument("results", nargs="+", metavar="RESULTS",
                   help="results folders (or trials.jsonl files) written by `bt-gasket trials`")
    p.add_argument("--key", default=None, metavar="TREE/CHANNEL/SEED",
                   help="print this trial's whole trace")
    p.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    from bt_gasket.errors import ConfigError
    from bt_gasket.printable import printable
    from bt_gasket.trials.records import load_records
    from bt_gasket.trials.step_story import story

    records = [r for r in load_records(args.results) if r.truth_steps]
    if args.key is not None:
        records = [r for r in records if r.key == args.key]
        if not records:
            raise ConfigError(f"no trial {args.key!r} with truth steps in "
                              f"{' '.join(args.results)}")
        for e in records[-1].truth_steps or []:
            eighths = " ".join(f"{p:.2f}" for p in e["eighths"])
            sides = "".join(f"  {name} {share:.2f}" for name, share in e.get("sides", {}).items())
            print(printable(f"{e['t']:7.1f} s  {e['skill']:<16} {e['status'] or '':<8} "
                            f"A {e['alignment']:.2f}  I {e['insertion']:.2f}  [{eighths}]"
                            f"{sides}"))
        return 0
    if not records:
        raise ConfigError(f"no trial records with truth steps in {' '.join(args.results)} "
                          "(records of the twin from this version on have them)")
    for r in sorted(records, key=lambda r: (r.tree, r.channel, r.seed)):
        print(printable(story(r.key, r.truth_steps or []).line()))
    return 0
