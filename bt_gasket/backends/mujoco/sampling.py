"""The randomised scene draw, following the paper's protocol (section "Experiments").

The channel goes anywhere wholly inside the reachable area, yaw uniform in +-45 degrees; the
gasket is "dropped" over the top or the bottom half of the workspace as a smooth curve with
no crossings that does not touch the channel; physics then settles it (backend.py). Every
draw comes from the numpy Generator the caller injects (the backend seeds it with the trial
seed), so a seed is a scene. `along_channel` lays a fixed rope for tests and experiments.
"""

from __future__ import annotations

import math

import numpy as np

from bt_gasket.backends.mujoco.rope import self_clearance, smooth_curve
from bt_gasket.errors import ConfigError
from bt_gasket.geometry.channels import ChannelDef, Pose2D
from bt_gasket.geometry.paths import resample
from bt_gasket.geometry.workspace import ReachableArea

MAX_YAW = math.radians(45.0)
CHANNEL_CLEARANCE = 0.02  # the dropped gasket keeps this far from the channel body
EDGE_MARGIN = 0.01


def polygon_distance(points: np.ndarray, ring: np.ndarray) -> np.ndarray:
    """Distance from each (N,2) point to a closed polygon ring (M,2); 0 inside it."""
    p = np.asarray(points, dtype=float)[:, None, :]
    a = np.asarray(ring, dtype=float)
    b = np.roll(a, -1, axis=0)
    ab = b - a
    t = np.clip(np.einsum("nmk,mk->nm", p - a, ab) / np.einsum("mk,mk->m", ab, ab), 0.0, 1.0)
    closest = a + t[..., None] * ab
    dist = np.linalg.norm(p - closest, axis=2).min(axis=1)
    # Even-odd rule for inside.
    x, y = p[:, 0, 0][:, None], p[:, 0, 1][:, None]
    crosses = ((a[:, 1] > y) != (b[:, 1] > y)) & (
        x < (b[:, 0] - a[:, 0]) * (y - a[:, 1]) / (b[:, 1] - a[:, 1] + 1e-300) + a[:, 0]
    )
    inside = np.count_nonzero(crosses, axis=1) % 2 == 1
    return np.where(inside, 0.0, dist)


def channel_clearance(points: np.ndarray, channel: ChannelDef, pose: Pose2D) -> np.ndarray:
    """Distance of each point from the channel body (its outer outline; 0 on or inside it)."""
    return polygon_distance(points, channel.outline(pose)[0])


def sample_channel_pose(rng: np.random.Generator, channel: ChannelDef,
                        area: ReachableArea) -> Pose2D:
    """A pose with the whole channel body inside the area and yaw uniform in +-45 degrees."""
    for _ in range(5000):
        pose = Pose2D(
            float(rng.uniform(area.xmin, area.xmax)),
            float(rng.uniform(area.ymin, area.ymax)),
            float(rng.uniform(-MAX_YAW, MAX_YAW)),
        )
        if area.contains_all(channel.outline(pose)[0], EDGE_MARGIN):
            return pose
    raise ConfigError(f"the {channel.kind} channel does not fit in the reachable area")


def sample_gasket(rng: np.random.Generator, channel: ChannelDef, pose: Pose2D,
                  area: ReachableArea, length: float, n: int, radius: float) -> np.ndarray:
    """Vertex xy (n,2) of a dropped gasket: one half of the workspace, clear of the channel."""
    first_half = bool(rng.integers(0, 2))
    for attempt in range(4000):
        top = first_half if attempt < 2000 else not first_half
        xy = smooth_curve(rng, length, n)
        angle = rng.uniform(0.0, 2 * math.pi)
        c, s = math.cos(angle), math.sin(angle)
        xy = xy @ np.array([[c, -s], [s, c]]).T
        y_lo, y_hi = (area.centre[1], area.ymax) if top else (area.ymin, area.centre[1])
        centre = np.array([rng.uniform(area.xmin, area.xmax), rng.uniform(y_lo, y_hi)])
        xy = xy + centre
        if not area.contains_all(xy, radius + EDGE_MARGIN):
            continue
        if channel_clearance(xy, channel, pose).min() < CHANNEL_CLEARANCE + radius:
            continue
        skip = max(3, math.ceil(3 * radius * (n - 1) / length) + 1)  # 3 r apart along it
        if self_clearance(xy, skip=skip) < 3 * radius:
            continue
        return xy
    raise ConfigError(
        f"no gasket drop fits beside the {channel.kind} channel at "
        f"({pose.x:.3f}, {pose.y:.3f}, {math.degrees(pose.yaw):.1f} deg)"
    )


def along_channel(channel: ChannelDef, pose: Pose2D, n: int, length: float,
                  start_s: float = 0.0, corner_passes: int = 3) -> np.ndarray:
    """Vertex xy (n,2) laid along the channel centreline from start_s, for fixed test scenes.

    A rope longer than an open channel runs straight on past its end. Corners are rounded
    over a few vertices (a rope cannot kink to a point, and a kinked straight-rest rod
    springs back violently).
    """
    d = start_s * channel.length + np.linspace(0.0, length, n)
    s = d / channel.length
    if channel.closed:
        return channel.point_at(np.mod(s, 1.0), pose)
    inside = np.clip(s, 0.0, 1.0)
    pts = channel.point_at(inside, pose)
    over = d - channel.length
    if np.any(over > 0):
        t = channel.tangent_at(1.0, pose)
        pts[over > 0] = channel.point_at(1.0, pose) + over[over > 0, None] * t
    if channel.closed and corner_passes:
        for _ in range(corner_passes):
            pts[1:-1] = 0.25 * pts[:-2] + 0.5 * pts[1:-1] + 0.25 * pts[2:]
        pts = resample(pts, n, length=length)
    return pts

