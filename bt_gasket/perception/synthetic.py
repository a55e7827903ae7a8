"""Scenes drawn with OpenCV from channel definitions: unit-test images with exact ground truth.

The twin's renders are the real test data; these drawings isolate one pipeline step at a time
(green table, black channel body extruded to its rim height, white 0.5 in gasket), through the
same CameraModel the twin and the robot use, so perspective and parallax are present.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from bt_gasket.geometry import ChannelDef, GasketSpec, Pose2D
from bt_gasket.geometry.camera import CameraModel, Frame
from bt_gasket.perception.templates import fill_prism, to_fixed

TABLE_RGB = (40, 130, 45)
CHANNEL_RGB = (22, 22, 24)
GASKET_RGB = (240, 240, 236)


def overhead_camera(width: int = 640, height: int = 480, elevation: float = 0.971,
                    fovy_deg: float = 50.0,
                    centre: tuple[float, float] = (0.0, 0.0)) -> CameraModel:
    """A pinhole looking straight down from `elevation` m: image right = +x, image up = +y."""
    f = (height / 2) / math.tan(math.radians(fovy_deg) / 2)
    K = np.array([[f, 0.0, width / 2], [0.0, f, height / 2], [0.0, 0.0, 1.0]])
    cam_to_world = np.eye(4)
    cam_to_world[:3, :3] = np.array([[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]])
    cam_to_world[:3, 3] = [centre[0], centre[1], elevation]
    return CameraModel(K=K, width=width, height=height, cam_to_world=cam_to_world)


def draw_gasket(image: np.ndarray, points: np.ndarray, camera: CameraModel,
                diameter: float = GasketSpec().diameter,
                color: tuple[int, int, int] = GASKET_RGB) -> None:
    """Draw a rope through world points (N,2 at rope-centre height, or N,3) as a thick line."""
    pts = np.asarray(points, dtype=float)
    if pts.shape[1] == 2:
        pts = np.column_stack([pts, np.full(len(pts), camera.table_z + diameter / 2)])
    px = camera.world_to_pixel(pts)
    thickness = max(1, round(diameter / camera.metres_per_pixel))
    cv2.polylines(image, [to_fixed(px)], False, color, thickness=thickness, lineType=cv2.LINE_AA,
                  shift=4)


def draw_scene(camera: CameraModel, channel: ChannelDef | None, pose: Pose2D,
               gasket: np.ndarray | None = None, noise_sigma: float = 0.0,
               seed: int = 0) -> Frame:
    """A frame of a green table, a black channel at pose and a white gasket (world points)."""
    image = np.empty((camera.height, camera.width, 3), np.uint8)
    image[:] = TABLE_RGB
    if channel is not None:
        fill_prism(image, channel.outline(pose), camera, camera.table_z + channel.height,
                   CHANNEL_RGB, bottom=camera.table_z, antialias=True)
    if gasket is not None:
        draw_gasket(image, gasket, camera)
    if noise_sigma > 0:
        rng = np.random.default_rng(seed)
        noisy = image.astype(np.float32) + rng.normal(0.0, noise_sigma, image.shape)
        image = np.clip(noisy, 0, 255).astype(np.uint8)
    return Frame(image=image, camera=camera)


def smooth_curve(start: tuple[float, float], end: tuple[float, float], bulge: float,
                 n: int = 120) -> np.ndarray:
    """A gentle arc from start to end bowing sideways by `bulge` m (a dropped rope, no crossing)."""
    a, b = np.asarray(start, float), np.asarray(end, float)
    t = np.linspace(0.0, 1.0, n)[:, None]
    normal = np.array([-(b - a)[1], (b - a)[0]]) / (np.linalg.norm(b - a) + 1e-12)
    return a + (b - a) * t + normal * bulge * np.sin(math.pi * t)
