"""`bt-gasket demos TREE -n N --channel C --pose fixed|random --out DIR`: record demonstrations."""

from __future__ import annotations

import argparse


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "demos",
        help="record demonstrations of a tree on the twin (LeRobot v3.0 dataset)",
        description="Run TREE on the twin as a demonstrator, sampling the overhead image, "
        "tool pose, jaw gap and wrist force and the commanded pose and jaw at a fixed rate, "
        "with DART noise on some moves; keep the trials that end with insertion at or above "
        "--min-insertion. Rerunning the same command resumes.",
    )
    p.add_argument("tree", help="the demonstrator tree (e.g. trees/binary_plus.yaml)")
    p.add_argument("-n", type=int, default=250, help="demonstrations to keep (default 250)")
    p.add_argument("--channel", choices=("straight", "curved", "trapezoid"), default="straight")
    p.add_argument("--pose", choices=("fixed", "random"), default="fixed",
                   help="fixed: the paper's one 0-degree channel pose; random: drawn per seed "
                   "(yaw within +-45 degrees)")
    p.add_argument("--out", default="demos", help="dataset folder (default demos/)")
    p.add_argument("--seed", type=int, default=0, help="first seed (default 0)")
    p.add_argument("--max-attempts", type=int, default=None,
                   help="stop after this many trials (default 4 x n)")
    p.add_argument("--min-insertion", type=float, default=0.75,
                   help="keep trials whose final insertion is at least this (default 0.75)")
    p.add_argument("--rate", type=float, default=10.0, help="sampling rate, Hz (default 10)")
    p.add_argument("--image-size", type=int, default=96,
                   help="side of the square resized overhead image, px (default 96)")
    p.add_argument("--noise", type=float, default=0.2,
                   help="share of MoveTo targets perturbed (DART; default 0.2, 0 for none)")
    p.add_argument("--time-limit", type=float, default=600.0,
                   help="seconds of backend time per trial (default 600)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    from pathlib import Path

    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn

    from bt_gasket.commands.trials import validate_tree
    from bt_gasket.errors import ConfigError
    from bt_gasket.learning.demos import DemoSettings, Noise, record

    if args.n < 1:
        raise ConfigError(f"-n {args.n}: need at least one demonstration")
    if not 0.0 <= args.min_insertion <= 1.0:
        raise ConfigError(f"--min-insertion {args.min_insertion}: expected a share in [0, 1]")
    if not 0.0 <= args.noise <= 1.0:
        raise ConfigError(f"--noise {args.noise}: expected a share in [0, 1]")
    if not (args.rate > 0 and args.time_limit > 0):
        raise ConfigError("--rate and --time-limit must be positive")
    if not 16 <= args.image_size <= 640:
        raise ConfigError(f"--image-size {args.image_size}: expected 16 to 640 px")
    validate_tree(args.tree)
    from bt_gasket.learning.dataset import _pa

    _pa()  # no pyarrow: say so now, not after the first trial
    settings = DemoSettings(tree=args.tree, channel=args.channel, pose=args.pose,
                            min_insertion=args.min_insertion, rate=args.rate,
                            image_size=args.image_size, time_limit=args.time_limit,
                            noise=Noise(p=args.noise))
    console = Console(stderr=True)
    progress = Progress(TextColumn("[bold]demos"), BarColumn(), MofNCompleteColumn(),
                        TextColumn("{task.fields[note]}"), console=console,
                        disable=args.quiet or not console.is_terminal)
    task = progress.add_task("demos", total=args.n, note="")

    def listener(event: str, payload: dict) -> None:
        if event == "plan":
            progress.update(task, completed=payload["kept"],
                            note=f"resumed: {payload['tried']} tried" if payload["tried"] else "")
        elif event == "episode":
            if payload["kept"]:
                progress.advance(task)
            if not args.quiet:
                verdict = "kept" if payload["kept"] else "dropped"
                progress.console.print(
                    f"seed {payload['seed']}: {payload['status']}, insertion "
                    f"{payload['insertion']:.0%}, {payload['frames']} frames, {verdict}",
                    highlight=False)

    with progress:
        report = record(settings, args.out, args.n, first_seed=args.seed,
                        max_attempts=args.max_attempts, listener=listener)
    print(f"{report['kept']} demonstration(s) kept of {report['attempts']} tried, "
          f"{report['frames']} frames in {Path(args.out)}")
    return 0 if report["kept"] >= args.n else 1
