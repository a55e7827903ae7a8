"""The Backend protocol: what a skill may ask of the twin or of the robot.

Units: metres, seconds, newtons, radians; world frame z up, table surface at z = 0. The tool
always points straight down in this task, so a pose is a position plus a yaw about z.

Tool convention, shared by every backend: the TCP is the centre of the lower edge of the jaw
tips, and the jaws close along (cos yaw, sin yaw). To grasp a rope whose tangent has angle phi,
use yaw = phi + pi/2; the closed tips are narrower than the 0.5 in groove, so the same yaw
presses the rope into a channel running along phi.

Motions run in the backend's own controller at its native rate (the twin: every physics step
inside `advance()`; the robot: ur_rtde's loop). Skills only start, poll and cancel them, so a
press never overshoots by a tick's worth of travel, and no skill ever blocks a tick.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

from py_trees.common import Status

# The value types of the protocol live in the geometry layer (perception uses them without a
# backend); they are re-exported here because every backend speaks them.
from bt_gasket.geometry.camera import CameraModel, Frame
from bt_gasket.geometry.frames import Pose
from bt_gasket.geometry.workspace import Workspace

__all__ = [
    "Backend",
    "CameraModel",
    "Clock",
    "Frame",
    "Grasp",
    "Home",
    "Motion",
    "MotionHandle",
    "MoveTo",
    "Pose",
    "PressUntil",
    "Release",
    "Slide",
    "Status",
    "Workspace",
]


# --- motions ------------------------------------------------------------------------------


@dataclass(frozen=True)
class MoveTo:
    """Move the tool in a straight line to pose at speed (m/s); the gripper keeps its state."""

    pose: Pose
    speed: float = 0.1


@dataclass(frozen=True)
class Grasp:
    """Close the jaws; FAILURE with a reason when they close on nothing."""

    force_n: float = 15.0


@dataclass(frozen=True)
class Release:
    """Open the jaws to their pick opening."""

    width: float | None = None


@dataclass(frozen=True)
class PressUntil:
    """Descend at speed until the tool's contact force reaches force_n; fail past max_travel."""

    force_n: float = 40.0
    max_travel: float = 0.04
    speed: float = 0.01


@dataclass(frozen=True)
class Slide:
    """Follow path (N,2 world xy) while holding down_force_n on the tool."""

    path: tuple[tuple[float, float], ...]
    down_force_n: float = 20.0
    speed: float = 0.05

    @staticmethod
    def along(path: Sequence[Sequence[float]], down_force_n: float = 20.0,
              speed: float = 0.05) -> Slide:
        return Slide(tuple((float(p[0]), float(p[1])) for p in path), down_force_n, speed)


@dataclass(frozen=True)
class Home:
    """Go to the home pose, which clears the overhead camera's view."""

    speed: float = 0.25


Motion = MoveTo | Grasp | Release | PressUntil | Slide | Home


@runtime_checkable
class MotionHandle(Protocol):
    """A motion in progress. `info` holds what it measured (see each backend's docs).

    Keys every backend fills when the motion ends: PressUntil -> "contact_z" (tool z when the
    threshold was reached), "peak_force"; Slide -> "mean_force", "force_std"; Grasp ->
    "width" (jaw gap after closing).
    """

    info: dict[str, float]

    def poll(self) -> tuple[Status, str]:
        """(RUNNING | SUCCESS | FAILURE, feedback message); never blocks."""
        ...

    def cancel(self) -> None:
        """Stop this motion now, safely; idempotent."""
        ...


@runtime_checkable
class Clock(Protocol):
    def now(self) -> float:
        """Backend time in seconds: sim time on the twin, monotonic time on the robot."""
        ...


@runtime_checkable
class Backend(Protocol):
    """What the executive and the skills may use. Contracts hold for every backend."""

    name: str
    clock: Clock

    def advance(self, dt: float) -> None:
        """Twin: step physics by dt. Robot: sleep to keep the control period."""
        ...

    def capture(self, camera: str = "overhead") -> Frame:
        """Grab an RGB frame and its CameraModel."""
        ...

    def start(self, motion: Motion) -> MotionHandle:
        """Begin a motion; never blocks. Refuses unsafe targets with SafetyLimitError."""
        ...

    def stop(self) -> None:
        """Halt every motion now, safely (idempotent)."""
        ...

    def tcp_pose(self) -> Pose: ...

    def tcp_force(self) -> float:
        """Magnitude of the contact force on the tool, N."""
        ...

    def summary(self) -> dict[str, object]:
        """What the backend can say about the outcome (the twin: alignment, insertion...)."""
        ...

    def close(self) -> None: ...
