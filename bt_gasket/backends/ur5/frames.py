"""World poses (table frame, tool down, yaw) to and from ur_rtde's base-frame pose vectors.

ur_rtde speaks [x, y, z, rx, ry, rz] in the robot base frame with a rotation vector. The tool
always points down here, so the rotation is Rz(yaw + yaw_offset) * Rx(pi): the tool x axis
(the jaws' closing axis once yaw_offset is set) lies along (cos yaw, sin yaw) in the world.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from bt_gasket.backends.base import Pose
from bt_gasket.geometry.frames import wrap_angle

_TOOL_DOWN = np.diag([1.0, -1.0, -1.0])


def _rot_z(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


@dataclass(frozen=True)
class CellFrames:
    """The world frame's pose in the base frame, plus the jaw-axis offset of the tool."""

    x: float = 0.0
    y: float = 0.0
    z: float = 0.0
    yaw: float = 0.0
    yaw_offset: float = 0.0
    neutral_yaw: float = 0.0

    def fold_yaw(self, yaw: float) -> float:
        """The jaws are symmetric: pick yaw + k*pi nearest the neutral wrist angle."""
        return self.neutral_yaw + (wrap_angle(yaw - self.neutral_yaw + math.pi / 2)
                                   % math.pi) - math.pi / 2

    def point_to_base(self, x: float, y: float, z: float) -> tuple[float, float, float]:
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        return (self.x + c * x - s * y, self.y + s * x + c * y, self.z + z)

    def to_base(self, pose: Pose) -> list[float]:
        """A world Pose as a ur_rtde pose vector."""
        bx, by, bz = self.point_to_base(pose.x, pose.y, pose.z)
        rot = _rot_z(pose.yaw + self.yaw + self.yaw_offset) @ _TOOL_DOWN
        rv = cv2.Rodrigues(rot)[0].ravel()
        return [bx, by, bz, float(rv[0]), float(rv[1]), float(rv[2])]

    def to_world(self, vec: list[float] | tuple[float, ...]) -> Pose:
        """A ur_rtde pose vector as a world Pose (yaw of the jaws' axis, folded)."""
        dx, dy = vec[0] - self.x, vec[1] - self.y
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        rot = cv2.Rodrigues(np.asarray(vec[3:6], dtype=float).reshape(3, 1))[0]
        yaw = math.atan2(rot[1, 0], rot[0, 0]) - self.yaw - self.yaw_offset
        return Pose(c * dx + s * dy, -s * dx + c * dy, vec[2] - self.z,
                    self.fold_yaw(wrap_angle(yaw)))

    def z_to_base(self, z: float) -> float:
        return self.z + z
