"""Fixed marks on the table, where the camera model says they are: the check for a moved camera.

The channel is placed anew for every task, so its pose says nothing about the camera's: a
camera shifted 5 cm, or tilted a degree or two, sees what a channel placed 17-50 mm away would
look like, and the channel's size hardly changes. Marks that never move (a few discs in a
colour that is neither the table's nor the channel's black nor the rope's white, say blue,
stuck to the table where nothing is placed: camera.yaml's `landmarks`, world x, y and
diameter) pin the camera down: each must be found near where the model projects it, and its
centre must map back within LANDMARK_TOLERANCE_M. A mark whose place is covered by the
channel or the rope (even in part) is skipped: hidden, not moved.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from bt_gasket.geometry.camera import CameraModel
from bt_gasket.perception.segmentation import Segmentation

__all__ = ["LANDMARK_TOLERANCE_M", "LandmarkResidual", "landmark_places", "landmark_residuals"]

LANDMARK_TOLERANCE_M = 0.004  # a mark's centre, mapped back to the table, this close
SEARCH_RADIUS_M = 0.08  # looked for this far around where the model puts it


@dataclass(frozen=True)
class LandmarkResidual:
    """One mark: how far from its place the image puts it (None: not found near it)."""

    index: int
    x: float
    y: float
    error_mm: float | None
    hidden: bool = False  # its place is covered by the channel or the rope: not checked

    @property
    def ok(self) -> bool:
        return self.hidden or (self.error_mm is not None
                               and self.error_mm <= LANDMARK_TOLERANCE_M * 1000)

    def summary(self) -> str:
        where = f"landmark {self.index} at ({self.x * 1000:.0f}, {self.y * 1000:.0f}) mm"
        if self.hidden:
            return f"{where} is hidden"
        if self.error_mm is None:
            return f"{where} is not within {SEARCH_RADIUS_M * 1000:.0f} mm of its place"
        return f"{where} is seen {self.error_mm:.1f} mm from its place"


def landmark_places(camera: CameraModel, grow_px: int = 2) -> np.ndarray | None:
    """Boolean image of the landmark discs where the camera model puts them (grown a little),
    or None for a camera without landmarks. A mark is flat on the table: nothing lies under it."""
    if camera.landmarks is None:
        return None
    out = np.zeros((camera.height, camera.width), np.uint8)
    mpp = camera.metres_per_pixel
    for x, y, diameter in np.atleast_2d(np.asarray(camera.landmarks, float)):
        u, v = camera.world_to_pixel(np.array([[x, y]]))[0]
        if math.isfinite(u) and math.isfinite(v):
            cv2.circle(out, (round(u), round(v)), round(diameter / 2 / mpp) + grow_px, 1, -1)
    return out.astype(bool)


def landmark_residuals(seg: Segmentation, camera: CameraModel) -> list[LandmarkResidual]:
    """Each landmark of the camera, found as the blob of off-table pixels of its size nearest
    to its projection, and its centre's distance from its place on the table."""
    if camera.landmarks is None:
        return []
    marks = np.atleast_2d(np.asarray(camera.landmarks, float))
    mpp = camera.metres_per_pixel
    # the one-pixel band of blended pixels along a rope or body edge is "other" too, and a
    # rope lying against a mark joined it to the disc, so the blob was no disc (a matching
    # camera refused): an opening cuts such slivers off and leaves the disc
    coloured = cv2.morphologyEx(seg.other.astype(np.uint8), cv2.MORPH_OPEN,
                                np.ones((3, 3), np.uint8))
    covered = seg.channel | seg.gasket
    h, w = coloured.shape
    out = []
    for i, (x, y, diameter) in enumerate(marks):
        u, v = camera.world_to_pixel(np.array([[x, y]]))[0]
        r = (SEARCH_RADIUS_M + diameter) / mpp
        x0, x1 = int(max(u - r, 0)), int(min(u + r + 1, w))
        y0, y1 = int(max(v - r, 0)), int(min(v + r + 1, h))
        error = None
        rd = max(1, round(diameter / 2 / mpp))
        iu, iv = (round(u), round(v)) if math.isfinite(u) and math.isfinite(v) else (-1, -1)
        if 0 <= iu < w and 0 <= iv < h:
            place = covered[max(iv - rd, 0):iv + rd + 1, max(iu - rd, 0):iu + rd + 1]
            if place.size and np.count_nonzero(place) > 0.15 * place.size:
                out.append(LandmarkResidual(i, float(x), float(y), None, hidden=True))
                continue
        if x1 > x0 and y1 > y0 and math.isfinite(u) and math.isfinite(v):
            n, _, stats, centres = cv2.connectedComponentsWithStats(
                np.ascontiguousarray(coloured[y0:y1, x0:x1]), connectivity=8)
            area = math.pi * (diameter / 2 / mpp) ** 2
            best = None
            for k in range(1, n):
                bw, bh = stats[k, cv2.CC_STAT_WIDTH], stats[k, cv2.CC_STAT_HEIGHT]
                round_ = stats[k, cv2.CC_STAT_AREA] >= 0.6 * bw * bh and max(bw, bh) <= 1.6 * min(
                    bw, bh)  # a disc, not a sliver of blended edge pixels
                if not (0.5 * area <= stats[k, cv2.CC_STAT_AREA] <= 2.0 * area and round_):
                    continue
                centre = centres[k] + (x0, y0)
                d = float(np.hypot(*(centre - (u, v))))
                if best is None or d < best[0]:
                    best = (d, centre)
            if best is not None:
                seen = camera.pixel_to_table(best[1][None])[0]
                error = float(np.hypot(seen[0] - x, seen[1] - y)) * 1000
        out.append(LandmarkResidual(i, float(x), float(y), error))
    return out
