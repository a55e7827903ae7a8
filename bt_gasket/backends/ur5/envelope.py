"""The last check before ur_rtde: every command's arguments, in the base frame, inside the envelope.

The motion checks in `safety.py` refuse a motion before it starts; this guard sits in
`RtdeLink` and looks at what is actually sent, so no code path (a new motion, a slide's path
rows, the press's servo targets, setTcp and setPayload on connect) can send a target the
envelope would refuse. A pose must be finite, inside the workspace box, within the UR5's reach
of the base and with the tool within `TOOL_CONE_DEG` of straight down; joints must be finite
and within the UR5's joint range; speeds, accelerations and forces under their caps.
`JointSpace` then solves every pose target (and points along a moveL's line) for joints from
the robot's actual joints: out of reach, past `limits.joint_limits`, under
`limits.min_manipulability` (a singularity) or in collision with the cell is refused.
Stopping commands are never refused.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import cv2
import numpy as np

from bt_gasket.backends.arm.checks import JOINT_NAMES, LINE_STEP_M, ArmChecks  # noqa: F401
from bt_gasket.errors import BackendError, SafetyLimitError

if TYPE_CHECKING:
    from bt_gasket.backends.ur5.config import RobotConfig
    from bt_gasket.backends.ur5.frames import CellFrames

UR5_REACH_M = 0.85  # the UR5's rated reach from the base (Universal Robots' UR5 data sheet)
JOINT_LIMIT_RAD = 2 * math.pi  # every UR5 joint turns +-360 degrees
TOOL_CONE_DEG = 10.0  # the tool axis may lean at most this far from straight down
STOP_COMMANDS = frozenset({"stopL", "stopJ", "servoStop", "speedStop", "forceModeStop",
                           "stopScript", "disconnect", "kickWatchdog", "zeroFtSensor",
                           "forceModeSetDamping", "forceModeSetGainScaling", "setWatchdog",
                           "setToolDigitalOut", "setStandardDigitalOut"})


class CommandRefusedError(SafetyLimitError, BackendError):
    """A ur_rtde command outside the envelope, refused before it was sent.

    A BackendError too, so the motion that issued it fails (and stops) like any refused command.
    """


def _finite(values: Sequence[Any], what: str) -> list[float]:
    try:
        out = [float(v) for v in values]
    except (TypeError, ValueError):
        raise CommandRefusedError(f"{what} {list(values)!r} is not a list of numbers") from None
    if not all(math.isfinite(v) for v in out):
        raise CommandRefusedError(f"{what} {out} is not finite")
    return out


def tool_tilt_deg(rotation_vector: Sequence[float]) -> float:
    """The angle between the tool z axis of a base-frame rotation vector and straight down."""
    rot = cv2.Rodrigues(np.asarray(rotation_vector, dtype=float).reshape(3, 1))[0]
    cos_tilt = float(np.clip(-rot[2, 2], -1.0, 1.0))  # tool z . (0, 0, -1)
    return math.degrees(math.acos(cos_tilt))


# servoL streams 0.1 mm steps every 10 ms: its targets are solved for joints again once they
# are this far from the last one solved (the motion check solved the press's whole line
# before it started, and 1 mm changes no joint-space margin by more than the 5 mm clearance)
SERVO_RESOLVE_M = 0.001


class JointSpace(ArmChecks):
    """The shared joint-space check (backends/arm/checks.py) configured from robot.yaml.
    Raises `error` (SafetyLimitError before a motion, CommandRefusedError for a command)."""

    def __init__(self, config: RobotConfig, error: type[SafetyLimitError] = SafetyLimitError
                 ) -> None:
        super().__init__(config.arm_model, config.tcp_offset, config.cell_model(),
                         config.limits.joint_ranges, config.limits.min_manipulability, error)


class CommandGuard:
    """Called by RtdeLink with each command's name and arguments before it is sent."""

    def __init__(self, config: RobotConfig, frames: CellFrames) -> None:
        self.config = config
        self.frames = frames
        self.limits = config.limits
        self.box = config.box
        self.joint_space = JointSpace(config, CommandRefusedError)
        # the robot's actual pose and joints (attach() sets them once the link is open)
        self.state: Any = None
        self._servo_solved: list[float] | None = None

    def attach(self, state: Any) -> None:
        """state: an object with pose() and joints() (RtdeLink), read before each target."""
        self.state = state

    def _from_here(self) -> tuple[list[float], list[float]] | None:
        if self.state is None:
            return None
        return list(self.state.pose()), list(self.state.joints())

    def __call__(self, name: str, args: tuple[Any, ...]) -> None:
        if name in STOP_COMMANDS:
            return
        check = getattr(self, f"_check_{name}", None)
        if check is None:
            raise CommandRefusedError(f"ur_rtde {name} is not a command the envelope knows; "
                                      "refused")
        check(*args)

    # --- the parts of a command --------------------------------------------------------------

    def pose(self, vec: Sequence[Any], what: str) -> None:
        """A base-frame TCP pose [x, y, z, rx, ry, rz]: finite, in the box and reach, tool down."""
        v = _finite(vec, what)
        if len(v) != 6:
            raise CommandRefusedError(f"{what} has {len(v)} numbers, not 6")
        dist = math.sqrt(v[0] ** 2 + v[1] ** 2 + v[2] ** 2)
        if dist > UR5_REACH_M:
            raise CommandRefusedError(f"{what} lies {dist:.3f} m from the base, beyond the "
                                      f"UR5's {UR5_REACH_M} m reach")
        world = self.frames.to_world(v)
        self.box.check(world.x, world.y, world.z, what)
        tilt = tool_tilt_deg(v[3:6])
        if tilt > TOOL_CONE_DEG:
            raise CommandRefusedError(f"{what} tilts the tool {tilt:.1f} deg from straight down "
                                      f"(at most {TOOL_CONE_DEG:g} deg)")

    def joints(self, q: Sequence[Any], what: str) -> None:
        v = _finite(q, what)
        if len(v) != 6 or any(abs(a) > JOINT_LIMIT_RAD for a in v):
            raise CommandRefusedError(f"{what} {v} must be 6 angles within the UR5's +-2 pi "
                                      "joint range")

    @staticmethod
    def cap(what: str, value: Any, cap: float, setting: str) -> None:
        v = _finite([value], what)[0]
        if not 0 < v <= cap * (1 + 1e-9):
            raise CommandRefusedError(f"{what} {v:g} is outside (0, {cap:g}] ({setting})")

    # --- one method per ur_rtde command bt-gasket sends --------------------------------------

    def _check_moveL(self, pose: Sequence[Any], speed: Any = None, acceleration: Any = None,
                     asynchronous: Any = False) -> None:
        lim = self.limits
        top = max(lim.max_speed, lim.max_slide_speed)
        if len(pose) and isinstance(pose[0], Sequence):  # the path overload: rows of 9
            for i, row in enumerate(pose):
                if len(row) != 9:
                    raise CommandRefusedError(f"moveL path row {i} has {len(row)} numbers, not 9")
                self.pose(row[:6], f"moveL path row {i}")
                self.cap(f"moveL path row {i} speed", row[6], top, "limits")
                self.cap(f"moveL path row {i} acceleration", row[7], lim.acceleration,
                         "limits.acceleration")
                _finite(row[8:], f"moveL path row {i} blend")
            here = self._from_here()
            if here is not None:
                (start, q) = here
                for i, row in enumerate(pose):
                    q = self.joint_space.line(start, row[:6], q, f"moveL path row {i}")
                    start = list(row[:6])
            return
        self.pose(pose, "moveL target")
        self.cap("moveL speed", speed, top, "limits.max_speed")
        self.cap("moveL acceleration", acceleration, lim.acceleration, "limits.acceleration")
        here = self._from_here()
        if here is not None:
            self.joint_space.line(here[0], pose, here[1], "moveL target")

    def _check_moveJ(self, q: Sequence[Any], speed: Any, acceleration: Any,
                     asynchronous: Any = False) -> None:
        self.joints(q, "moveJ target")
        self.cap("moveJ speed", speed, self.limits.max_joint_speed, "limits.max_joint_speed")
        self.cap("moveJ acceleration", acceleration, self.limits.joint_acceleration,
                 "limits.joint_acceleration")
        here = self._from_here()
        start = here[1] if here is not None else list(q)
        self.joint_space.joint_line(start, [float(a) for a in q], "moveJ target")

    def _check_servoL(self, pose: Sequence[Any], speed: Any, acceleration: Any, time: Any,
                      lookahead: Any, gain: Any) -> None:
        self.pose(pose, "servoL target")
        _finite([speed, acceleration, time, lookahead, gain], "servoL settings")
        last = self._servo_solved
        if (last is not None and math.dist(last[:3], pose[:3]) < SERVO_RESOLVE_M
                and np.allclose(last[3:], pose[3:], atol=1e-6)):
            return
        here = self._from_here()
        if here is not None:
            self.joint_space.solve(pose, here[1], "servoL target")
            self._servo_solved = [float(v) for v in pose]

    def _check_speedL(self, xd: Sequence[Any], acceleration: Any, time: Any = 0.0) -> None:
        v = _finite(xd, "speedL velocity")
        speed = math.sqrt(sum(a * a for a in v[:3]))
        if speed > self.limits.max_speed:
            raise CommandRefusedError(f"speedL {speed:g} m/s is over limits.max_speed = "
                                      f"{self.limits.max_speed:g} m/s")
        self.cap("speedL acceleration", acceleration, self.limits.acceleration,
                 "limits.acceleration")

    def _check_forceMode(self, frame: Sequence[Any], selection: Sequence[Any],
                         wrench: Sequence[Any], kind: Any, limits: Sequence[Any]) -> None:
        _finite(frame, "forceMode task frame")
        w = _finite(wrench, "forceMode wrench")
        force = math.sqrt(sum(a * a for a in w[:3]))
        if force > self.limits.max_force_n:
            raise CommandRefusedError(f"forceMode {force:g} N is over limits.max_force_n = "
                                      f"{self.limits.max_force_n:g} N")
        _finite(limits, "forceMode limits")

    def _check_setTcp(self, tcp: Sequence[Any]) -> None:
        v = _finite(tcp, "setTcp offset")
        if len(v) != 6 or max(abs(a) for a in v[:3]) > 0.3 or math.hypot(*v[3:]) > math.pi:
            raise CommandRefusedError(f"setTcp offset {v} is not a TCP within 0.3 m of the "
                                      "flange")

    def _check_setPayload(self, mass: Any, cog: Sequence[Any]) -> None:
        m = _finite([mass], "setPayload mass")[0]
        c = _finite(cog, "setPayload centre of gravity")
        if not 0 <= m <= 5.0 or len(c) != 3 or max(abs(a) for a in c) > 0.3:
            raise CommandRefusedError(f"setPayload {m} kg at {c} m is outside the UR5's 5 kg "
                                      "within 0.3 m of the flange")
