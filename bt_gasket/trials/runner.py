"""Run one trial inside a worker: build the backend, run the tree, measure, capture the images.

Workers only compute and hand back a picklable outcome; the driver writes it, so a killed
worker loses at most its own trial and never writes half a record.
"""

from __future__ import annotations

import argparse
import contextlib
import math
import socket
import tempfile
import time
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from bt_gasket.evaluation.truth import bin_label, judge
from bt_gasket.evaluation.vision import VisionScore
from bt_gasket.trials.records import json_safe
from bt_gasket.trials.tasks import TrialTask
from bt_gasket.trials.truth_steps import TruthSteps

CAMERAS = ("overhead", "front")


def run_trial(task: TrialTask) -> dict[str, Any]:
    """Run one trial to its end; never raises for a trial's own failure.

    Returns {"record": dict, "images": {camera: png bytes}, "log": tick log bytes or None}.
    A tree or backend that raises gives a record with status CRASH and the reason, measured as
    far as the backend allows.
    """
    import py_trees

    py_trees.blackboard.Blackboard.clear()  # Ray reuses workers: no state from the last trial
    started = time.perf_counter()
    record: dict[str, Any] = base_record(task)
    images: dict[str, bytes] = {}
    backend = None
    channel_before = None
    log_dir = tempfile.TemporaryDirectory(prefix="bt-gasket-trial-") if task.tick_log else None
    log_path = Path(log_dir.name) / "ticks.jsonl" if log_dir is not None else None
    try:
        backend = backend_for(task)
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


def base_record(task: TrialTask) -> dict[str, Any]:
    """The fields every record has, whatever became of the trial."""
    return {
        "key": task.key, "fingerprint": task.fingerprint, "tree": task.tree,
        "tree_path": task.tree_path, "channel": task.channel, "seed": task.seed,
        "backend": task.backend, "time_limit": task.time_limit, "period": task.period,
        "status": "CRASH", "reason": "not started", "host": socket.gethostname(),
        "code_version": task.code_version,
        "twin_param": list(task.backend_options.get("twin_param", [])),
        "arm": str(task.backend_options.get("arm", "none")),
    }


def backend_for(task: TrialTask) -> Any:
    """The trial's backend. The one place that turns a task into backend options: today an
    argparse Namespace for `create_backend`, later a backend config for `make_backend`."""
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
    trace = TruthSteps(backend) if callable(getattr(backend, "truth", None)) else None
    result = run_tree(root, backend, period=task.period, time_limit=task.time_limit,
                      log_path=log_path, observers=[trace] if trace is not None else [])
    if trace is not None:
        record["truth_steps"] = trace.entries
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
    """The backend's own judgement of the outcome (the twin: from ground truth).

    Only shares in [0, 1] are taken; the bins come from the records' one binning function.
    """
    try:
        summary = dict(judge(backend))
    except Exception as exc:
        record["summary_error"] = f"{type(exc).__name__}: {exc}"
        return
    record["summary"] = summary
    for name in ("alignment", "insertion", "coverage"):
        value = summary.get(name)
        if isinstance(value, int | float) and math.isfinite(value) and 0.0 <= value <= 1.0:
            record[name] = float(value)
    if getattr(backend, "arm", None) is not None:  # the twin's UR arm: its refused motions
        record["arm_refusals"] = int(backend.arm.refusals)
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
        from bt_gasket.evaluation.vision import score_frames

        score = score_frames(overhead, front, task.channel, channel_before)
    except Exception as exc:
        score = VisionScore(error=f"{type(exc).__name__}: {exc}")
    return score.model_dump(mode="json")
