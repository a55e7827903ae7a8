"""`bt-gasket bench trials`: wall seconds per trial per channel, and trials per hour.

Runs real trials (trees/binary_plus.yaml, with recovery, or the first strategy tree found, on the
twin) with the local executor and `--jobs` workers, n per channel (2 by default, 1 with
--quick), seeds from --seed, into a temporary results folder, and projects the time of the
paper's 90-trial table at the measured rate, and of the 180-trial one (those 90 procedural
trials plus the recovery trees' 90) that the speed goal is set on.
"""

from __future__ import annotations

import argparse
import os
import platform
import tempfile
from pathlib import Path

from bt_gasket.errors import ConfigError
from bt_gasket.geometry.channels import CHANNEL_KINDS

TREE_DIR = Path(__file__).resolve().parents[2] / "trees"
PREFERRED = ("binary_plus.yaml", "binary.yaml",
             "unidirectional.yaml")
CHANNELS = CHANNEL_KINDS  # the default; `bench trials --channel NAME|FILE` picks others


def bench_tree() -> Path:
    override = os.environ.get("BT_GASKET_BENCH_TREE")
    if override:
        return Path(override)
    for name in PREFERRED:
        if (TREE_DIR / name).is_file():
            return TREE_DIR / name
    raise ConfigError(f"no strategy tree in {TREE_DIR} (looked for {', '.join(PREFERRED)}); "
                      "set BT_GASKET_BENCH_TREE=path/to/tree.yaml")


def _channels(args: argparse.Namespace) -> list[str]:
    """`bench --channel NAME|FILE` (repeatable), else the paper's three."""
    from bt_gasket.geometry.channel_registry import get

    given = getattr(args, "channel", None) or []
    try:
        return [get(c).kind for c in given] if given else list(CHANNEL_KINDS)
    except ValueError as exc:
        raise ConfigError(f"--channel: {exc}") from None


def run(args: argparse.Namespace) -> dict:
    from bt_gasket.trials.batch import WORKER_PRELOAD, run_batch
    from bt_gasket.trials.pools import create_executor
    from bt_gasket.trials.tasks import make_tasks

    tree = bench_tree()
    per_channel = args.n if args.n is not None else (1 if args.quick else 2)
    if per_channel < 1:
        raise ConfigError(f"-n {per_channel}: need at least one trial per channel")
    seeds = range(args.seed, args.seed + per_channel)
    channels = _channels(args)
    tasks = make_tasks([tree], channels, seeds)
    executor = create_executor("local", args.jobs, preload=WORKER_PRELOAD)
    with tempfile.TemporaryDirectory(prefix="bt-gasket-bench-") as out:
        report = run_batch(tasks, executor, out)
    if report.interrupted:
        raise KeyboardInterrupt
    records = report.finished
    if not records:
        raise ConfigError("no trial finished; see `bt-gasket trials` for the reasons")
    per: dict[str, dict[str, float]] = {}
    for channel in channels:
        mine = [r for r in records if r.channel == channel]
        if not mine:
            continue
        wall = sum(r.wall_time for r in mine) / len(mine)
        sim = sum(r.backend_time for r in mine) / len(mine)
        per[channel] = {
            "wall_s_per_trial": round(wall, 2),
            "backend_s_per_trial": round(sim, 2),
            "realtime_factor": round(sim / wall, 2) if wall > 0 else 0.0,
            "trials": len(mine),
            "successes": sum(r.status == "SUCCESS" for r in mine),
        }
    rate = len(records) / report.wall_time * 3600 if report.wall_time > 0 else 0.0
    return {
        "tree": tree.name,
        "jobs": executor.jobs,
        "channels": per,
        "batch_wall_s": round(report.wall_time, 1),
        "trials_per_hour": round(rate, 1),
        "table_90_trials_min": round(90 / rate * 60, 1) if rate else None,
        "table_180_trials_min": round(180 / rate * 60, 1) if rate else None,
        "crashed": len(report.crashed),
        "lost": len(report.lost),
        "machine": f"{platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, "
                   f"Python {platform.python_version()}",
    }
