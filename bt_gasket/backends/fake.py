"""A backend with no physics: a clock, motions that take a set time, and scripted failures.

For testing trees and the executive without the twin or the robot (as dm_control's tests run
against a step counter): it implements the whole `Backend` protocol, so skills run unchanged.
Every motion ends `motion_time` seconds of backend time after it starts, with SUCCESS, or with
FAILURE where `failures` names its kind (`{"Grasp": "closed on nothing"}`); `infos` gives what
a finished motion measured (`{"PressUntil": {"contact_z": 0.021, "peak_force": 40.0}}`).
There is no camera: `capture` raises, so a perceive skill fails with the reason.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from py_trees.common import Status

from bt_gasket.backends.base import Frame, Motion, MoveTo, Pose
from bt_gasket.errors import BackendError

__all__ = ["FakeBackend", "FakeClock", "FakeMotion"]

HOME = Pose(0.0, -0.4, 0.3, 0.0)


class FakeClock:
    """Backend time that moves only when the backend advances."""

    def __init__(self) -> None:
        self.t = 0.0

    def now(self) -> float:
        return self.t


@dataclass
class FakeMotion:
    """A motion in progress on the fake backend: done at `end`, or failed with `failure`."""

    motion: Motion
    clock: FakeClock
    end: float
    failure: str | None = None
    info: dict[str, float] = field(default_factory=dict)
    result: dict[str, float] = field(default_factory=dict)
    cancelled: bool = False

    @property
    def running(self) -> bool:
        return not self.cancelled and self.clock.now() < self.end - 1e-9

    def poll(self) -> tuple[Status, str]:
        what = type(self.motion).__name__
        if self.cancelled:
            return Status.FAILURE, f"{what} cancelled"
        if self.running:
            return Status.RUNNING, f"{what} running"
        if self.failure is not None:
            return Status.FAILURE, self.failure
        self.info.update(self.result)
        return Status.SUCCESS, f"{what} done"

    def cancel(self) -> None:
        self.cancelled = True


class FakeBackend:
    """The `Backend` protocol over a bare clock; it records what it was asked to do."""

    name = "fake"

    def __init__(self, *, motion_time: float = 0.0,
                 failures: Mapping[str, str] | None = None,
                 infos: Mapping[str, Mapping[str, float]] | None = None,
                 summary: Mapping[str, object] | None = None) -> None:
        if motion_time < 0:
            raise ValueError(f"motion_time must be >= 0 s, got {motion_time}")
        self.clock = FakeClock()
        self.motion_time = motion_time
        self.failures = dict(failures or {})
        self.infos = {k: dict(v) for k, v in (infos or {}).items()}
        self.extra_summary = dict(summary or {})
        self.advances: list[float] = []
        self.started: list[Motion] = []
        self.active: list[FakeMotion] = []
        self.stops = 0
        self.closed = False
        self.pose = HOME

    def advance(self, dt: float) -> None:
        self.advances.append(dt)
        self.clock.t += dt

    def capture(self, camera: str = "overhead") -> Frame:
        raise BackendError(f"the fake backend has no camera ({camera!r}); use the twin")

    def start(self, motion: Motion) -> FakeMotion:
        kind = type(motion).__name__
        self.started.append(motion)
        handle = FakeMotion(motion, self.clock, self.clock.now() + self.motion_time,
                            self.failures.get(kind), result=dict(self.infos.get(kind, {})))
        if isinstance(motion, MoveTo) and handle.failure is None:
            self.pose = motion.pose  # where the tool will be; nothing checks the path
        self.active = [h for h in self.active if h.running] + [handle]
        return handle

    def stop(self) -> None:
        self.stops += 1
        for handle in self.active:
            handle.cancel()
        self.active = []

    def tcp_pose(self) -> Pose:
        return self.pose

    def tcp_force(self) -> float:
        return 0.0

    def summary(self) -> dict[str, Any]:
        return {**self.extra_summary, "ticks_seen": len(self.advances),
                "motions": len(self.started)}

    def close(self) -> None:
        self.closed = True
