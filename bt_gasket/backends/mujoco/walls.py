"""Channel bodies as boxes: two walls and a floor per centreline segment.

Boxes, not meshes: MuJoCo collides a mesh as its convex hull, which fills a U-channel in, and
boxes are faster with cleaner normals. The groove faces of neighbouring wall
boxes meet exactly at the mitre points of the centreline, so the groove keeps its width at
every joint of an arc or corner; the notches this leaves on the outer faces are outside the
groove and do not touch the rope.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from bt_gasket.geometry.channels import ChannelDef, Pose2D

# Arcs are split into segments of at least this length: 2 degrees on the curved channel,
# whose chords then stray 0.07 mm from the arc (small against the 0.15 mm interference).
MIN_SEGMENT = 0.014


@dataclass(frozen=True)
class Box:
    """A box on the table: centre (x, y, z), half sizes (along, across, up), yaw."""

    centre: tuple[float, float, float]
    half: tuple[float, float, float]
    yaw: float
    kind: str  # "wall" or "floor"


def simplified_centreline(channel: ChannelDef) -> np.ndarray:
    """Centreline vertices thinned so no segment is shorter than MIN_SEGMENT (ends kept)."""
    v = np.asarray(channel.vertices, dtype=float)
    if channel.closed or len(v) <= 2:
        return v
    seg = float(np.median(np.linalg.norm(np.diff(v, axis=0), axis=1)))
    step = max(1, math.ceil(MIN_SEGMENT / max(seg, 1e-9)))
    idx = list(range(0, len(v), step))
    if idx[-1] != len(v) - 1:
        idx[-1] = len(v) - 1
    return v[idx]


def _mitre_offsets(v: np.ndarray, offset: float, closed: bool) -> tuple[np.ndarray, np.ndarray]:
    """Left and right mitred offsets of polyline v at distance offset."""
    n = len(v)
    left, right = np.zeros_like(v), np.zeros_like(v)
    for i in range(n):
        if closed:
            prev_pt, next_pt = v[i - 1], v[(i + 1) % n]
        else:
            prev_pt = v[i - 1] if i > 0 else 2 * v[i] - v[i + 1]
            next_pt = v[i + 1] if i < n - 1 else 2 * v[i] - v[i - 1]
        t1 = (v[i] - prev_pt) / np.linalg.norm(v[i] - prev_pt)
        t2 = (next_pt - v[i]) / np.linalg.norm(next_pt - v[i])
        n1 = np.array([-t1[1], t1[0]])
        n2 = np.array([-t2[1], t2[0]])
        bis = (n1 + n2) / np.linalg.norm(n1 + n2)
        scale = offset / max(float(bis @ n1), 0.2)
        left[i] = v[i] + bis * scale
        right[i] = v[i] - bis * scale
    return left, right


def channel_boxes(channel: ChannelDef, pose: Pose2D) -> list[Box]:
    """The walls and floor of channel placed at pose, in world coordinates."""
    v = pose.apply(simplified_centreline(channel))
    half_groove = channel.inner_width / 2
    wall = (channel.body_width - channel.inner_width) / 2
    left, right = _mitre_offsets(v, half_groove, channel.closed)
    n = len(v)
    pairs = [(i, (i + 1) % n) for i in range(n if channel.closed else n - 1)]
    boxes: list[Box] = []
    h = channel.height
    for a, b in pairs:
        tangent = v[b] - v[a]
        length = float(np.linalg.norm(tangent))
        t = tangent / length
        normal = np.array([-t[1], t[0]])
        yaw = math.atan2(t[1], t[0])
        for face, side in ((left, 1.0), (right, -1.0)):
            p, q = face[a], face[b]
            along = float((q - p) @ t)
            mid = (p + q) / 2 + side * normal * wall / 2
            boxes.append(Box((mid[0], mid[1], h / 2), (along / 2, wall / 2, h / 2), yaw, "wall"))
        mid = (v[a] + v[b]) / 2
        floor_h = channel.floor_z
        if floor_h <= 0:
            continue
        # Closed channels overlap their floors at the corners; open ones end with the walls.
        extend = half_groove if channel.closed else 0.001
        boxes.append(
            Box(
                (mid[0], mid[1], floor_h / 2),
                (length / 2 + extend, half_groove + 0.001, floor_h / 2),
                yaw,
                "floor",
            )
        )
    return boxes
