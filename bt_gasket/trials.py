"""Randomised trial batches with the paper's protocol, run anywhere, resumable, never lost.

A trial is one tree on one channel from one seed: the backend draws the scene from the seed
(channel pose anywhere reachable with yaw within +-45 degrees, gasket dropped over the top or
bottom half), the executive ticks the tree until it ends or the time limit (10 min of backend
time, as in the paper), and the outcome becomes one JSONL record plus the final overhead and
front images. Workers only compute; the driver writes, so a killed worker or a Ctrl-C loses at
most the trials in flight and never writes half a record.
"""

from __future__ import annotations

import argparse
import contextlib
import hashlib
import json
import math
import os
import socket
import sys
import tempfile
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import asdict, dataclass, field, replace
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import yaml

from bt_gasket.errors import ConfigError
from bt_gasket.executors import Crashed, Executor, Lost
from bt_gasket.trial_records import (
    ResultsFile,
    TrialRecord,
    VisionScore,
    bin_label,
    exclusive,
    json_safe,
    write_atomic,
)

CAMERAS = ("overhead", "front")
PAPER_TIME_LIMIT = 600.0
# The fork server of the local pool imports this (the code and skills as the batch starts).
WORKER_PRELOAD = ("bt_gasket.trial_preload",)


@dataclass(frozen=True)
class TrialTask:
    """What a worker needs to run one trial (picklable, no open resources)."""

    tree_path: str
    tree: str
    channel: str
    seed: int
    time_limit: float = PAPER_TIME_LIMIT
    period: float = 0.02
    backend: str = "mujoco"
    backend_options: dict[str, Any] = field(default_factory=dict)
    fingerprint: str = ""
    save_images: bool = True
    tick_log: bool = False
    run_path: str = ""  # the snapshot of the tree files the worker loads (set by run_batch)
    code_version: str = ""  # the checkout the batch started from (recorded, not fingerprinted)

    @property
    def key(self) -> str:
        return trial_key(self.tree, self.channel, self.seed)


def trial_key(tree: str, channel: str, seed: int) -> str:
    return f"{tree}/{channel}/{seed}"


def tree_name(path: str | os.PathLike[str]) -> str:
    return Path(path).stem


def tree_files(path: Path) -> list[Path]:
    """The tree file and every file it includes, recursively (for the settings fingerprint),
    and the bt_gasket_trust.yaml beside it."""
    from bt_gasket.tree.trust import TRUST_FILE

    seen: list[Path] = []
    stack = [path.resolve()]
    while stack:
        current = stack.pop()
        if current in seen or not current.is_file():
            continue
        seen.append(current)
        try:
            doc = yaml.safe_load(current.read_text())
        except yaml.YAMLError:
            continue  # the loader reports it, located, when the batch validates its trees
        includes = doc.get("include", []) if isinstance(doc, dict) else []
        if isinstance(includes, str):
            includes = [includes]
        for inc in includes if isinstance(includes, list) else []:
            stack.append((current.parent / str(inc)).resolve())
    trust = path.resolve().parent / TRUST_FILE  # what the tree may import: part of the run
    return [*seen, trust] if trust.is_file() and seen else seen


def fingerprint(tree_path: Path, settings: dict[str, Any]) -> str:
    """A short hash of the tree files' text and the settings a trial's outcome depends on."""
    digest = hashlib.sha256()
    for path in tree_files(tree_path):
        digest.update(path.name.encode())
        digest.update(path.read_bytes())
    digest.update(json.dumps(settings, sort_keys=True, default=str).encode())
    return digest.hexdigest()[:16]


