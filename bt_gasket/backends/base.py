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

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import ClassVar, Protocol, runtime_checkable

from py_trees.common import Status

from bt_gasket.errors import SafetyLimitError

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
    "MotionHandleBase",
    "MoveTo",
    "Pose",
    "PressUntil",
    "Release",
    "Servo",
    "Slide",
    "Status",
    "ToolSpec",
    "Workspace",
    "check_cap",
    "check_limit",
    "check_point",
    "check_release",
    "check_servo",
]


# --- motions ------------------------------------------------------------------------------


@dataclass(frozen=True)
class MoveTo:
    """Move the tool in a straight line to pose at speed (m/s); the gripper keeps its state.

    joint_ok marks a free transit well above everything (nothing carried that a curved path
    could drag): where the arm cannot make the straight line (out of reach on the way, a
    singularity, the arm folding onto itself: a line past the base axis) the backend makes it
    as a joint move (the UR's moveJ) to the same pose instead, its joint line checked as
    Home's; a line refused for anything else, or a joint move refused too, is refused."""

    pose: Pose
    speed: float = 0.1
    joint_ok: bool = False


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
    def along(path: Iterable[Sequence[float]], down_force_n: float = 20.0,
              speed: float = 0.05) -> Slide:
        return Slide(tuple((float(p[0]), float(p[1])) for p in path), down_force_n, speed)


@dataclass(frozen=True)
class Home:
    """Go to the home pose, which clears the overhead camera's view."""

    speed: float = 0.25


@dataclass(frozen=True)
class Servo:
    """Follow a stream of pose targets, one per period s (what a learned policy commands).

    The tool moves toward target i during [i * period, (i + 1) * period) at most at speed
    (m/s; yaw at the backend's turn rate) and holds the last one at the end; jaws[i], when
    given, is the jaw gap to set with target i (CLOSE_BELOW or less closes them on the rope).
    A contact force over force_n (None: the tool's max_force_n) stops it with FAILURE.
    """

    poses: tuple[Pose, ...]
    period: float = 0.1
    speed: float = 0.1
    jaws: tuple[float, ...] = ()
    force_n: float | None = None

    CLOSE_BELOW: ClassVar[float] = 0.004  # m: a jaw command this narrow means "grasp"


Motion = MoveTo | Grasp | Release | PressUntil | Slide | Home | Servo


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
    tool: ToolSpec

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


# --- the tool, its caps and the checks every backend runs ------------------------------------


@dataclass(frozen=True)
class ToolSpec:
    """The parallel-jaw tool and its caps: the one place its sizes and limits are written.

    Sizes are the cell's Robotiq 2F-85 with the project's pads; the caps default to the
    UR5's robot.yaml defaults. Each backend exposes its own as `backend.tool` (the twin's
    from its gripper parameters, the robot's from robot.yaml), so skills size grasps from
    it instead of repeating the numbers.
    """

    jaw_open_width: float = 0.048  # pick opening (Release() without a width); 72 mm hit walls
    jaw_stroke: float = 0.085  # widest jaw gap a Release may ask for
    pad_thickness: float = 0.008  # each pad, along the closing axis (across the rope)
    pad_length: float = 0.024  # each pad, along the rope
    pad_height: float = 0.014
    tip_height: float = 0.002  # the hard tips below the pads
    tip_thickness: float = 0.0045  # each tip: 9 mm across both when closed, under the groove
    max_speed: float = 0.5  # m/s, MoveTo
    max_home_speed: float = 1.05  # Home: tool speed, m/s (the robot's moveJ matches its time)
    max_press_speed: float = 0.02  # m/s
    max_slide_speed: float = 0.1  # m/s
    max_force_n: float = 60.0  # any press, slide or grasp
    max_press_travel: float = 0.06  # m
    # How refusals name each cap: (field, the user's setting) pairs and where they live.
    setting_names: tuple[tuple[str, str], ...] = ()
    source: str = ""

    def setting(self, cap: str) -> str:
        """The name a refusal quotes for a cap (robot.yaml's key on the robot)."""
        return dict(self.setting_names).get(cap, cap)


