"""Whether a solid is in a camera's view: what a capturer writes into `Frame.in_view`.

Perception gives a tool it is told about a colour class of its own and names it when it
hides the gasket; told nothing, it says "an object". Both backends know where their tool is
(the twin from its model, the robot from its TCP), so each says so when it captures.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from bt_gasket.geometry.camera import CameraModel
from bt_gasket.geometry.frames import Pose

__all__ = ["box_corners", "capsules_clear", "gripper_in_view", "in_image", "shadow_on",
           "tool_corners"]


def box_corners(centre: np.ndarray, rotation: np.ndarray, half: np.ndarray) -> np.ndarray:
    """The 8 world corners (8, 3) of a box: its centre, 3x3 rotation and half sizes."""
    signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)],
                     float)
    return np.asarray(centre, float) + (signs * np.asarray(half, float)) @ np.asarray(
        rotation, float).T


def tool_corners(tcp: Pose, across: float, along: float, height: float) -> np.ndarray:
    """The corners of a box that holds a downward tool: `across` x `along` around the TCP,
    from the tips at the TCP up to `height` above it, turned by the TCP's yaw."""
    c, s = np.cos(tcp.yaw), np.sin(tcp.yaw)
    rotation = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    centre = tcp.position + np.array([0.0, 0.0, height / 2])
    return box_corners(centre, rotation, np.array([across / 2, along / 2, height / 2]))


def in_image(camera: CameraModel, points: np.ndarray, margin_px: float = 0.0) -> bool:
    """Whether the solid spanned by these world points (N, 3) shows in the camera's image.

    The pixel rectangle of the points in front of the camera must overlap the image; a solid
    wholly behind the camera is not in view. Conservative: a box's rectangle is larger than
    its outline, so a tool just off a corner may count as in view (perception then gives it
    a class it does not need, which costs nothing).
    """
    pts = np.asarray(points, float).reshape(-1, 3)
    world_to_cam = np.linalg.inv(np.asarray(camera.cam_to_world, float))
    cam = pts @ world_to_cam[:3, :3].T + world_to_cam[:3, 3]
    front = cam[:, 2] > 1e-6
    if not front.any():
        return False
    # a solid crossing the camera's plane: clip to the part in front, as seen from just ahead
    cam = cam[front] if front.all() else np.vstack([cam[front], _crossings(cam, front)])
    uv = cam @ np.asarray(camera.K, float).T
    uv = uv[:, :2] / uv[:, 2:3]
    lo, hi = uv.min(axis=0), uv.max(axis=0)
    return bool(hi[0] >= -0.5 - margin_px and lo[0] <= camera.width - 0.5 + margin_px
                and hi[1] >= -0.5 - margin_px and lo[1] <= camera.height - 0.5 + margin_px)


def _crossings(cam: np.ndarray, front: np.ndarray) -> np.ndarray:
    """Points just in front of the camera on the lines from each front point to each behind."""
    near = 1e-3
    out = []
    for a in cam[front]:
        for b in cam[~front]:
            t = (a[2] - near) / (a[2] - b[2])
            out.append(a + t * (b - a))
    return np.array(out)


class JawTool(Protocol):
    """The sizes of a parallel-jaw tool that matter here (backends.base.ToolSpec has them)."""

    @property
    def jaw_stroke(self) -> float: ...
    @property
    def pad_thickness(self) -> float: ...


# A Robotiq 2F-85 is 75 mm deep along its jaws and 163 mm tall; with the UR's wrist 3 above
# it, 0.25 m of tool and wrist hang above the TCP.
GRIPPER_DEPTH = 0.075
GRIPPER_HEIGHT = 0.25
GRIPPER_BODY_MARGIN = 0.06  # the 2F-85's knuckles reach past the open jaws on each side


def gripper_in_view(camera: CameraModel, tcp: Pose | None, tool: JawTool) -> tuple[str, ...]:
    """("gripper",) when a tool at this TCP shows in the camera's image, else (); a robot
    that does not know its TCP (not connected) says nothing rather than guess."""
    if tcp is None:
        return ()
    across = tool.jaw_stroke + 2 * tool.pad_thickness + GRIPPER_BODY_MARGIN
    box = tool_corners(tcp, across, GRIPPER_DEPTH, GRIPPER_HEIGHT)
    return ("gripper",) if in_image(camera, box) else ()


def shadow_on(centre: np.ndarray, points: np.ndarray, z: float) -> tuple[np.ndarray, np.ndarray]:
    """Where points (N, 3) hide the plane at height z from a camera at centre: their central
    projections onto it (N, 2), and how much each is magnified there (N,; a point at the
    camera's height or above hides everything, so its factor is infinite)."""
    c = np.asarray(centre, float)
    p = np.asarray(points, float).reshape(-1, 3)
    below = c[2] - p[:, 2]
    with np.errstate(divide="ignore"):
        factor = np.where(below > 1e-6, (c[2] - z) / np.maximum(below, 1e-6), np.inf)
    xy = c[:2] + (p[:, :2] - c[:2]) * np.where(np.isfinite(factor), factor, 0.0)[:, None]
    return xy, factor


def capsules_clear(camera: CameraModel, capsules: np.ndarray, region: np.ndarray, z: float,
                   margin: float) -> bool:
    """Whether no capsule (K, 7: axis end a, axis end b, radius) hides any region point
    (N, 2, on the plane at height z) from the camera, with margin to spare.

    A pinhole camera sees a table point along the ray from its centre, so a solid hides
    exactly the central projection of itself onto the table: a capsule's is a segment (lines
    stay lines) thickened by its radius times the larger of its ends' magnifications.
    """
    caps = np.asarray(capsules, float).reshape(-1, 7)
    pts = np.asarray(region, float).reshape(-1, 2)
    if len(caps) == 0 or len(pts) == 0:
        return True
    centre = np.asarray(camera.cam_to_world, float)[:3, 3]
    a, fa = shadow_on(centre, caps[:, 0:3], z)
    b, fb = shadow_on(centre, caps[:, 3:6], z)
    reach = caps[:, 6] * np.maximum(fa, fb) + margin
    if not np.all(np.isfinite(reach)):
        return False
    ab = b - a
    t = np.einsum("knd,kd->kn", pts[None, :, :] - a[:, None, :], ab) / np.maximum(
        np.einsum("kd,kd->k", ab, ab), 1e-12)[:, None]
    nearest = a[:, None, :] + np.clip(t, 0.0, 1.0)[:, :, None] * ab[:, None, :]
    dist = np.linalg.norm(pts[None, :, :] - nearest, axis=2)
    return bool(np.all(dist >= reach[:, None]))
