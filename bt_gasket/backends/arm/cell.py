"""The cell as collision geometry: the arm's links as capsules, the fixed bodies as boxes.

The arm's capsules follow the DH frames (kinematics.py) with the links' sideways offsets and
rough radii of the real arm, plus the gripper's body from the flange to just above the jaws
(the jaws themselves touch the rope and the channel by design and are not checked). The fixed
bodies (table, the robot's base mount, the channel body, the camera mount and any other
obstacles) are boxes in the world frame, from robot.yaml's `cell` section. A configuration is
refused when a capsule comes within `cell.clearance` of a box it may not touch, or of a link
it is not next to in the chain.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from bt_gasket.backends.arm.kinematics import ArmModel, frames, pose_matrix

# name, radius (m); radii of the UR5's housings and tubes, rounded up (UR5 data sheet drawings)
LINKS: tuple[tuple[str, float], ...] = (
    ("base", 0.075), ("shoulder", 0.06), ("upper arm", 0.055), ("elbow", 0.05),
    ("forearm", 0.045), ("wrist 1", 0.045), ("wrist 2", 0.045), ("wrist 3", 0.045),
    ("gripper", 0.045))
# The links that stand on the mount and so may touch it and the table top.
GROUNDED = frozenset({"base"})
# Link pairs checked for self-collision: three or more apart in the chain.
SELF_PAIRS: tuple[tuple[int, int], ...] = tuple(
    (i, j) for i in range(len(LINKS)) for j in range(i + 3, len(LINKS)))
_PAIR_I = np.array([i for i, _ in SELF_PAIRS])
_PAIR_J = np.array([j for _, j in SELF_PAIRS])


@dataclass(frozen=True)
class Box:
    """A box in the world frame: centre, full size and yaw about z."""

    name: str
    center: tuple[float, float, float]
    size: tuple[float, float, float]
    yaw: float = 0.0

    def distance(self, points: np.ndarray) -> np.ndarray:
        """Signed distance of (N,3) world points to the box (negative inside)."""
        c, s = np.cos(self.yaw), np.sin(self.yaw)
        d = points - np.asarray(self.center)
        local = np.column_stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1], d[:, 2]])
        q = np.abs(local) - np.asarray(self.size) / 2
        outside = np.linalg.norm(np.maximum(q, 0.0), axis=1)
        return outside + np.minimum(np.max(q, axis=1), 0.0)


def segment_distances(p0: np.ndarray, p1: np.ndarray, q0: np.ndarray, q1: np.ndarray
                      ) -> np.ndarray:
    """The shortest distances between segments p0-p1 and q0-q1, row by row ((N,3) arrays;
    Ericson, Real-Time Collision Detection, section 5.1.9, for non-degenerate segments)."""
    d1, d2, r = p1 - p0, q1 - q0, p0 - q0
    a = np.maximum(np.einsum("ij,ij->i", d1, d1), 1e-12)
    e = np.maximum(np.einsum("ij,ij->i", d2, d2), 1e-12)
    b = np.einsum("ij,ij->i", d1, d2)
    c = np.einsum("ij,ij->i", d1, r)
    f = np.einsum("ij,ij->i", d2, r)
    denom = a * e - b * b
    s = np.where(denom > 1e-12, np.clip((b * f - c * e) / np.maximum(denom, 1e-12), 0, 1), 0.0)
    t = (b * s + f) / e
    low, high = t < 0, t > 1
    s = np.where(low, np.clip(-c / a, 0, 1), np.where(high, np.clip((b - c) / a, 0, 1), s))
    t = np.clip(t, 0, 1)
    gap = p0 + d1 * s[:, None] - (q0 + d2 * t[:, None])
    return np.linalg.norm(gap, axis=1)


@dataclass(frozen=True)
class CellModel:
    """The arm on its mount, its gripper, and the boxes it must keep clear of."""

    arm: ArmModel
    base_in_world: np.ndarray  # 4x4: the robot base frame in the world frame
    tcp: tuple[float, ...]
    boxes: tuple[Box, ...]
    clearance: float = 0.005
    finger_length: float = 0.05  # the jaws below the gripper body's lowest point, not checked
    samples: int = field(default=17)

    def segments(self, q: Sequence[float]) -> list[tuple[np.ndarray, np.ndarray]]:
        """Each link's capsule axis (two world points), in LINKS order."""
        f = [self.base_in_world @ t for t in frames(self.arm, q)]
        o = [t[:3, 3] for t in f]
        z = [t[:3, 2] for t in f]
        so, eo = self.arm.shoulder_offset, self.arm.elbow_offset
        tool = f[6] @ pose_matrix(self.tcp)
        length = float(np.linalg.norm(tool[:3, 3] - o[6]))
        axis = (tool[:3, 3] - o[6]) / max(length, 1e-9)
        # the body's round end stops finger_length above the TCP
        body = o[6] + axis * max(length - self.finger_length - LINKS[-1][1], 0.0)
        return [(o[0], o[1]), (o[1], o[1] + so * z[1]), (o[1] + so * z[1], o[2] + so * z[1]),
                (o[2] + so * z[2], o[2] + eo * z[2]), (o[2] + eo * z[2], o[3] + eo * z[3]),
                (o[3] + eo * z[3], o[4]), (o[4], o[5]), (o[5], o[6]), (o[6], body)]

    def collision(self, q: Sequence[float]) -> str | None:
        """Why the arm at q is in collision (the first found), or None when it is clear."""
        segs = self.segments(q)
        a = np.array([s[0] for s in segs])
        b = np.array([s[1] for s in segs])
        u = np.linspace(0.0, 1.0, self.samples)[None, :, None]
        pts = (a[:, None, :] + u * (b - a)[:, None, :]).reshape(-1, 3)
        radii = np.array([r for _, r in LINKS])
        for box in self.boxes:
            gaps = box.distance(pts).reshape(len(LINKS), -1).min(axis=1) - radii
            if box.name in ("table", "base_mount"):
                gaps[[i for i, (n, _) in enumerate(LINKS) if n in GROUNDED]] = np.inf
            i = int(np.argmin(gaps))
            if gaps[i] < self.clearance:
                what = box.name.replace("_", " ")
                return (f"the {LINKS[i][0]} would come within {gaps[i] * 1000:.0f} mm of the "
                        f"{what} (clearance {self.clearance * 1000:g} mm)")
        gaps = segment_distances(a[_PAIR_I], b[_PAIR_I], a[_PAIR_J], b[_PAIR_J])
        gaps -= radii[_PAIR_I] + radii[_PAIR_J]
        k = int(np.argmin(gaps))
        if gaps[k] < self.clearance:
            i, j = SELF_PAIRS[k]
            return (f"the {LINKS[i][0]} would come within {gaps[k] * 1000:.0f} mm of the "
                    f"{LINKS[j][0]} (self-collision)")
        return None

    def with_boxes(self, boxes: Sequence[Box]) -> CellModel:
        return CellModel(self.arm, self.base_in_world, self.tcp, tuple(boxes), self.clearance,
                         self.finger_length, self.samples)