def check_limit(what: str, value: float, limit: float, unit: str, setting: str,
                source: str = "") -> None:
    """Refuse a value that is not positive and finite, or is over its limit; the message
    quotes the value, the setting that limits it and where that setting lives."""
    if not math.isfinite(value) or value <= 0:
        raise SafetyLimitError(f"{what} {value} {unit} must be a positive number")
    if value > limit:
        where = f" ({source})" if source else ""
        raise SafetyLimitError(f"{what} {value:g} {unit} is over the cap {setting} = "
                               f"{limit:g} {unit}{where}")


def check_cap(tool: ToolSpec, what: str, value: float, cap: str, unit: str) -> None:
    """check_limit against one of the tool's caps, named by its field (e.g. "max_speed")."""
    check_limit(what, value, float(getattr(tool, cap)), unit, tool.setting(cap), tool.source)


def check_point(box: Workspace, x: float, y: float, z: float, what: str) -> None:
    """Refuse a target that is not a finite point inside the workspace box."""
    if not all(math.isfinite(v) for v in (x, y, z)):
        raise SafetyLimitError(f"{what} ({x}, {y}, {z}) is not a finite point")
    box.check(x, y, z, what)


def check_release(tool: ToolSpec, width: float | None) -> None:
    """Refuse a jaw opening outside [0, jaw_stroke]; None means the pick opening."""
    if width is not None and not 0.0 <= width <= tool.jaw_stroke:
        raise SafetyLimitError(f"Release width {width} m is outside [0, {tool.jaw_stroke}] m "
                               f"({tool.setting('jaw_stroke')})")


def check_servo(tool: ToolSpec, box: Workspace, motion: Servo) -> None:
    """Refuse a servo stream with no targets, a bad period, a target that is not finite or
    lies outside the box, a jaw gap outside the stroke, or a speed or force over the caps."""
    if not motion.poses:
        raise SafetyLimitError("a Servo needs at least one pose target")
    check_limit("servo period", motion.period, 1.0, "s", "Servo.period")
    check_cap(tool, "servo speed", motion.speed, "max_speed", "m/s")
    if motion.force_n is not None:
        check_cap(tool, "servo force", motion.force_n, "max_force_n", "N")
    if motion.jaws and len(motion.jaws) != len(motion.poses):
        raise SafetyLimitError(f"a Servo has {len(motion.poses)} poses but {len(motion.jaws)} "
                               "jaw commands; give one per pose or none")
    for i, p in enumerate(motion.poses):
        if not math.isfinite(p.yaw):
            raise SafetyLimitError(f"servo target {i} yaw {p.yaw} is not a finite angle")
        check_point(box, p.x, p.y, p.z, f"servo target {i}")
    for width in motion.jaws:
        if not (math.isfinite(width) and 0.0 <= width <= tool.jaw_stroke):
            raise SafetyLimitError(f"servo jaw gap {width} m is outside [0, {tool.jaw_stroke}] m "
                                   f"({tool.setting('jaw_stroke')})")


class MotionHandleBase:
    """Status, feedback and measurements of one motion: what both backends' handles share."""

    def __init__(self, feedback: str) -> None:
        self.info: dict[str, float] = {}
        self.status = Status.RUNNING
        self.feedback = feedback

    @property
    def running(self) -> bool:
        return self.status == Status.RUNNING

    def poll(self) -> tuple[Status, str]:
        return self.status, self.feedback

    def succeed(self, feedback: str, **info: float) -> None:
        self.info.update(info)
        self.status = Status.SUCCESS
        self.feedback = feedback

    def fail(self, reason: str) -> None:
        self.status = Status.FAILURE
        self.feedback = reason

    def cancel(self) -> None:  # pragma: no cover - every backend's handle overrides it
        raise NotImplementedError