def make_tasks(
    trees: Sequence[str | os.PathLike[str]],
    channels: Sequence[str],
    seeds: Iterable[int],
    *,
    time_limit: float = PAPER_TIME_LIMIT,
    period: float = 0.02,
    backend: str = "mujoco",
    backend_options: dict[str, Any] | None = None,
    save_images: bool = True,
    tick_log: bool = False,
) -> list[TrialTask]:
    """Every (tree, channel, seed) trial, the same seeds (scenes) for every tree and channel."""
    options = dict(backend_options or {})
    seed_list = list(seeds)
    names = [tree_name(t) for t in trees]
    dupes = sorted({n for n in names if names.count(n) > 1})
    if dupes:
        raise ConfigError(f"two trees share the name {dupes[0]!r}; results are keyed by the "
                          "file's stem, so give them different names")
    settings = {"time_limit": time_limit, "period": period, "backend": backend,
                "backend_options": options}
    paths = [Path(tree).resolve() for tree in trees]
    prints = {path: fingerprint(path, settings) for path in paths}
    # Seed-major order: a batch cut short still has about as many trials in every cell.
    return [
        TrialTask(str(path), tree_name(path), channel, seed, time_limit, period, backend,
                  options, prints[path], save_images, tick_log)
        for seed in seed_list
        for path in paths
        for channel in channels
    ]


@dataclass
class ResumePlan:
    todo: list[TrialTask]
    done: list[TrialRecord]
    superseded: int  # finished earlier with other settings: run again, newest record wins


def plan_resume(tasks: Sequence[TrialTask], results: ResultsFile) -> ResumePlan:
    """Skip the trials already finished with the same settings."""
    latest = results.latest()
    todo, done, superseded = [], [], 0
    for task in tasks:
        rec = latest.get(task.key)
        if rec is not None and rec.fingerprint == task.fingerprint:
            done.append(rec)
            continue
        if rec is not None:
            superseded += 1
        todo.append(task)
    return ResumePlan(todo, done, superseded)


# --- the worker side ----------------------------------------------------------------------


def run_trial(task: TrialTask) -> dict[str, Any]:
    """Run one trial to its end; never raises for a trial's own failure.

    Returns {"record": dict, "images": {camera: png bytes}, "log": tick log bytes or None}.
    A tree or backend that raises
    gives a record with status CRASH and the reason, measured as far as the backend allows.
    """
    import py_trees

    py_trees.blackboard.Blackboard.clear()  # Ray reuses workers: no state from the last trial
    started = time.perf_counter()
    record: dict[str, Any] = _base_record(task)
    images: dict[str, bytes] = {}
    backend = None
    channel_before = None
    log_dir = tempfile.TemporaryDirectory(prefix="bt-gasket-trial-") if task.tick_log else None
    log_path = Path(log_dir.name) / "ticks.jsonl" if log_dir is not None else None
    try:
        backend = _create_backend(task)
        _scene_into(record, backend)
        channel_before = _perceive_channel_before(backend, record)
        _run_tree_into(record, task, backend, log_path)
    except Exception as exc:
        record.update(status="CRASH", reason=f"{type(exc).__name__}: {exc}")
    if backend is not None:
        _measure_into(record, backend)
        frames = _capture(backend, record) if task.save_images else {}
        images = _encode(frames)
        if "overhead" in frames:
            record["vision"] = _vision(frames["overhead"], frames.get("front"), task,
                                       channel_before, record)
        try:
            backend.close()
        except Exception as exc:  # a close error must not hide the outcome
            record.setdefault("close_error", f"{type(exc).__name__}: {exc}")
    log = None
    if log_path is not None and log_dir is not None:
        log = log_path.read_bytes() if log_path.exists() else None
        log_dir.cleanup()
    record["wall_time"] = time.perf_counter() - started
    record["finished_at"] = datetime.now(UTC).isoformat(timespec="seconds")
    return {"record": json_safe(record), "images": images, "log": log}


def _base_record(task: TrialTask) -> dict[str, Any]:
    return {
        "key": task.key, "fingerprint": task.fingerprint, "tree": task.tree,
        "tree_path": task.tree_path, "channel": task.channel, "seed": task.seed,
        "backend": task.backend, "time_limit": task.time_limit, "period": task.period,
        "status": "CRASH", "reason": "not started", "host": socket.gethostname(),
        "code_version": task.code_version,
    }


