"""The tick loop: one tick per control period of backend time, then `backend.advance(period)`.

The run ends on SUCCESS or FAILURE of the root, on the time limit (backend time, so a twin
running faster than real time gets the same budget as the robot), or on Ctrl-C. Whatever the
end, RUNNING behaviours are terminated and `backend.stop()` is called. Observers (the live
view, the JSONL log, the run's counters) see every status change and blackboard write after
each tick; the loop itself knows nothing of skills or plans (bt_gasket.events).
"""

from __future__ import annotations

import contextlib
import signal
import threading
import time
import warnings
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

import py_trees
from py_trees.behaviour import Behaviour
from py_trees.common import Status

from bt_gasket import blackboard as bb
from bt_gasket import events
from bt_gasket.evaluation.truth import judge
from bt_gasket.events import RunResult
from bt_gasket.tree.nodes import Counted

__all__ = ["RunResult", "run_tree"]

_WRITES = {"WRITE", "INITIALISED"}
_MOVED = ("Observer", "StatusChange", "TickFrame", "walk")


def __getattr__(name: str) -> Any:
    """The event types and walk moved to bt_gasket.events; the old path warns for a release."""
    if name in _MOVED:
        warnings.warn(f"bt_gasket.executive.{name} moved to bt_gasket.events.{name}",
                      DeprecationWarning, stacklevel=2)
        return getattr(events, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


class _Tracker:
    """Status and feedback changes: those yielded during the tick, and resets found after it.

    Every yield that ends a node's run is kept in `finished`, for the counters, so a skill
    that succeeds twice in one tick (recovered and re-run) counts twice though its status did
    not change.
    """

    def __init__(self, nodes: Sequence[Behaviour]) -> None:
        self.nodes = list(nodes)
        self.index = {id(n): i for i, n in enumerate(self.nodes)}
        self.last = [Status.INVALID] * len(self.nodes)
        self.feedback = [""] * len(self.nodes)
        self.changes: list[events.StatusChange] = []
        self.finished: list[tuple[int, str]] = []
        # Outside its own tick (where it is yielded and seen) a node's status changes only
        # in its stop(): a parent halting it, a reset. With each node's stop() watched, a
        # scan reads only the nodes stopped since the last one, not all of them (a tree of
        # 1,300 nodes: 100-260 us a tick); None: not watching, every scan reads every node.
        self.stopped: list[int] | None = None
        self._full = True  # the first scan after watching reads every node

    def watch(self) -> None:
        """Note each node's stop() calls (an instance attribute over the method)."""
        stopped: list[int] = []
        for i, node in enumerate(self.nodes):
            if not hasattr(node, "__dict__") or "stop" in vars(node):
                self.unwatch()
                return  # stop already replaced on the instance: leave it, read every node
            method = node.stop

            def stop(*args: Any, _i: int = i, _method: Any = method, **kwargs: Any) -> None:
                stopped.append(_i)
                _method(*args, **kwargs)

            stop.watched = True  # type: ignore[attr-defined]
            vars(node)["stop"] = stop
        self.stopped, self._full = stopped, True

    def unwatch(self) -> None:
        for node in self.nodes:
            if getattr(vars(node).get("stop"), "watched", False):
                del node.stop
        self.stopped = None

    def seen(self, node: Behaviour) -> None:
        i = self.index.get(id(node))
        if i is None:
            return
        status = node.status
        if status is not self.last[i]:
            self._record(i, node, True)
        elif node.feedback_message != self.feedback[i]:
            self._record(i, node, False)
        elif status is Status.RUNNING:
            return  # the common case: still running, nothing new
        if status is not Status.RUNNING:
            self.finished.append((i, status.name))

    def scan(self, full: bool = False) -> None:
        if self.stopped is not None:
            if not (full or self._full):
                stopped = sorted(set(self.stopped))
                self.stopped.clear()
                for i in stopped:  # the full scan's order: by index
                    if self.nodes[i].status is not self.last[i]:
                        self._record(i, self.nodes[i], True)
                return
            self.stopped.clear()
            self._full = False
        statuses = [node.status for node in self.nodes]
        if statuses == self.last:  # the common case: nothing was reset outside the tick
            return
        for i, (status, before) in enumerate(zip(statuses, self.last, strict=True)):
            if status is not before:
                self._record(i, self.nodes[i], True)

    def _record(self, i: int, node: Behaviour, changed: bool) -> None:
        self.last[i] = node.status
        self.feedback[i] = node.feedback_message
        self.changes.append(events.StatusChange(i, node.status.name, node.feedback_message,
                                                changed))

    def take(self) -> tuple[list[events.StatusChange], list[tuple[int, str]]]:
        changes, self.changes = self.changes, []
        finished, self.finished = self.finished, []
        return changes, finished


def _take_writes() -> list[tuple[str, str, Any]]:
    stream = py_trees.blackboard.Blackboard.activity_stream
    if stream is None or not stream.data:
        return []
    writes = [(item.key, item.client_name, item.current_value) for item in stream.data
              if getattr(item.activity_type, "value", item.activity_type) in _WRITES]
    stream.clear()
    return writes


def _record_failure(skill: str, reason: str, now: float, code: bb.FailureCode) -> None:
    py_trees.blackboard.Blackboard.set(bb.LAST_FAILURE, bb.Failure(
        skill=skill, reason=reason, time=now, code=code))


def run_tree(root: Behaviour, backend: Any, *, period: float = 0.02, time_limit: float = 600.0,
             view: events.Observer | None = None, log_path: str | Path | None = None,
             observers: Sequence[events.Observer] = ()) -> RunResult:
    """Tick root against backend until it finishes, the time limit, or Ctrl-C.

    `observers` (beyond the view and the log) see every tick too, e.g. the trials' truth trace.

    Starts from a clean blackboard, calls `setup(backend=backend)` on every node, and after
    every tick calls `backend.advance(period)`. Never raises for a failing tree: an exception
    in a node becomes FAILURE with the reason on /last_failure.
    """
    if period <= 0:
        raise ValueError(f"period must be > 0 s, got {period}")
    board = py_trees.blackboard.Blackboard
    board.storage.clear()
    board.activity_stream = None
    # the counters first: they fill the result's counters before the others see it
    watchers: list[events.Observer] = events.default_counters()
    if view is not None:
        watchers.append(view)
    watchers.extend(observers)
    if log_path is not None:
        from bt_gasket.ticklog import JsonlLog

        watchers.append(JsonlLog(log_path))
        board.enable_activity_stream(maximum_size=1_000_000)

    nodes = [node for _, node in events.walk(root)]
    if root.status != Status.INVALID:
        root.stop(Status.INVALID)  # a tree run before starts afresh
    for node in nodes:
        if isinstance(node, Counted):
            node.used = 0
    tracker = _Tracker(nodes)
    tracker.watch()
    for observer in watchers:
        observer.start(root, nodes)

    clock = backend.clock
    start_time = float(clock.now())
    start_wall = time.perf_counter()
    ticks = 0
    status, reason = "FAILURE", ""

    def elapsed() -> float:
        return float(clock.now()) - start_time

    observer_errors: list[str] = []

    def publish(halted: bool = False) -> None:
        changes, finished = tracker.take()
        frame = events.TickFrame(ticks, elapsed(), time.perf_counter() - start_wall, changes,
                          _take_writes(), halted, finished)
        for observer in list(watchers):
            try:
                observer.tick(frame)
            except Exception as exc:  # a broken view or a full disk must not stop the robot
                watchers.remove(observer)
                observer_errors.append(f"{type(observer).__name__} stopped: "
                                       f"{type(exc).__name__}: {exc}")

    try:
        failed_setup = _setup(nodes, backend)
        if failed_setup:
            status, reason = "FAILURE", failed_setup
        else:
            while True:
                if elapsed() >= time_limit - 1e-9:
                    status = "TIMEOUT"
                    reason = f"time limit of {time_limit:g} s of backend time reached"
                    break
                ticks += 1
                try:
                    seen = tracker.seen
                    for node in root.tick():
                        seen(node)
                except Exception as exc:
                    reason = f"{type(exc).__name__} in the tree: {exc}"
                    _record_failure("executive", reason, float(clock.now()),
                                    bb.FailureCode.EXCEPTION)
                    status = "FAILURE"
                    break
                tracker.scan()
                publish()
                if root.status in (Status.SUCCESS, Status.FAILURE):
                    status = root.status.name
                    reason = _reason(root) if status == "FAILURE" else ""
                    break
                try:
                    backend.advance(period)
                except Exception as exc:
                    status, reason = "FAILURE", f"backend: {type(exc).__name__}: {exc}"
                    _record_failure(getattr(backend, "name", "backend"), reason,
                                    float(clock.now()), bb.FailureCode.BACKEND)
                    break
    except KeyboardInterrupt:
        status, reason = "INTERRUPTED", "interrupted (Ctrl-C)"
    finally:
        tracker.scan(full=True)
        publish()  # whatever the last (perhaps interrupted) tick did
        with _no_interrupts():
            reason = _shut_down(root, backend, reason)
        tracker.scan(full=True)
        tracker.unwatch()
        publish(halted=True)

    reason = "; ".join(r for r in (reason, *observer_errors) if r)
    result = RunResult(status, reason, ticks, elapsed(), time.perf_counter() - start_wall,
                       _summary(backend))
    for observer in watchers:
        try:
            observer.end(result)
        except Exception as exc:
            result.reason = "; ".join(r for r in (result.reason, f"{type(observer).__name__} "
                                                  f"failed at the end: {exc}") if r)
    if log_path is not None:
        board.activity_stream = None
    return result


@contextlib.contextmanager
def _no_interrupts() -> Iterator[None]:
    """Hold Ctrl-C while the tree halts and the backend stops, so both always finish."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


def _setup(nodes: Sequence[Behaviour], backend: Any) -> str:
    for node in nodes:
        try:
            node.setup(backend=backend)
        except Exception as exc:
            return f"setup of {node.name} failed: {type(exc).__name__}: {exc}"
    return ""


def _shut_down(root: Behaviour, backend: Any, reason: str) -> str:
    """Terminate RUNNING behaviours and stop the backend; a failure here joins the reason."""
    problems = []
    try:
        if root.status == Status.RUNNING or any(
                n.status == Status.RUNNING for _, n in events.walk(root)):
            root.stop(Status.INVALID)
    except Exception as exc:
        problems.append(f"terminating the tree raised {type(exc).__name__}: {exc}")
    try:
        backend.stop()
    except Exception as exc:
        problems.append(f"backend.stop() raised {type(exc).__name__}: {exc}")
    return "; ".join([reason, *problems]) if problems else reason


def _reason(root: Behaviour) -> str:
    failure = py_trees.blackboard.Blackboard.storage.get(bb.LAST_FAILURE)
    if isinstance(failure, bb.Failure):
        return f"{failure.skill}: {failure.reason}"
    return f"{root.name} returned FAILURE" + (
        f" ({root.feedback_message})" if root.feedback_message else "")


def _summary(backend: Any) -> dict[str, Any]:
    try:
        return dict(judge(backend))
    except Exception as exc:
        return {"summary_error": f"{type(exc).__name__}: {exc}"}
