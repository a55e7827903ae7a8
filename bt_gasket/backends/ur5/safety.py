"""The safety envelope: every motion is checked against robot.yaml before a command is sent.

A target outside the workspace box, or a speed, force or travel over its cap, raises
SafetyLimitError quoting the value and the setting that limits it, so nothing has moved.
The robot's own state (protective and emergency stops) is watched by the backend each control
step through `RtdeLink.fault`.
"""

from __future__ import annotations

import math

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
from bt_gasket.errors import SafetyLimitError


def _cap(what: str, value: float, cap: float, setting: str, unit: str) -> None:
    check_limit(what, value, cap, unit, setting, "robot.yaml")


class SafetyEnvelope:
    def __init__(self, config: RobotConfig) -> None:
        self.config = config
        self.box = config.box
        self.limits = config.limits

    def check_point(self, x: float, y: float, z: float, what: str) -> None:
        check_point(self.box, x, y, z, what)

    def move(self, motion: MoveTo) -> None:
        p = motion.pose
        if not math.isfinite(p.yaw):
            raise SafetyLimitError(f"MoveTo yaw {p.yaw} is not a finite angle")
        self.check_point(p.x, p.y, p.z, "MoveTo target")
        _cap("MoveTo speed", motion.speed, self.limits.max_speed, "limits.max_speed", "m/s")

    def home(self, motion: Home) -> None:
        _cap("Home speed", motion.speed, self.limits.max_joint_speed, "limits.max_joint_speed",
             "rad/s")

    def press(self, motion: PressUntil, start: Pose) -> float:
        """Check a press from start; return the lowest world z it may reach."""
        _cap("PressUntil force", motion.force_n, self.limits.max_force_n, "limits.max_force_n",
             "N")
        _cap("PressUntil speed", motion.speed, self.limits.max_press_speed,
             "limits.max_press_speed", "m/s")
        _cap("PressUntil max_travel", motion.max_travel, self.limits.max_press_travel,
             "limits.max_press_travel", "m")
        self.check_point(start.x, start.y, start.z, "PressUntil start")
        # The travel bound stops at the box floor: a press never targets a point outside it.
        return max(start.z - motion.max_travel, self.box.zmin)

    def slide(self, motion: Slide, start: Pose) -> None:
        if len(motion.path) < 1:
            raise SafetyLimitError("Slide path is empty")
        _cap("Slide down force", motion.down_force_n, self.limits.max_force_n,
             "limits.max_force_n", "N")
        _cap("Slide speed", motion.speed, self.limits.max_slide_speed, "limits.max_slide_speed",
             "m/s")
        self.check_point(start.x, start.y, start.z, "Slide start")
        for i, (x, y) in enumerate(motion.path):
            self.check_point(x, y, start.z, f"Slide path point {i}")

    def servo(self, motion: Servo, tool: ToolSpec) -> None:
        """Every target in the box, the speed and force under robot.yaml's caps."""
        check_servo(tool, self.box, motion)

    def grasp(self, motion: Grasp) -> None:
        _cap("Grasp force", motion.force_n, self.limits.max_force_n, "limits.max_force_n", "N")

    def release(self, motion: Release, tool: ToolSpec) -> None:
        check_release(tool, motion.width)
