"""The JSONL tick log: written by an observer during a run, read back as frames to replay.

One JSON object a line: a `start` record naming every node, a `status` or `feedback` record
per change, a `write` record per blackboard write, and an `end` record with the result. A run
killed mid-way still leaves a log to replay (every tick with news is flushed). Replay feeds
the logged frames to any `ReplayObserver` (the live and line views), so it draws what the run
drew.
"""

from __future__ import annotations

import dataclasses
import json
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any

import numpy as np
from py_trees.behaviour import Behaviour
from pydantic import BaseModel

from bt_gasket.errors import BtGasketError
from bt_gasket.events import NodeInfo, ReplayObserver, RunResult, StatusChange, TickFrame, describe

__all__ = ["LOG_VERSION", "JsonlLog", "Log", "read_log", "replay", "to_json"]

LOG_VERSION = 1


class JsonlLog:
    """Every status change and blackboard write, one JSON object a line, with backend time."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self.file: IO[str] | None = None

    def _write(self, record: dict[str, Any]) -> None:
        if self.file is not None:
            self.file.write(json.dumps(record, default=repr) + "\n")

    def start(self, root: Behaviour, nodes: Sequence[Behaviour]) -> None:
        try:
            self.file = self.path.open("w", encoding="utf-8")
        except OSError as exc:
            raise BtGasketError(f"cannot write the log {self.path}: {exc.strerror}") from None
        self._write({"event": "start", "version": LOG_VERSION, "nodes": [
            {"id": i, "parent": n.parent, "depth": n.depth, "name": n.name, "kind": n.kind}
            for i, n in enumerate(describe(root))]})

    def tick(self, frame: TickFrame) -> None:
        t = round(frame.time, 6)
        for c in frame.changes:
            record: dict[str, Any] = {"event": "status" if c.changed else "feedback",
                                      "tick": frame.tick, "t": t, "node": c.node,
                                      "status": c.status, "feedback": c.feedback}
            if frame.halted:
                record["halted"] = True
            self._write(record)
        for key, writer, value in frame.writes:
            self._write({"event": "write", "tick": frame.tick, "t": t, "key": key,
                         "by": writer, "value": to_json(value)})
        if self.file is not None and (frame.changes or frame.writes):
            self.file.flush()  # a run killed mid-way still leaves a log to replay

    def end(self, result: RunResult) -> None:
        self._write({"event": "end", "tick": result.ticks, "t": round(result.backend_time, 6),
                     "wall": round(result.wall_time, 6), "status": result.status,
                     "reason": result.reason, "summary": to_json(result.summary),
                     "counters": result.counters})
        if self.file is not None:
            self.file.close()
            self.file = None


def to_json(value: Any) -> Any:
    """A JSON-able form: pydantic models dumped, big arrays summarised by shape."""
    if isinstance(value, BaseModel):
        try:
            return value.model_dump(mode="json")
        except Exception:  # a model with a field pydantic cannot dump
            return repr(value)
    if isinstance(value, np.ndarray):
        if value.size <= 64:
            return np.round(value, 6).tolist() if value.dtype.kind == "f" else value.tolist()
        return {"array": list(value.shape), "dtype": str(value.dtype)}
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {"type": type(value).__name__, **{
            f.name: to_json(getattr(value, f.name)) for f in dataclasses.fields(value)}}
    if isinstance(value, Mapping):
        return {str(k): to_json(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [to_json(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    if value is None or isinstance(value, str | int | float | bool):
        return value
    return repr(value)


# --- reading and replay ---------------------------------------------------------------------


@dataclass
class Log:
    """A parsed tick log: the nodes, the frames in tick order, and the end record if any."""

    nodes: list[dict[str, Any]]
    frames: list[TickFrame]
    end: dict[str, Any] | None

    def node_infos(self) -> list[NodeInfo]:
        return _node_infos(self.nodes)

    def result(self) -> RunResult | None:
        """The logged result, or None for a log of a run killed before its end."""
        end = self.end
        if end is None:
            return None
        return RunResult(str(end.get("status", "?")), str(end.get("reason", "")),
                         int(end.get("tick", 0)), float(end.get("t", 0.0)),
                         float(end.get("wall", 0.0)), dict(end.get("summary") or {}),
                         dict(end.get("counters") or {}))


def _node_infos(nodes: Sequence[Mapping[str, Any]]) -> list[NodeInfo]:
    return [NodeInfo(int(n["depth"]), int(n["parent"]), str(n["name"]), str(n["kind"]))
            for n in nodes]


def read_log(path: str | Path) -> Log:
    """Parse a tick log; BtGasketError (one line, with the line number) when it is malformed."""
    path = Path(path)
    try:
        lines = path.read_text(encoding="utf-8").splitlines()
    except OSError as exc:
        raise BtGasketError(f"cannot read the log {path}: {exc.strerror}") from None
    nodes: list[dict[str, Any]] | None = None
    frames: dict[tuple[int, bool], TickFrame] = {}
    end = None
    for number, line in enumerate(lines, 1):
        if not line.strip():
            continue
        try:
            record = json.loads(line)
            event = record["event"]
            if event == "start":
                nodes = list(record["nodes"])
                _node_infos(nodes)  # every node must be well formed before replay starts
            elif event in ("status", "feedback", "write"):
                tick = int(record["tick"])
                halted = bool(record.get("halted", False))
                frame = frames.setdefault((tick, halted), TickFrame(
                    tick, float(record["t"]), 0.0, [], [], halted))
                if event != "write":
                    node = int(record["node"])
                    if nodes is None or not 0 <= node < len(nodes):
                        raise ValueError(f"node {node} is not in the tree")
                    frame.changes.append(StatusChange(node, str(record["status"]),
                                                      str(record.get("feedback", "")),
                                                      event == "status"))
                else:
                    frame.writes.append((str(record["key"]), str(record.get("by", "")),
                                         record.get("value")))
            elif event == "end":
                end = record
        except (ValueError, KeyError, TypeError) as exc:
            raise BtGasketError(f"{path}:{number}: not a bt-gasket tick log line ({exc})") from None
    if nodes is None:
        raise BtGasketError(f"{path}: no start record; is this a `bt-gasket run --log` file?")
    return Log(nodes, [frames[k] for k in sorted(frames)], end)


def replay(log: Log, observer: ReplayObserver, speed: float = 1.0,
           pause_at_failures: bool = False,
           wait: Callable[[TickFrame], None] | None = None) -> None:
    """Feed the logged ticks to observer at speed x backend time (0: as fast as possible)."""
    observer.start_replay(log.node_infos())
    previous = log.frames[0].time if log.frames else 0.0
    started = time.perf_counter()
    for frame in log.frames:
        if speed > 0 and frame.time > previous:
            time.sleep((frame.time - previous) / speed)
        previous = frame.time
        frame.wall = time.perf_counter() - started
        observer.tick(frame)
        if pause_at_failures and any(c.status == "FAILURE" for c in frame.changes):
            draw = getattr(observer, "draw", None)
            if draw is not None:
                draw()
            (wait or _wait_for_enter)(frame)
    result = log.result()
    if result is not None:
        observer.end(result)


def _wait_for_enter(frame: TickFrame) -> None:
    if sys.stdin.isatty():
        input(f"paused at a failure (tick {frame.tick}, {frame.time:.2f} s); Enter to go on ")
