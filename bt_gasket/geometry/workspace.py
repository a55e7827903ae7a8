"""Where the tool may go: the workspace box, the reachable table area and the home pose.

The reachable area is what a UR5 reaches with the tool pointing down. World origin: the
centre of the workspace on the table surface, z up; the robot stands on the near edge
(negative y), the front camera looks back at it from the far edge. A UR5 reaches
850 mm from its shoulder axis; with a vertical gripper 0.17 m long (robot.yaml's tcp_offset)
the usable radius on the table is about 0.80 m, and closer than about 0.22 m to the base the
wrist folds into the upper arm (`bt-gasket check-cell` computes both from the arm's
kinematics). The usable area is that annulus cut by the 1.0 x 0.7 m rectangle the overhead
camera sees. Every randomised channel and gasket lies wholly inside it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bt_gasket.errors import SafetyLimitError
from bt_gasket.geometry.frames import Pose


@dataclass(frozen=True)
class Workspace:
    """An axis-aligned box every commanded target must lie in (shared by all backends)."""

    xmin: float
    xmax: float
    ymin: float
    ymax: float
    zmin: float
    zmax: float

    def contains(self, x: float, y: float, z: float) -> bool:
        return (
            self.xmin <= x <= self.xmax
            and self.ymin <= y <= self.ymax
            and self.zmin <= z <= self.zmax
        )

    def contains_xy(self, x: float, y: float, margin: float = 0.0) -> bool:
        """Whether (x, y) lies at least margin inside the box's sides (a tool target whose
        height is the caller's to keep)."""
        return (self.xmin + margin <= x <= self.xmax - margin
                and self.ymin + margin <= y <= self.ymax - margin)

    def pulled_in(self, start: np.ndarray, target: np.ndarray,
                  margin: float = 0.0) -> np.ndarray | None:
        """target moved back towards start along their segment, just far enough to lie margin
        inside the box's sides; None when start itself does not.

        An offset target (a rope laid down a few centimetres off, a pre-place point) whose
        point of origin is reachable keeps its direction and loses only the millimetres past
        the edge, instead of being refused at the robot.
        """
        a = np.asarray(start, dtype=float)[:2]
        b = np.asarray(target, dtype=float)[:2]
        if not self.contains_xy(float(a[0]), float(a[1]), margin):
            return None
        t = 1.0
        d = b - a
        for k, (lo, hi) in enumerate(((self.xmin + margin, self.xmax - margin),
                                      (self.ymin + margin, self.ymax - margin))):
            if d[k] > 0 and b[k] > hi:
                t = min(t, (hi - a[k]) / d[k])
            elif d[k] < 0 and b[k] < lo:
                t = min(t, (lo - a[k]) / d[k])
        return a + max(t, 0.0) * d

    def check(self, x: float, y: float, z: float, what: str = "target") -> None:
        """Raise SafetyLimitError quoting the value and the box when a point lies outside."""
        if not self.contains(x, y, z):
            raise SafetyLimitError(
                f"{what} ({x:.4f}, {y:.4f}, {z:.4f}) m is outside the workspace box "
                f"x[{self.xmin}, {self.xmax}] y[{self.ymin}, {self.ymax}] "
                f"z[{self.zmin}, {self.zmax}]"
            )


@dataclass(frozen=True)
class ReachableArea:
    """The reachable table area: a rectangle intersected with an annulus about the robot base."""

    xmin: float = -0.50
    xmax: float = 0.50
    ymin: float = -0.35
    ymax: float = 0.35
    base_xy: tuple[float, float] = (0.0, -0.42)
    reach_max: float = 0.80
    reach_min: float = 0.22

    def contains(self, points: np.ndarray, margin: float = 0.0) -> np.ndarray:
        """Which of the (N,2) points lie inside, at least margin from every boundary."""
        p = np.atleast_2d(np.asarray(points, dtype=float))[:, :2]
        r = np.linalg.norm(p - np.asarray(self.base_xy), axis=1)
        return (
            (p[:, 0] >= self.xmin + margin)
            & (p[:, 0] <= self.xmax - margin)
            & (p[:, 1] >= self.ymin + margin)
            & (p[:, 1] <= self.ymax - margin)
            & (r <= self.reach_max - margin)
            & (r >= self.reach_min + margin)
        )

    def contains_all(self, points: np.ndarray, margin: float = 0.0) -> bool:
        return bool(np.all(self.contains(points, margin)))

    @property
    def centre(self) -> tuple[float, float]:
        return ((self.xmin + self.xmax) / 2, (self.ymin + self.ymax) / 2)


REACHABLE = ReachableArea()

# The robot's mount plate about the base axis (REACHABLE.base_xy): solid down to the table, so
# a rope can lie against it but never under it (the twin's arm makes it solid too).
MOUNT_RADIUS = 0.09
MOUNT_HEIGHT = 0.018

# Every commanded TCP target must lie in this box: the reachable rectangle, the home pose on
# the robot's side, and from just below the table (a press may end on it) to 0.45 m up.
WORKSPACE = Workspace(xmin=-0.50, xmax=0.50, ymin=-0.45, ymax=0.35, zmin=-0.01, zmax=0.45)

# Home: beside the robot's base (at (0, -0.42)), high enough that neither arm nor gripper is in
# the overhead camera's view (which covers |y| < 0.26 m at this height). Not over the base: a
# UR5 cannot hold the tool pointing down within about 0.11 m of its base axis. robot.yaml's
# default home_joints put the TCP here.
HOME = Pose(0.25, -0.40, 0.30, 0.0)
