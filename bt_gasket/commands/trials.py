"""`bt-gasket trials TREE... --channel C -n N --seed S --jobs J --out DIR`: a trial batch."""

from __future__ import annotations

import argparse

from bt_gasket.geometry.channels import CHANNEL_KINDS

CHANNEL_CHOICES = CHANNEL_KINDS  # what `all` means: the paper's three
ARM_CHOICES = ("none", "ur5", "ur5e")  # backends/mujoco/arm.py's (kept light: no numpy here)


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "trials",
        help="run randomised trials (the paper's protocol); resumable JSONL results",
        description="Run each TREE on each channel for seeds S..S+N-1 with the paper's "
        "protocol. Rerunning the same command skips the trials already finished.",
    )
    p.add_argument("trees", nargs="+", metavar="TREE",
                   help="tree files (YAML) or names of shipped trees")
    p.add_argument("--channel", action="append", metavar="C",
                   help="a registered channel name, a channel file (.yaml, .svg) or all (the "
                   "paper's three); repeat or comma-separate (default: all)")
    p.add_argument("-n", "--trials", type=int, default=10, dest="n",
                   help="trials per tree and channel (default 10, as in the paper)")
    p.add_argument("--seed", type=int, default=0, help="first seed (default 0)")
    p.add_argument("--jobs", type=int, default=2,
                   help="trials in parallel (default 2; capped at this machine's CPUs unless "
                   "--address names a cluster)")
    p.add_argument("--out", default="results", help="results folder (default results/)")
    p.add_argument("--time-limit", type=float, default=600.0,
                   help="seconds of backend time per trial (default 600, the paper's)")
    p.add_argument("--period", type=float, default=0.02, help="control period, s")
    p.add_argument("--watchdog-factor", type=float, default=5.0, metavar="F",
                   help="end a trial as hung after F times its expected wall time (its time "
                   "limit over the slowest real-time factor seen, at least 60 s); default 5")
    p.add_argument("--executor", choices=("local", "ray"), default="local",
                   help="local processes (default) or a Ray cluster")
    p.add_argument("--address", default=None,
                   help="Ray cluster address (default: start a local Ray instance)")
    p.add_argument("--no-images", action="store_true",
                   help="do not save the final overhead and front images")
    p.add_argument("--tick-logs", action="store_true",
                   help="keep each trial's tick log (logs/..., for `bt-gasket replay`)")
    p.add_argument("--quiet", action="store_true", help="no progress display")
    twin = p.add_argument_group("twin (applies to every trial)")
    twin.add_argument("--twin-param", action="append", default=[], metavar="KEY=VALUE",
                      help="override a physical parameter, e.g. rope.young=1e5 (repeatable)")
    twin.add_argument("--twin-params", metavar="FILE", default=None,
                      help="a twin-parameter file (calibrate-rope's rope.yaml); --twin-param "
                      "wins over it")
    twin.add_argument("--pose", choices=("random", "fixed"), default="random",
                      help="channel pose: drawn per seed (default) or the paper's one fixed "
                      "0-degree pose, centred in the reachable area")
    twin.add_argument("--grasp", choices=("friction", "attach"), default="friction",
                      help="friction: jaws hold the rope by contact (default); attach: an "
                      "idealised weld")
    twin.add_argument("--no-freeze", action="store_true",
                      help="step physics even when nothing can touch the rope (slower)")
    twin.add_argument("--arm", choices=ARM_CHOICES, default="ur5",
                      help="the UR arm carrying the gripper, every motion checked and timed "
                      "as the robot's (default: ur5; none: the floating hand; records say which)")
    p.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    import signal
    import sys
    from pathlib import Path

    from bt_gasket.commands._tree_args import tree_path
    from bt_gasket.errors import ConfigError
    from bt_gasket.trials.batch import LOST_RERUNS, WORKER_PRELOAD, run_batch
    from bt_gasket.trials.pools import Watchdog, create_executor
    from bt_gasket.trials.progress import ProgressDisplay
    from bt_gasket.trials.tasks import make_tasks

    channels = parse_channels(args.channel)
    check_numbers(args)
    args.trees = [str(tree_path(tree)) for tree in args.trees]  # shipped names -> files
    for tree in args.trees:
        validate_tree(tree)
    from bt_gasket.backends.mujoco.options import merged_overrides
    from bt_gasket.backends.mujoco.params import TwinParams, with_overrides

    overrides = merged_overrides(args)  # the file's settings under the flags'; read once here
    try:  # a malformed or unknown parameter fails here, once, not in every trial
        with_overrides(TwinParams(), overrides)
    except ValueError as exc:
        raise ConfigError(f"--twin-param: {exc}") from None
    # The workers get the merged settings as flags, so they need not read the file (the
    # flags as typed when there is none: the fingerprints of earlier batches stay valid).
    flags = (sorted(f"{k}={v!r}" for k, v in overrides.items()) if args.twin_params
             else sorted(args.twin_param))
    backend_options = {"twin_param": flags, "grasp": args.grasp, "no_freeze": args.no_freeze}
    if args.pose == "fixed":  # only then, so earlier batches' fingerprints still match
        backend_options["pose"] = "fixed"
    if args.arm != "none":  # likewise
        backend_options["arm"] = args.arm
    executor = create_executor(args.executor, args.jobs, args.address, preload=WORKER_PRELOAD)
    tasks = make_tasks(args.trees, channels, range(args.seed, args.seed + args.n),
                       time_limit=args.time_limit, period=args.period,
                       backend_options=backend_options, save_images=not args.no_images,
                       tick_log=args.tick_logs)
    display = ProgressDisplay(enabled=not args.quiet)
    previous = signal.signal(signal.SIGTERM, _stop_like_ctrl_c)
    try:
        with display:
            report = run_batch(tasks, executor, args.out, listener=display.listener,
                               watchdog=Watchdog(factor=args.watchdog_factor))
    finally:
        signal.signal(signal.SIGTERM, previous)
    display.print_report(report, Path(args.out))
    if report.interrupted:
        print("bt-gasket: interrupted; finished trials are saved, rerun the same command "
              "to resume", file=sys.stderr)
        return 130
    if report.lost:
        print(f"bt-gasket: {len(report.lost)} trial(s) lost with their worker, each run "
              f"{1 + LOST_RERUNS} times; rerun the same command to run them again",
              file=sys.stderr)
        return 1
    return 0