def base_in_world(x: float, y: float, z: float, yaw: float) -> np.ndarray:
    """The base frame in the world frame, from robot.yaml's world_in_base (its inverse)."""
    c, s = np.cos(yaw), np.sin(yaw)
    world_in_base = np.array([[c, -s, 0.0, x], [s, c, 0.0, y], [0.0, 0.0, 1.0, z],
                              [0.0, 0.0, 0.0, 1.0]])
    return np.linalg.inv(world_in_base)


# --- the default cell: examples/robot.yaml's defaults (ur5/config.py keeps them equal; the
# twin's arm mounts here; tests/test_twin_arm.py checks that they agree) ---------------------
DEFAULT_WORLD_IN_BASE = (0.0, 0.42, -0.018, 0.0)  # x, y, z, yaw of the world in the base frame
DEFAULT_TCP = (0.0, 0.0, 0.17, 0.0, 0.0, 0.0)  # flange to TCP: a Robotiq 2F-85 on its coupling
# the TCP at world (0.25, -0.40, 0.30) pointing down, beside the base, out of the overhead view
DEFAULT_HOME_JOINTS = (0.5301, -0.9474, -1.9362, -1.8288, 1.5708, -1.0407)
DEFAULT_MOVE_ACCELERATION = 1.2  # m/s^2, limits.acceleration (moveL)
DEFAULT_JOINT_ACCELERATION = 1.4  # rad/s^2, limits.joint_acceleration (moveJ)
DEFAULT_MAX_JOINT_SPEED = 1.05  # rad/s, limits.max_joint_speed (moveJ to home)


def default_boxes() -> tuple[Box, ...]:
    """The fixed bodies of the default cell but the channel (it moves between trials)."""
    return (Box("table", (0.0, -0.075, -0.02), (1.2, 1.05, 0.04)),
            Box("base_mount", (0.0, -0.42, 0.009), (0.2, 0.2, 0.018)),
            Box("camera_mount", (0.0, 0.0, 0.99), (0.18, 0.05, 0.04)))
