"""The safety envelope: every motion is checked against robot.yaml before a command is sent.

A target outside the workspace box or the UR5's reach, a tool leaning more than
`envelope.TOOL_CONE_DEG` from straight down, joints outside the UR5's range, or a speed, force
or travel over its cap, raises SafetyLimitError quoting the value and the setting that limits
it, so nothing has moved. Given the robot's actual pose and joints (`here`), the targets are
also solved for joints along the way the robot would move (`envelope.JointSpace`): out of
reach, past a joint limit, near a singularity or in collision with the cell is refused too.
`envelope.CommandGuard` checks the commands themselves as they are sent, the second half of
the same envelope. The robot's own state (protective and emergency stops) is watched by the
backend each control step through `RtdeLink.fault`.
"""

from __future__ import annotations

import math

from bt_gasket.backends.arm.checks import JOINT_MOVE_CODES
from bt_gasket.backends.base import (
    Grasp,
    Home,
    MoveTo,
    Pose,
    PressUntil,
    Release,
    Servo,
    Slide,
    ToolSpec,
    check_limit,
    check_point,
    check_release,
    check_servo,
)
from bt_gasket.backends.ur5.config import RobotConfig
from bt_gasket.backends.ur5.envelope import (
    JOINT_LIMIT_RAD,
    TOOL_CONE_DEG,
    UR5_REACH_M,
    JointSpace,
    tool_tilt_deg,
)
from bt_gasket.backends.ur5.frames import CellFrames
from bt_gasket.errors import SafetyLimitError

# The robot's actual base-frame TCP pose and joints, when known.
Here = tuple[list[float], list[float]] | None


def _cap(what: str, value: float, cap: float, setting: str, unit: str) -> None:
    check_limit(what, value, cap, unit, setting, "robot.yaml")