def _create_backend(task: TrialTask) -> Any:
    from bt_gasket.backends import create_backend

    args = argparse.Namespace(**task.backend_options)
    args.backend = task.backend
    args.channel = task.channel
    args.seed = task.seed
    return create_backend(args)


def _scene_into(record: dict[str, Any], backend: Any) -> None:
    """The drawn scene: channel pose, and which half of the workspace the gasket fell on."""
    truth = getattr(backend, "truth", None)
    if truth is None:
        return
    t = truth()
    record["channel_pose"] = {"x": float(t.pose.x), "y": float(t.pose.y),
                              "yaw": float(t.pose.yaw)}
    from bt_gasket.geometry.workspace import REACHABLE

    centre_y = float(REACHABLE.centre[1])
    record["drop_side"] = "top" if float(t.vertices[:, 1].mean()) > centre_y else "bottom"


def _run_tree_into(record: dict[str, Any], task: TrialTask, backend: Any,
                   log_path: Path | None) -> None:
    from bt_gasket.executive import run_tree
    from bt_gasket.tree import load_tree

    root = load_tree(task.run_path or task.tree_path)
    result = run_tree(root, backend, period=task.period, time_limit=task.time_limit,
                      log_path=log_path)
    counters = {str(k): int(v) for k, v in dict(result.counters or {}).items()}
    record.update(
        status=str(result.status), reason=result.reason or None, ticks=int(result.ticks),
        backend_time=float(result.backend_time), counters=counters,
        retries=counters.get("retries", 0), recoveries=counters.get("recoveries", 0),
    )
    if "plan_steps" in counters:
        record["plan_steps"] = counters["plan_steps"]
        record["steps"] = counters.get("plan_steps_done", 0)


def _measure_into(record: dict[str, Any], backend: Any) -> None:
    """The backend's own judgement of the outcome (the twin: from ground truth)."""
    try:
        summary = dict(backend.summary())
    except Exception as exc:
        record["summary_error"] = f"{type(exc).__name__}: {exc}"
        return
    record["summary"] = summary
    for name in ("alignment", "insertion", "coverage"):
        value = summary.get(name)
        if isinstance(value, int | float) and math.isfinite(value):
            record[name] = float(value)
    record["alignment_bin"] = bin_label(record.get("alignment"))
    record["insertion_bin"] = bin_label(record.get("insertion"))
    if not record.get("backend_time"):
        with contextlib.suppress(Exception):
            record["backend_time"] = float(backend.clock.now())


def _capture(backend: Any, record: dict[str, Any]) -> dict[str, Any]:
    frames = {}
    for camera in CAMERAS:
        try:
            frames[camera] = backend.capture(camera)
        except Exception as exc:
            record.setdefault("capture_errors", {})[camera] = f"{type(exc).__name__}: {exc}"
    return frames


def _encode(frames: dict[str, Any]) -> dict[str, bytes]:
    import cv2

    out = {}
    for camera, frame in frames.items():
        ok, png = cv2.imencode(".png", frame.image[:, :, ::-1])
        if ok:
            out[camera] = png.tobytes()
    return out


def _perceive_channel_before(backend: Any, record: dict[str, Any]) -> Any:
    """The channel as the overhead camera sees it before the tree acts (for vision scores)."""
    try:
        from bt_gasket.perception import perceive_channel

        return perceive_channel(backend.capture("overhead"))
    except Exception as exc:
        record["vision_error_before"] = f"{type(exc).__name__}: {exc}"
        return None


def _vision(overhead: Any, front: Any, task: TrialTask, channel_before: Any,
            record: dict[str, Any]) -> dict[str, Any]:
    try:
        from bt_gasket.vision_metrics import score_frames

        score = score_frames(overhead, front, task.channel, channel_before)
    except Exception as exc:
        score = VisionScore(error=f"{type(exc).__name__}: {exc}")
    return score.model_dump(mode="json")


# --- the driver side ----------------------------------------------------------------------


