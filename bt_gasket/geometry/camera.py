"""Cameras: a pinhole model that maps pixels to the table plane, and one captured frame.

Perception needs only these to turn an image into world metres, on the twin or on the robot;
a calibrated cell may carry a pixel-to-table homography instead of full extrinsics.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

__all__ = ["CameraModel", "Frame"]


@dataclass
class CameraModel:
    """Pinhole camera: intrinsics K, image size, and the camera-to-world transform.

    A real cell calibrated from point pairs may instead carry a pixel-to-table homography; it
    then wins for `pixel_to_table`, and `world_to_pixel` uses its inverse for points on the
    table plane.
    """

    K: np.ndarray  # 3x3 intrinsics
    width: int
    height: int
    cam_to_world: np.ndarray = field(default_factory=lambda: np.eye(4))  # 4x4, OpenCV axes
    homography: np.ndarray | None = None  # 3x3, pixel (u, v, 1) -> table (x, y, 1)
    table_z: float = 0.0
    # colour thresholds measured for this camera (`bt-gasket calibrate-colours`): the fields of
    # perception's SegmentationParams, validated there; None: measured on every frame
    colours: dict[str, Any] | None = None
    # fixed marks on the table the self-check looks for: (N,3) world x, y and diameter, m
    landmarks: np.ndarray | None = None

    def world_to_pixel(self, points: np.ndarray) -> np.ndarray:
        """Project world points (N,3), or table points (N,2) at table_z, to pixels (N,2)."""
        pts = np.atleast_2d(np.asarray(points, dtype=float))
        if pts.shape[1] == 2:
            pts = np.column_stack([pts, np.full(len(pts), self.table_z)])
        if self.homography is not None:
            hom = np.linalg.inv(self.homography) @ np.column_stack(
                [pts[:, :2], np.ones(len(pts))]
            ).T
            return (hom[:2] / hom[2]).T
        world_to_cam = np.linalg.inv(self.cam_to_world)
        cam = world_to_cam[:3, :3] @ pts.T + world_to_cam[:3, 3:4]
        uvw = self.K @ cam
        return (uvw[:2] / uvw[2]).T

    def pixel_to_table(self, pixels: np.ndarray, z: float | None = None) -> np.ndarray:
        """Map pixels (N,2) to world points (N,2) on the horizontal plane at height z."""
        uv = np.atleast_2d(np.asarray(pixels, dtype=float))
        plane_z = self.table_z if z is None else z
        if self.homography is not None:
            hom = self.homography @ np.column_stack([uv, np.ones(len(uv))]).T
            return (hom[:2] / hom[2]).T
        rays_cam = np.linalg.inv(self.K) @ np.column_stack([uv, np.ones(len(uv))]).T
        rot = self.cam_to_world[:3, :3]
        origin = self.cam_to_world[:3, 3]
        rays = rot @ rays_cam
        t = (plane_z - origin[2]) / rays[2]
        return (origin[:2, None] + rays[:2] * t).T

    @property
    def metres_per_pixel(self) -> float:
        """Approximate ground sampling distance at the table plane, near the image centre."""
        c = np.array([[self.width / 2, self.height / 2], [self.width / 2 + 1, self.height / 2]])
        p = self.pixel_to_table(c)
        return float(np.linalg.norm(p[1] - p[0]))


@dataclass
class Frame:
    """One camera image (RGB uint8, HxWx3) with the model that maps its pixels to the world."""

    image: np.ndarray
    camera: CameraModel
    stamp: float = 0.0
    name: str = "overhead"
    # what the capturer knows is in view besides the scene (for example "gripper"): perception
    # gives such an object a colour class and names it when it hides the gasket
    in_view: tuple[str, ...] = ()