class SafetyEnvelope:
    def __init__(self, config: RobotConfig) -> None:
        self.config = config
        self.box = config.box
        self.limits = config.limits
        w = config.world_in_base
        self.frames = CellFrames(w.x, w.y, w.z, w.yaw, config.yaw_offset, config.neutral_yaw)
        self.joint_space = JointSpace(config)

    def check_point(self, x: float, y: float, z: float, what: str) -> None:
        check_point(self.box, x, y, z, what)
        reach = math.dist(self.frames.point_to_base(x, y, z), (0.0, 0.0, 0.0))
        if reach > UR5_REACH_M:
            raise SafetyLimitError(f"{what} ({x:.4f}, {y:.4f}, {z:.4f}) m lies {reach:.3f} m "
                                   f"from the robot's base, beyond the UR5's {UR5_REACH_M} m "
                                   "reach")

    def move(self, motion: MoveTo, here: Here = None) -> list[float] | None:
        """Check a MoveTo; None for a moveL, or for a joint_ok one whose straight line the arm
        cannot make, the checked moveJ joints (ArmChecks.joint_move)."""
        p = motion.pose
        if not math.isfinite(p.yaw):
            raise SafetyLimitError(f"MoveTo yaw {p.yaw} is not a finite angle")
        self.check_point(p.x, p.y, p.z, "MoveTo target")
        _cap("MoveTo speed", motion.speed, self.limits.max_speed, "limits.max_speed", "m/s")
        target = self.frames.to_base(Pose(p.x, p.y, p.z, self.frames.fold_yaw(p.yaw)))
        tilt = tool_tilt_deg(target[3:6])
        if not tilt <= TOOL_CONE_DEG:
            raise SafetyLimitError(f"MoveTo yaw {p.yaw:g} rad gives a tool tilted {tilt:.1f} "
                                   f"deg from straight down (at most {TOOL_CONE_DEG:g} deg)")
        if here is None:
            return None
        try:
            self.joint_space.line(here[0], target, here[1], "MoveTo target")
        except SafetyLimitError as exc:
            if not motion.joint_ok or getattr(exc, "failure_code", None) not in JOINT_MOVE_CODES:
                raise
            return self.joint_space.joint_move(target, here[1], "MoveTo target (as a joint move)",
                                               exc)
        return None

    def home(self, motion: Home, here: Here = None, lift: list[float] | None = None) -> None:
        """Home's joints, and on the way there: a straight lift first when given, then moveJ."""
        # the tool's speed, m/s (MoveHome turns it into moveJ's joint speed, under its cap)
        _cap("Home speed", motion.speed, self.limits.max_speed, "limits.max_speed", "m/s")
        q = self.config.home_joints
        if not all(math.isfinite(a) and abs(a) <= JOINT_LIMIT_RAD for a in q):
            raise SafetyLimitError(f"home_joints {list(q)} must be finite radians within the "
                                   "UR5's +-2 pi joint range")
        if here is None:
            self.joint_space.check_joints(list(q), "Home (home_joints)")
            return
        start = here[1]
        if lift is not None:
            start = self.joint_space.line(here[0], lift, start, "Home lift")
        self.joint_space.joint_line(start, list(q), "Home (home_joints)")

    def press(self, motion: PressUntil, start: Pose, here: Here = None) -> float:
        """Check a press from start; return the lowest world z it may reach."""
        _cap("PressUntil force", motion.force_n, self.limits.max_force_n, "limits.max_force_n",
             "N")
        _cap("PressUntil speed", motion.speed, self.limits.max_press_speed,
             "limits.max_press_speed", "m/s")
        _cap("PressUntil max_travel", motion.max_travel, self.limits.max_press_travel,
             "limits.max_press_travel", "m")
        self.check_point(start.x, start.y, start.z, "PressUntil start")
        # The travel bound stops at the box floor: a press never targets a point outside it.
        floor = max(start.z - motion.max_travel, self.box.zmin)
        if here is not None:
            low = list(here[0])
            low[2] = self.frames.z_to_base(floor)
            self.joint_space.line(here[0], low, here[1], "PressUntil lowest point")
        return floor

    def slide(self, motion: Slide, start: Pose, here: Here = None) -> None:
        if len(motion.path) < 1:
            raise SafetyLimitError("Slide path is empty")
        _cap("Slide down force", motion.down_force_n, self.limits.max_force_n,
             "limits.max_force_n", "N")
        _cap("Slide speed", motion.speed, self.limits.max_slide_speed, "limits.max_slide_speed",
             "m/s")
        self.check_point(start.x, start.y, start.z, "Slide start")
        for i, (x, y) in enumerate(motion.path):
            self.check_point(x, y, start.z, f"Slide path point {i}")
        if here is not None:
            pose, q = here
            for i, (x, y) in enumerate(motion.path):
                nxt = [*self.frames.point_to_base(x, y, start.z), *pose[3:6]]
                q = self.joint_space.line(pose, nxt, q, f"Slide path point {i}")
                pose = nxt

    def servo(self, motion: Servo, tool: ToolSpec, here: Here = None) -> None:
        """Every target in the box and the UR5's reach, the speed and force under robot.yaml's
        caps; given `here`, the joints along the stream: the tool heads for each target in
        turn in a straight line (ServoStream caps each step), so the lines from here through
        every target get the same joint-space check as a moveL's."""
        check_servo(tool, self.box, motion)
        for i, p in enumerate(motion.poses):
            self.check_point(p.x, p.y, p.z, f"Servo target {i}")
        if here is None:
            return
        pose, q = here
        for i, p in enumerate(motion.poses):
            nxt = self.frames.to_base(Pose(p.x, p.y, p.z, self.frames.fold_yaw(p.yaw)))
            q = self.joint_space.line(pose, nxt, q, f"Servo target {i}")
            pose = nxt

    def grasp(self, motion: Grasp) -> None:
        _cap("Grasp force", motion.force_n, self.limits.max_force_n, "limits.max_force_n", "N")

    def release(self, motion: Release, tool: ToolSpec) -> None:
        check_release(tool, motion.width)
