"""Where the robot's mount lies in the image: a fixed, solid part of the cell, not the scene.

The UR5 stands on a round plate at the table's edge, in the overhead camera's view. Nothing
lies under it, so a rope end against it is the rope's end (gasket.py), and it is no part of
a channel lying beside it: a channel placed against the plate merged with it into one dark
region that ran out of the image, and was refused as out of view (channel.py).
"""

from __future__ import annotations

import cv2
import numpy as np

from bt_gasket.geometry.camera import CameraModel
from bt_gasket.geometry.workspace import MOUNT_HEIGHT, MOUNT_RADIUS, REACHABLE

__all__ = ["robot_mount_place"]


def robot_mount_place(camera: CameraModel, grow_px: int = 2) -> np.ndarray:
    """Boolean image of the top face of the robot's mount (grown a little): nothing lies
    under it, so a rope end that meets it is the rope's end."""
    angles = np.linspace(0.0, 2 * np.pi, 48, endpoint=False)
    bx, by = REACHABLE.base_xy
    ring = np.column_stack([bx + MOUNT_RADIUS * np.cos(angles), by + MOUNT_RADIUS * np.sin(angles),
                            np.full(len(angles), camera.table_z + MOUNT_HEIGHT)])
    mask = np.zeros((camera.height, camera.width), np.uint8)
    px = camera.world_to_pixel(ring)
    if not np.all(np.isfinite(px)):
        return mask.astype(bool)
    cv2.fillPoly(mask, [np.rint(px).astype(np.int32)], 1)
    grown = cv2.dilate(mask, np.ones((2 * grow_px + 1, 2 * grow_px + 1), np.uint8))
    return np.asarray(grown, dtype=bool)
