"""`bt-gasket table RESULTS...`: Table 1's layout from trial records, beside the paper's."""

from __future__ import annotations

import argparse


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "table",
        help="Table 1 (bins of alignment and insertion) from trial results, beside the paper",
    )
    p.add_argument("results", nargs="+", metavar="RESULTS",
                   help="results folders (or trials.jsonl files) written by `bt-gasket trials`")
    p.add_argument("--format", choices=("rich", "markdown", "json"), default=None,
                   help="rich table (the default on a terminal), Markdown (the default when "
                   "the output is piped or redirected), or JSON")
    p.add_argument("--scores", choices=("auto", "twin", "vision"), default="auto",
                   help="bin the twin's ground truth, the camera-only scores, or the first "
                   "available (default)")
    p.add_argument("--plot", metavar="PNG", default=None, help="also draw the table (matplotlib)")
    p.add_argument("--reasons", action="store_true",
                   help="also list the commonest ways the trials of each row ended")
    p.add_argument("--tree", action="append", default=None, metavar="NAME",
                   help="only these trees (by file stem); repeatable")
    p.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    import json
    import sys
    from dataclasses import asdict
    from pathlib import Path

    from rich.console import Console

    from bt_gasket.errors import ConfigError
    from bt_gasket.trials.records import load_records
    from bt_gasket.trials.table import (
        agreement_text,
        build_rows,
        check_plot_path,
        plot,
        reasons_text,
        to_markdown,
        to_rich,
        vision_agreement,
    )

    if args.plot:
        check_plot_path(Path(args.plot))  # before any work: a typo must not cost the table
    fmt = args.format or ("rich" if sys.stdout.isatty() else "markdown")
    records = load_records(args.results)
    if args.tree:
        records = [r for r in records if r.tree in set(args.tree)]
    if not records:
        raise ConfigError(f"no trial records in {' '.join(args.results)}"
                          + (f" for trees {args.tree}" if args.tree else ""))
    rows = build_rows(records, args.scores)
    agreement = vision_agreement(records)
    if fmt == "markdown":
        print(to_markdown(rows, agreement), end="")
    elif fmt == "json":
        out = [{**asdict(r), "reasons": dict(r.reasons), "code_versions": sorted(r.code_versions),
                "paper": asdict(r.paper) if r.paper else None,
                "mean_alignment": r.mean_alignment, "mean_insertion": r.mean_insertion,
                "mean_time": r.mean_time, "successes": r.successes} for r in rows]
        print(json.dumps(_finite({"rows": out, "vision_agreement": asdict(agreement)
                                  if agreement else None}), indent=2, default=str))
    else:
        # piped into a file with --format rich: the whole width, never cells cut to "…"
        console = Console() if sys.stdout.isatty() else Console(width=250)
        console.print(to_rich(rows, f"Table 1: {len(records)} trials ({args.scores} scores) "
                                    "beside the paper's 100 physical trials"))
        console.print("A = alignment, I = insertion (trials per quartile bin); time = mean "
                      "backend time per trial", style="dim")
        if agreement is not None:
            console.print(agreement_text(agreement))
    if args.reasons and fmt != "json":
        print(reasons_text(rows))
    if args.plot:
        plot(rows, Path(args.plot))
    return 0


def _finite(value: object) -> object:
    """NaN means "none" in the table's numbers; JSON has no NaN, so it becomes null."""
    if isinstance(value, float) and value != value:
        return None
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_finite(v) for v in value]
    return value
