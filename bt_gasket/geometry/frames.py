"""Poses in the cell's world frame: the tool's Pose, a channel's Pose2D, and angle wrapping.

Units are metres and radians; the world frame has z up and the table surface at z = 0. The
tool always points straight down in this task, so a tool pose is a position and a yaw.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["Pose", "Pose2D", "wrap_angle"]


def wrap_angle(a: float) -> float:
    """The angle a in [-pi, pi)."""
    return (a + math.pi) % (2 * math.pi) - math.pi


@dataclass(frozen=True)
class Pose:
    """Tool centre point: position in metres and yaw about the world z axis (tool points down)."""

    x: float
    y: float
    z: float
    yaw: float = 0.0

    @property
    def position(self) -> np.ndarray:
        return np.array([self.x, self.y, self.z])

    def moved(self, dx: float = 0.0, dy: float = 0.0, dz: float = 0.0) -> Pose:
        return Pose(self.x + dx, self.y + dy, self.z + dz, self.yaw)


@dataclass(frozen=True)
class Pose2D:
    """Placement of a channel on the table: the centre of its centreline's bounding box."""

    x: float = 0.0
    y: float = 0.0
    yaw: float = 0.0

    def apply(self, points: np.ndarray) -> np.ndarray:
        """Local (N,2) points -> world (N,2)."""
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        rot = np.array([[c, -s], [s, c]])
        return np.asarray(points, dtype=float) @ rot.T + np.array([self.x, self.y])

    def inverse_apply(self, points: np.ndarray) -> np.ndarray:
        """World (N,2) points -> local (N,2)."""
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        rot = np.array([[c, -s], [s, c]])
        return (np.asarray(points, dtype=float) - np.array([self.x, self.y])) @ rot
