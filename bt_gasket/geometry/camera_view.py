"""Which table points the overhead camera sees: where the robot may lay the rope down.

The workspace box reaches past the overhead image on the robot's side (on the twin the image
ends near y = -0.31 m, the box at -0.45 m), so a rope laid down inside the box can still leave
the view, and a gasket that runs out of the image cannot be seen end to end. Lay-downs are
therefore pulled in to lie a margin inside the image as well as inside the box.
"""

from __future__ import annotations

import numpy as np

from bt_gasket.geometry.camera import CameraModel

__all__ = ["VIEW_MARGIN_PX", "edge_distance_px", "in_view", "inward", "pulled_into_view"]

VIEW_MARGIN_PX = 40.0  # px (about 3 cm on the twin's camera): a laid rope's width and sag


def edge_distance_px(camera: CameraModel, points: np.ndarray, z: float | None = None
                     ) -> np.ndarray:
    """Pixels from each table point (N,2) at height z to the nearest image edge (< 0: out)."""
    pts = np.atleast_2d(np.asarray(points, dtype=float))[:, :2]
    height = camera.table_z if z is None else z
    uv = camera.world_to_pixel(np.column_stack([pts, np.full(len(pts), height)]))
    w, h = camera.width - 1.0, camera.height - 1.0
    return np.minimum.reduce([uv[:, 0], w - uv[:, 0], uv[:, 1], h - uv[:, 1]])


def in_view(camera: CameraModel, points: np.ndarray, margin_px: float = 0.0,
            z: float | None = None) -> np.ndarray:
    """Which table points (N,2) lie at least margin_px inside the image."""
    return edge_distance_px(camera, points, z) >= margin_px


def pulled_into_view(camera: CameraModel, start: np.ndarray, target: np.ndarray,
                     margin_px: float = VIEW_MARGIN_PX, z: float | None = None
                     ) -> np.ndarray:
    """target moved back towards start, just far enough to lie margin_px inside the image.

    Where start itself lies outside, target moves on towards the image centre instead, to the
    first point that does: a lay-down must end in view whatever its origin. The image's
    footprint on the table is convex, so a bisection on the segment finds the edge.
    """
    a = np.asarray(start, dtype=float)[:2]
    b = np.asarray(target, dtype=float)[:2]
    if in_view(camera, b[None], margin_px, z)[0]:
        return b
    if not in_view(camera, a[None], margin_px, z)[0]:
        a = b
        b = _centre(camera, z)
        if not in_view(camera, b[None], margin_px, z)[0]:
            return b  # a margin wider than half the image: the centre is the best there is
        a, b = b, a  # from the centre (in view) towards the target (out)
    lo, hi = 0.0, 1.0  # a + lo (b - a) in view, a + hi (b - a) out
    for _ in range(30):
        mid = (lo + hi) / 2
        if in_view(camera, (a + mid * (b - a))[None], margin_px, z)[0]:
            lo = mid
        else:
            hi = mid
    return a + lo * (b - a)


def inward(camera: CameraModel, point: np.ndarray, z: float | None = None) -> np.ndarray:
    """The unit table direction from point away from its nearest image edge, into the view."""
    p = np.asarray(point, dtype=float)[:2]
    step = 0.001
    d0 = edge_distance_px(camera, p[None], z)[0]
    grad = np.array([edge_distance_px(camera, (p + step * e)[None], z)[0] - d0
                     for e in np.eye(2)])
    norm = float(np.linalg.norm(grad))
    if norm < 1e-9:  # the image centre's line: head for the centre
        grad, norm = _centre(camera, z) - p, float(np.linalg.norm(_centre(camera, z) - p))
    return grad / max(norm, 1e-12)


def _centre(camera: CameraModel, z: float | None) -> np.ndarray:
    return camera.pixel_to_table(np.array([[(camera.width - 1) / 2, (camera.height - 1) / 2]]),
                                 z)[0]
