"""Drive a batch: plan the trials still to run, hand them to a pool, store each outcome.

The driver is the only writer: images first (by rename), then the record that names them.
A trial whose worker was lost (killed from outside, its fork server or Ray node gone) is run
again, up to LOST_RERUNS times; a full disk ends the batch with every record written whole.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from bt_gasket.errors import BtGasketError
from bt_gasket.trials.pools import Crashed, Executor, Lost, Watchdog
from bt_gasket.trials.records import (
    DiskFullError,
    ResultsFile,
    TrialRecord,
    exclusive,
    is_disk_full,
    plan_resume,
    write_atomic,
)
from bt_gasket.trials.runner import base_record, run_trial
from bt_gasket.trials.tasks import TrialTask, code_version, snapshot_trees

# The fork server of the local pool imports this (the code and skills as the batch starts).
WORKER_PRELOAD = ("bt_gasket.trials.preload",)
LOST_RERUNS = 2  # a trial lost this many times more stays lost (exit 1; the next run retries)


@dataclass
class BatchReport:
    planned: int
    skipped: int
    superseded: int
    finished: list[TrialRecord] = field(default_factory=list)
    lost: list[tuple[str, str]] = field(default_factory=list)  # (key, reason), never finished
    reruns: int = 0  # lost trials run again within the batch
    interrupted: bool = False
    wall_time: float = 0.0

    @property
    def crashed(self) -> list[TrialRecord]:
        return [r for r in self.finished if r.status == "CRASH"]


Listener = Callable[[str, Any], None]


def run_batch(
    tasks: Sequence[TrialTask],
    executor: Executor,
    out: str | os.PathLike[str],
    *,
    listener: Listener | None = None,
    watchdog: Watchdog | None = None,
) -> BatchReport:
    """Run the trials not yet finished, writing each one's images and record as it ends.

    `listener(event, payload)` hears "plan" (ResumePlan), "start" (TrialTask), "record"
    (TrialRecord), "rerun" ((TrialTask, reason): lost, runs again) and "lost" ((TrialTask,
    reason): lost for good), for progress displays. Ctrl-C stops the trials in flight and
    returns the report with `interrupted` set. `watchdog` ends trials that outlive it
    (default: Watchdog()).
    """
    with exclusive(out):
        results = ResultsFile(out)
        try:
            return _run_batch(tasks, executor, results, listener, watchdog or Watchdog())
        except OSError as exc:
            raise _write_error(exc, results) from None


def _write_error(exc: OSError, results: ResultsFile) -> BtGasketError:
    safe = results.count() if results.path.exists() else 0
    where = f"{safe} finished trial(s) are safe in {results.path}"
    if is_disk_full(exc):
        return DiskFullError(f"disk full: {where}")
    name = f" {exc.filename}" if exc.filename else ""
    return BtGasketError(f"cannot write{name}: {exc.strerror or exc}; {where}")


def _run_batch(tasks: Sequence[TrialTask], executor: Executor, results: ResultsFile,
               listener: Listener | None, watchdog: Watchdog) -> BatchReport:
    import time

    plan = plan_resume(tasks, results)
    version = code_version()
    todo = [replace(t, code_version=version) for t in snapshot_trees(plan.todo, results.folder)]
    report = BatchReport(len(tasks), len(plan.done), plan.superseded)
    notify = listener or (lambda event, payload: None)
    notify("plan", plan)
    started = time.perf_counter()
    try:
        for attempt in range(LOST_RERUNS + 1):
            last = attempt == LOST_RERUNS
            todo = _run_round(todo, executor, results, report, notify, watchdog, last)
            if not todo or report.interrupted:
                break
            report.reruns += len(todo)
    finally:
        report.wall_time = time.perf_counter() - started
    return report


def _run_round(todo: list[TrialTask], executor: Executor, results: ResultsFile,
               report: BatchReport, notify: Listener, watchdog: Watchdog,
               last: bool) -> list[TrialTask]:
    """One pass over `todo`; returns the trials lost in it (to run again unless `last`)."""
    lost: list[TrialTask] = []
    outcomes = executor.run(run_trial, todo, on_start=lambda t: notify("start", t),
                            wall_limit=watchdog)
    try:
        for outcome in outcomes:
            if isinstance(outcome, Lost):
                lost.append(outcome.task)
                if last:
                    report.lost.append((outcome.task.key, outcome.reason))
                notify("lost" if last else "rerun", (outcome.task, outcome.reason))
                continue
            if isinstance(outcome, Crashed):
                record = _crash_record(outcome.task, outcome.reason)
                results.append(record)
            else:
                record = _store(results, outcome.task, outcome.value)
                watchdog.observe(record.backend_time, record.wall_time)
            report.finished.append(record)
            notify("record", record)
    except KeyboardInterrupt:
        report.interrupted = True
    finally:
        outcomes.close()  # type: ignore[attr-defined]
    return [] if last else lost


def _store(results: ResultsFile, task: TrialTask, value: dict[str, Any]) -> TrialRecord:
    """Images first (by rename), then the record that names them."""
    data = dict(value["record"])
    if task.run_path:
        data["tree_snapshot"] = os.path.relpath(task.run_path, results.folder)
    paths: dict[str, str] = {}
    for camera, png in dict(value.get("images", {})).items():
        rel = Path("images") / task.tree / task.channel / f"seed{task.seed:04d}_{camera}.png"
        write_atomic(results.folder / rel, png)
        paths[camera] = str(rel)
    data["images"] = paths
    if value.get("log"):
        rel = Path("logs") / task.tree / task.channel / f"seed{task.seed:04d}.jsonl"
        write_atomic(results.folder / rel, value["log"])
        data["tick_log"] = str(rel)
    try:
        record = TrialRecord.model_validate(data)
    except ValidationError as exc:  # the worker measured something impossible: say what
        err = exc.errors()[0]
        where = ".".join(str(p) for p in err.get("loc", ()))
        record = _crash_record(task, f"invalid record from the worker: {where}: "
                                     f"{err.get('msg', 'invalid')}")
    results.append(record)
    return record


def _crash_record(task: TrialTask, reason: str) -> TrialRecord:
    data = base_record(task)
    data.update(status="CRASH", reason=reason,
                finished_at=datetime.now(UTC).isoformat(timespec="seconds"))
    return TrialRecord.model_validate(data)


def describe(record: TrialRecord) -> str:
    """One line per finished trial, for logs and the progress display."""
    def pct(v: float | None) -> str:
        return "  -" if v is None else f"{v:4.0%}"

    def secs(v: float) -> str:
        return f"{v:.0f}" if v >= 10 else f"{v:.1f}"

    line = (f"{record.tree} {record.channel} seed {record.seed}: {record.status} "
            f"align {pct(record.alignment)} ins {pct(record.insertion)} "
            f"({secs(record.backend_time)} s sim, {secs(record.wall_time)} s wall)")
    if record.status != "SUCCESS" and record.reason:
        line += f" - {record.reason}"
    return line