@dataclass
class BatchReport:
    planned: int
    skipped: int
    superseded: int
    finished: list[TrialRecord] = field(default_factory=list)
    lost: list[tuple[str, str]] = field(default_factory=list)  # (key, reason)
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
) -> BatchReport:
    """Run the trials not yet finished, writing each one's images and record as it ends.

    `listener(event, payload)` hears "plan" (ResumePlan), "start" (TrialTask), "record"
    (TrialRecord) and "lost" ((TrialTask, reason)), for progress displays. Ctrl-C stops the
    trials in flight and returns the report with `interrupted` set.
    """
    with exclusive(out):
        return _run_batch(tasks, executor, ResultsFile(out), listener)


def _run_batch(tasks: Sequence[TrialTask], executor: Executor, results: ResultsFile,
               listener: Listener | None) -> BatchReport:
    plan = plan_resume(tasks, results)
    version = code_version()
    plan.todo = [replace(t, code_version=version) for t in
                 snapshot_trees(plan.todo, results.folder)]
    report = BatchReport(len(tasks), len(plan.done), plan.superseded)
    notify = listener or (lambda event, payload: None)
    notify("plan", plan)
    started = time.perf_counter()
    outcomes = executor.run(run_trial, plan.todo, on_start=lambda t: notify("start", t))
    try:
        for outcome in outcomes:
            if isinstance(outcome, Lost):
                report.lost.append((outcome.task.key, outcome.reason))
                notify("lost", (outcome.task, outcome.reason))
                continue
            if isinstance(outcome, Crashed):
                record = _crash_record(outcome.task, outcome.reason)
                results.append(record)
            else:
                record = _store(results, outcome.task, outcome.value)
            report.finished.append(record)
            notify("record", record)
    except KeyboardInterrupt:
        report.interrupted = True
    finally:
        outcomes.close()  # type: ignore[attr-defined]
        report.wall_time = time.perf_counter() - started
    return report


def code_version() -> str:
    """The git commit of this checkout (+dirty when files differ), or the package version."""
    import subprocess

    import bt_gasket

    root = Path(bt_gasket.__file__).resolve().parents[1]
    try:
        head = subprocess.run(["git", "-C", str(root), "rev-parse", "--short", "HEAD"],
                              capture_output=True, text=True, timeout=10, check=True)
        dirty = subprocess.run(["git", "-C", str(root), "status", "--porcelain", "--",
                                "bt_gasket", "skills", "trees"],
                               capture_output=True, text=True, timeout=10, check=True)
    except (OSError, subprocess.SubprocessError):
        return f"bt-gasket {getattr(bt_gasket, '__version__', '?')}"
    return head.stdout.strip() + ("+dirty" if dirty.stdout.strip() else "")


def snapshot_trees(tasks: Sequence[TrialTask], folder: Path) -> list[TrialTask]:
    """Copy each tree (with its includes) to folder/trees/FINGERPRINT/ and run that copy.

    A tree file edited while a batch runs then changes nothing in it, and the results folder
    keeps exactly what each record's fingerprint names.
    """
    copies: dict[str, str] = {}
    out = []
    for task in tasks:
        if task.tree_path not in copies:
            files = tree_files(Path(task.tree_path))
            base = Path(os.path.commonpath([f.parent for f in files]))
            target = folder / "trees" / task.fingerprint
            for f in files:
                write_atomic(target / f.relative_to(base), f.read_bytes())
            copies[task.tree_path] = str(target / Path(task.tree_path).relative_to(base))
        out.append(replace(task, run_path=copies[task.tree_path]))
    return out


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
    record = TrialRecord.model_validate(data)
    results.append(record)
    return record


def _crash_record(task: TrialTask, reason: str) -> TrialRecord:
    data = _base_record(task)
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


def task_dict(task: TrialTask) -> dict[str, Any]:
    return asdict(task)


def python_info() -> str:
    return f"Python {sys.version.split()[0]} on {socket.gethostname()} ({os.cpu_count()} CPUs)"
