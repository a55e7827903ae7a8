"""`bt-gasket bench executive`: the executive's own cost per tick on a 200-node tree.

The backend is a bare clock (advance adds dt), so what is timed is ticking the tree, tracking
status changes and drawing: everything the executive adds on top of the twin or the robot.
The tree is what strategy trees look like: a reactive guard re-checked every tick over a
sequence of retry/recovery subtrees whose leaves stay RUNNING for several ticks.
"""

from __future__ import annotations

import argparse
import io
import statistics
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from py_trees.common import Status
from rich.console import Console

from bt_gasket.events import walk
from bt_gasket.executive import run_tree
from bt_gasket.skill import Skill
from bt_gasket.tree import load_tree_string
from bt_gasket.view import LineView, LiveView, TreeModel, render

NODES = 200
GOAL_US = 300.0


class Work(Skill):
    """RUNNING for `ticks` ticks, then SUCCESS: a motion's shape, without the motion."""

    skill_name = "bench_work"

    def initialise(self) -> None:
        self.left = 4

    def update(self) -> Status:
        self.left -= 1
        self.feedback_message = f"{self.left} ticks left"
        return Status.RUNNING if self.left > 0 else Status.SUCCESS


class Check(Skill):
    """Always SUCCESS: a guard condition re-checked every tick."""

    skill_name = "bench_check"

    def update(self) -> Status:
        return Status.SUCCESS


class _Clock:
    def __init__(self) -> None:
        self.t = 0.0

    def now(self) -> float:
        return self.t


class NullBackend:
    """Only a clock: advance() adds dt, every other call does nothing."""

    name = "null"

    def __init__(self) -> None:
        self.clock = _Clock()

    def advance(self, dt: float) -> None:
        self.clock.t += dt

    def stop(self) -> None:
        pass

    def summary(self) -> dict[str, object]:
        return {}

    def close(self) -> None:
        pass


def bench_tree_yaml(steps: int = 27) -> str:
    """A tree of exactly NODES nodes (asserted by the caller)."""
    work = f"{__name__}:Work"
    check = f"{__name__}:Check"
    step = (f"  step:\n    tree:\n      recovery:\n        children:\n"
            f"          - retry: {{num_failures: 3, child: {{sequence: {{children: "
            f"[{work}, {work}, {check}]}}}}}}\n"
            f"          - {work}\n")
    body = ", ".join("step" for _ in range(steps))
    guards = ", ".join(check for _ in range(6))
    return (f"version: 1\nsubtrees:\n{step}root:\n  repeat:\n    num_success: -1\n"
            f"    child:\n      reactive_sequence:\n        children:\n"
            f"          - sequence: {{children: [{guards}]}}\n"
            f"          - sequence: {{children: [{body}]}}\n"
            f"          - {check}\n")


def _time_run(view: Any, ticks: int, log: Path | None = None) -> float:
    root = load_tree_string(bench_tree_yaml(), file="bench.yaml")
    result = run_tree(root, NullBackend(), period=0.02, time_limit=ticks * 0.02 - 1e-6,
                      view=view, log_path=log)
    return result.wall_time / max(result.ticks, 1) * 1e6


def _live_view() -> LiveView:
    return LiveView(Console(file=io.StringIO(), force_terminal=True, width=120, height=60,
                            color_system="truecolor"))


def run(args: argparse.Namespace) -> dict[str, Any]:
    root = load_tree_string(bench_tree_yaml(), file="bench.yaml")
    count = sum(1 for _ in walk(root))
    if count != NODES:
        raise RuntimeError(f"bench tree has {count} nodes, expected {NODES}")
    ticks = args.n or (500 if args.quick else 5000)
    repeats = 1 if args.quick else 3
    with tempfile.TemporaryDirectory() as tmp:
        log = Path(tmp) / "bench.jsonl"
        cases: dict[str, Callable[[], float]] = {
            "no_view": lambda: _time_run(None, ticks),
            "live_view": lambda: _time_run(_live_view(), ticks),
            "line_view": lambda: _time_run(LineView(Console(file=io.StringIO(), width=120)),
                                           ticks),
            "jsonl_log": lambda: _time_run(None, ticks, log),
        }
        per_tick = {name: min(case() for _ in range(repeats)) for name, case in cases.items()}
    for node in root.iterate():
        node.setup(backend=NullBackend())
    for _ in range(57):  # mid-run: some subtrees done, one running, the rest not yet ticked
        for _node in root.tick():
            pass
    model = TreeModel.from_root(root)
    console = Console(file=io.StringIO(), force_terminal=True, width=120, color_system="truecolor")
    draws = []
    for _ in range(5 if args.quick else 20):
        start = time.perf_counter()
        console.print(render(model, "bench", max_rows=54))
        draws.append(time.perf_counter() - start)
    return {
        "nodes": count,
        "ticks": ticks,
        "us_per_tick": {k: round(v, 1) for k, v in per_tick.items()},
        "live_view_redraw_ms": round(statistics.median(draws) * 1e3, 2),
        "live_view_refresh_hz": 10,
        "goal_us_per_tick_with_view": GOAL_US,
        "meets_goal": per_tick["live_view"] < GOAL_US,
    }