MAX_SEED = 2**32 - 1


def check_numbers(args: argparse.Namespace) -> None:
    """Refuse impossible numbers up front, by the flag's name, before any trial starts."""
    import math

    from bt_gasket.errors import ConfigError

    if args.n < 1:
        raise ConfigError(f"-n {args.n}: need at least one trial")
    if args.seed < 0 or args.seed + args.n - 1 > MAX_SEED:
        raise ConfigError(f"--seed {args.seed}: seeds run from 0 to {MAX_SEED} (with -n "
                          f"{args.n}, the first seed can be at most {MAX_SEED - args.n + 1})")
    for flag, value in (("--time-limit", args.time_limit), ("--period", args.period),
                        ("--watchdog-factor", args.watchdog_factor)):
        if not (math.isfinite(value) and value > 0):
            raise ConfigError(f"{flag} {value}: must be a positive, finite number")
    if args.period > args.time_limit:
        raise ConfigError(f"--period {args.period}: longer than --time-limit "
                          f"{args.time_limit}")


def _stop_like_ctrl_c(signum: int, frame: object) -> None:
    """SIGTERM (kill, a scheduler's stop) ends the batch as cleanly as Ctrl-C does."""
    raise KeyboardInterrupt


def parse_channels(values: list[str] | None) -> list[str]:
    """`--channel a,b --channel c` or `all`, in the registry's order, with a clear error.

    A channel file is registered (and exported to the workers) and named by its `name:`.
    """
    from bt_gasket.errors import ConfigError
    from bt_gasket.geometry.channel_registry import get, is_channel_file
    from bt_gasket.geometry.channel_registry import names as registered

    names: list[str] = []
    for value in values or ["all"]:
        for name in (v.strip() for v in value.split(",")):
            if name == "all":
                names.extend(CHANNEL_CHOICES)
                continue
            if name not in registered() and not is_channel_file(name):
                raise ConfigError(f"--channel {name!r}: expected one of "
                                  f"{', '.join(registered())} or all, or a channel file "
                                  "(.yaml, .svg)")
            try:
                names.append(get(name).kind)
            except ValueError as exc:
                raise ConfigError(f"--channel {name!r}: {exc}") from None
    return [c for c in registered() if c in names]


def validate_tree(path: str) -> None:
    """Load the tree once here, so a bad file fails the batch before any trial starts."""
    from pathlib import Path

    from bt_gasket.errors import ConfigError
    from bt_gasket.tree import load_tree

    if not Path(path).is_file():
        raise ConfigError(f"{path}: no such tree file")
    load_tree(path)
