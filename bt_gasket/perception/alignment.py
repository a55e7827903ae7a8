"""Template alignment: the paper's box-and-rotation search, then a sub-pixel ECC refinement.

The paper puts the template on the detection box and keeps the rotation with the largest
overlap, trying the angles that the box's 90 degree ambiguity allows (the authors' code tries
theta, -theta, 90 +- theta, ...). That is good to about a pixel and a degree; the goals ask for
3 mm and 1 degree, so the best candidate is refined by OpenCV's ECC image alignment (a rigid
warp maximising the correlation of the rendered template with the observed mask, ignoring
pixels that may be occluders) and re-rendered at the new pose once more, so parallax stays
exact.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from bt_gasket.geometry.camera import CameraModel
from bt_gasket.geometry.frames import Pose2D, wrap_angle
from bt_gasket.perception.templates import Template, projector


@dataclass(frozen=True)
class Box:
    """A minimum-area rectangle in the image and its size and direction on a world plane."""

    centre: np.ndarray  # world xy
    length: float  # long side, m
    width: float  # short side, m
    axis: float  # world direction of the long side, rad
    corners_px: np.ndarray  # (4,2) image corners

    @property
    def aspect(self) -> float:
        return self.length / max(self.width, 1e-9)


@dataclass(frozen=True)
class Roi:
    """A crop of the image (x0, y0 inclusive; x1, y1 exclusive)."""

    x0: int
    y0: int
    x1: int
    y1: int

    @property
    def offset(self) -> tuple[float, float]:
        return (float(self.x0), float(self.y0))

    @property
    def shape(self) -> tuple[int, int]:
        return (self.y1 - self.y0, self.x1 - self.x0)

    def crop(self, image: np.ndarray) -> np.ndarray:
        return image[self.y0:self.y1, self.x0:self.x1]


def min_area_box(contour_px: np.ndarray, camera: CameraModel, z: float) -> Box:
    """cv2.minAreaRect of a contour (pixels), measured on the world plane at height z."""
    rect = cv2.minAreaRect(np.asarray(contour_px, np.float32).reshape(-1, 1, 2))
    corners_px = cv2.boxPoints(rect).astype(float)
    corners = camera.pixel_to_table(corners_px, z)
    e1, e2 = corners[1] - corners[0], corners[2] - corners[1]
    l1, l2 = float(np.linalg.norm(e1)), float(np.linalg.norm(e2))
    long_edge = e1 if l1 >= l2 else e2
    return Box(
        centre=corners.mean(axis=0),
        length=max(l1, l2),
        width=min(l1, l2),
        axis=math.atan2(long_edge[1], long_edge[0]),
        corners_px=corners_px,
    )


def candidate_poses(template: Template, box: Box) -> list[Pose2D]:
    """Template poses that put its footprint box on the observed box: four quarter turns."""
    poses = []
    cx, cy = template.centre
    for k in range(4):
        yaw = wrap_angle(box.axis - template.axis + k * math.pi / 2)
        c, s = math.cos(yaw), math.sin(yaw)
        x = box.centre[0] - (c * cx - s * cy)
        y = box.centre[1] - (s * cx + c * cy)
        poses.append(Pose2D(float(x), float(y), yaw))
    return poses


def overlap(predicted: np.ndarray, observed: np.ndarray, known: np.ndarray) -> float:
    """Intersection over union of two masks, counted only where the pixel class is known."""
    p = (predicted > 0) & known
    o = (observed > 0) & known
    union = int(np.count_nonzero(p | o))
    return int(np.count_nonzero(p & o)) / union if union else 0.0


def best_candidates(template: Template, box: Box, camera: CameraModel, observed: np.ndarray,
                    known: np.ndarray, roi: Roi, keep: int = 1) -> list[Pose2D]:
    """The candidate poses with the largest overlaps, best first (the paper's alignment)."""
    scored = []
    for pose in candidate_poses(template, box):
        mask = template.render(pose, camera, roi.shape, roi.offset)
        scored.append((overlap(mask, observed, known), pose))
    scored.sort(key=lambda item: -item[0])
    return [pose for _, pose in scored[:keep]]


ROTATION_STEPS = 24  # the wider search's starts: every 15 degrees


def rotated_candidates(template: Template, camera: CameraModel, observed: np.ndarray,
                       known: np.ndarray, roi: Roi, keep: int = 2) -> list[Pose2D]:
    """Starts every 15 degrees, centroid on centroid, the best overlaps first.

    The box's quarter turns assume the observed box lies along the same sides as the
    template's. A nearly square footprint breaks that: the minimum-area box of a near
    equilateral triangle lies along whichever side a pixel favours, so its best quarter turn
    can be a third of a turn out (0.66 overlap, refused by the camera check).
    """
    ys, xs = np.nonzero(observed)
    if not len(xs):
        return []
    centre_px = np.array([[xs.mean() + roi.offset[0], ys.mean() + roi.offset[1]]])
    centre = camera.pixel_to_table(centre_px, camera.table_z + template.channel.height / 2)[0]
    tx, ty = _centroid(template.local_rings)
    scored = []
    for k in range(ROTATION_STEPS):
        yaw = wrap_angle(2 * math.pi * k / ROTATION_STEPS)
        c, s = math.cos(yaw), math.sin(yaw)
        pose = Pose2D(float(centre[0] - (c * tx - s * ty)), float(centre[1] - (s * tx + c * ty)),
                      yaw)
        mask = template.render(pose, camera, roi.shape, roi.offset)
        scored.append((overlap(mask, observed, known), pose))
    scored.sort(key=lambda item: -item[0])
    return [pose for _, pose in scored[:keep]]


def _centroid(rings: tuple[np.ndarray, ...]) -> tuple[float, float]:
    """The area centroid of an outline (the first ring) less its holes (the others)."""
    total, cx, cy = 0.0, 0.0, 0.0
    for i, ring in enumerate(rings):
        m = cv2.moments(np.asarray(ring, np.float32))
        sign = 1.0 if i == 0 else -1.0
        total += sign * m["m00"]
        cx += sign * m["m10"]
        cy += sign * m["m01"]
    return (cx / total, cy / total) if total else (0.0, 0.0)


def refine(template: Template, pose: Pose2D, camera: CameraModel, observed: np.ndarray,
           known: np.ndarray, roi: Roi, rounds: int = 2) -> Pose2D:
    """Sub-pixel pose by ECC (rigid warp) between the rendered template and the observation."""
    observed_f = (observed > 0).astype(np.float32)
    mask = known.astype(np.uint8)
    z = camera.table_z + template.channel.height
    observed_half = cv2.pyrDown(observed_f)
    mask_half = (cv2.pyrDown(mask * 255) > 127).astype(np.uint8)
    for i in range(rounds):
        # ECC runs on the half-size pyramid level: four times cheaper and a wider reach; on
        # twin renders the full size gained under 0.1 mm
        rendered = template.render(pose, camera, roi.shape, roi.offset, antialias=True)
        rendered_half = cv2.pyrDown(rendered.astype(np.float32) / 255.0)
        warp = np.eye(2, 3, dtype=np.float32)
        criteria = (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, 40 if i == 0 else 20, 1e-5)
        try:
            _, found = cv2.findTransformECC(rendered_half, observed_half, warp,
                                            cv2.MOTION_EUCLIDEAN, criteria, mask_half, 3)
        except cv2.error:
            break  # no convergence: keep the overlap search's pose
        warp = np.asarray(found, dtype=np.float32)
        warp[:, 2] *= 2.0  # half-size pixels to full-size pixels
        moved = _apply_warp(template, pose, camera, warp, roi, z)
        if moved is None:
            break
        pose = moved
    return pose


def _apply_warp(template: Template, pose: Pose2D, camera: CameraModel, warp: np.ndarray,
                roi: Roi, z: float) -> Pose2D | None:
    """The world pose whose template lands where the image warp moved it (a 2D Kabsch fit)."""
    pts = np.vstack(template.rings(pose))
    px = projector(camera)(np.column_stack([pts, np.full(len(pts), z)]))
    local = px - np.asarray(roi.offset)
    moved = local @ warp[:, :2].T.astype(float) + warp[:, 2].astype(float)
    new = camera.pixel_to_table(moved + np.asarray(roi.offset), z)
    if not np.all(np.isfinite(new)):
        return None
    rot, trans = rigid_fit(pts, new)
    dyaw = math.atan2(rot[1, 0], rot[0, 0])
    centre = rot @ np.array([pose.x, pose.y]) + trans
    return Pose2D(float(centre[0]), float(centre[1]), wrap_angle(pose.yaw + dyaw))


def rigid_fit(src: np.ndarray, dst: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rotation R and translation t minimising |R src + t - dst| (2D Kabsch)."""
    cs, cd = src.mean(axis=0), dst.mean(axis=0)
    u, _, vt = np.linalg.svd((src - cs).T @ (dst - cd))
    d = np.sign(np.linalg.det(vt.T @ u.T))
    rot = vt.T @ np.diag([1.0, d]) @ u.T
    return rot, cd - rot @ cs

