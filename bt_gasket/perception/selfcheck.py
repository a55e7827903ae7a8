"""The calibration's self-check: the channel seen through the camera model must keep its size.

The template fit is rigid, so it returns the definition's shape whatever the camera model
says; a camera that moved since calibration then gives a confident, wrong pose. The check
fits one more warp, an affine one (OpenCV's ECC again, on the half-size level, gasket and
occluder pixels masked out), from the template rendered at the fitted pose to the observed
dark pixels. A camera model that fits the image leaves that warp a rotation-free identity; a
camera raised or lowered scales it, a tilted one stretches and shears it. Its stretch along
the footprint's long and short sides, times their lengths, and its shear (how far a right
angle of the footprint opens or closes) are the residuals `bt-gasket perceive` prints.

A camera moved parallel to the table, or tilted without a change of scale at the channel,
sees what a channel placed elsewhere would look like; the channel alone cannot tell these
apart, so the check also compares fixed marks on the table (camera.yaml's `landmarks`) with
where the model puts them when they are given (landmarks.py).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from bt_gasket.geometry.camera import CameraModel
from bt_gasket.geometry.frames import Pose2D
from bt_gasket.perception.alignment import Roi
from bt_gasket.perception.templates import Template

__all__ = ["LENGTH_TOLERANCE", "SHEAR_TOLERANCE_DEG", "WIDTH_TOLERANCE", "ChannelFit",
           "channel_fit", "table_contrast"]

# Twin renders with the right model measure the body about a pixel narrower on each side than
# its definition (-0.5 to -1.1 % along the footprint, -1 to -4 % across a 68 mm straight body):
# an edge offset, not a scale, that weighs most on a narrow side. A camera 10 cm higher or
# lower than its model scales the channel by 9-11 %.
LENGTH_TOLERANCE = 0.04  # share of the footprint's long side
WIDTH_TOLERANCE = 0.08  # share of its short side
MIN_TOLERANCE_M = 0.003  # at least this, for a short or narrow footprint
# Past this share of the outline hidden (under the gasket or an object) the width is not
# checked: one long side of a bar is 40-45 % of its outline
HIDDEN_OUTLINE = 0.25
SHEAR_TOLERANCE_DEG = 1.0


@dataclass(frozen=True)
class ChannelFit:
    """How the observed channel differs from its definition (observed minus defined)."""

    length_mm: float  # footprint's long side
    width_mm: float  # footprint's short side
    angle_deg: float  # change of the footprint's right angle (shear)
    length_tol_mm: float
    width_tol_mm: float
    angle_tol_deg: float = SHEAR_TOLERANCE_DEG
    converged: bool = True
    angles_checked: bool = True  # a closed channel's corners; an open one has none
    # False when the gasket or an object hides so much of the outline (a rope lying along a
    # wall hides that whole side) that the fit cannot see the width: it would stretch into
    # the hidden side and refuse a right camera model
    width_checked: bool = True

    @property
    def ok(self) -> bool:
        return self.converged and abs(self.length_mm) <= self.length_tol_mm and (
            not self.width_checked or abs(self.width_mm) <= self.width_tol_mm) and (
            not self.angles_checked or abs(self.angle_deg) <= self.angle_tol_deg)

    def summary(self) -> str:
        if not self.converged:
            return "the affine check did not converge"
        angle = f"tolerance {self.angle_tol_deg:.1f}" if self.angles_checked else "not checked"
        width = (f"tolerance {self.width_tol_mm:.1f}" if self.width_checked
                 else "not checked: its outline is hidden")
        return (f"length {self.length_mm:+.1f} mm (tolerance {self.length_tol_mm:.1f}), width "
                f"{self.width_mm:+.1f} mm ({width}), corner angles "
                f"{self.angle_deg:+.2f} deg ({angle})")


def table_contrast(crop: np.ndarray, table: np.ndarray) -> np.ndarray:
    """Each pixel's colour distance from the table's median colour, blurred, scaled to 0-1.

    A blend of body and table lies between in proportion, whatever the body's colour (black,
    grey, or shaded walls), so an edge sits at the middle of its step, to a fraction of a
    pixel; `table` (bool, the crop's sure table pixels) must hold a few.
    """
    blurred = cv2.GaussianBlur(crop, (5, 5), 0).astype(np.float32)
    reference = np.median(blurred[table][::7], axis=0)  # every 7th: the same median, cheaper
    out = np.linalg.norm(blurred - reference, axis=2).astype(np.float32)
    return out / max(float(out.max()), 1.0)  # ECC ignores the scale; kept for range


def channel_fit(template: Template, pose: Pose2D, camera: CameraModel, image: np.ndarray,
                table_mask: np.ndarray, unknown: np.ndarray, roi: Roi) -> ChannelFit:
    """The residuals of an affine ECC fit of the rendered template to the image's brightness.

    The fit runs on each pixel's colour distance from the table, not on the thresholded
    mask: a threshold moves the body's edge by a pixel or so with the light, which a narrow
    body reads as a change of width, while the correlation coefficient ECC maximises is
    indifferent to the contrast and places an edge at the middle of its step. Only a
    footprint with corners (a closed channel) has angles to check: a bar's shear shows only
    at its ends, so an open channel's angle is reported, not held to the tolerance.
    `unknown` (the crop's gasket and occluder pixels) is masked out, with a margin as wide
    as the blur.
    """
    length_tol = max(MIN_TOLERANCE_M, LENGTH_TOLERANCE * template.length) * 1000
    width_tol = max(MIN_TOLERANCE_M, WIDTH_TOLERANCE * template.width) * 1000
    rendered = template.render(pose, camera, roi.shape, roi.offset, antialias=True)
    rendered_f = cv2.GaussianBlur(rendered.astype(np.float32) / 255.0, (5, 5), 0)
    # how far each pixel's colour is from the table's: a blend of body and table lies
    # between in proportion, whatever the body's colour (black, grey, or shaded walls)
    table = roi.crop(table_mask) & (unknown == 0)
    if np.count_nonzero(table) < 20:
        return ChannelFit(0.0, 0.0, 0.0, length_tol, width_tol, converged=False)
    observed_f = table_contrast(roi.crop(image), table)
    # unknown pixels and a margin around them: their blur reaches into the known ones
    margin = 1 - cv2.dilate(unknown.astype(np.uint8), np.ones((7, 7), np.uint8))
    outline = cv2.morphologyEx((rendered > 127).astype(np.uint8), cv2.MORPH_GRADIENT,
                               np.ones((3, 3), np.uint8)) > 0
    hidden = float(np.count_nonzero(outline & (margin == 0))) / max(
        int(np.count_nonzero(outline)), 1)
    # on the half-size level, as the rigid refinement: four times cheaper, the same stretch
    rendered_f, observed_f = cv2.pyrDown(rendered_f), cv2.pyrDown(observed_f)
    margin = (cv2.pyrDown(margin * 255) > 254).astype(np.uint8)
    warp = np.eye(2, 3, dtype=np.float32)
    criteria = (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, 40, 1e-5)
    try:
        _, found = cv2.findTransformECC(rendered_f, observed_f, warp, cv2.MOTION_AFFINE,
                                        criteria, margin, 1)
    except cv2.error:
        return ChannelFit(0.0, 0.0, 0.0, length_tol, width_tol, converged=False)
    m = np.asarray(found, dtype=float)[:, :2]
    # the footprint's long and short directions in the image, at its centre
    z = camera.table_z + template.channel.height
    c, s = math.cos(pose.yaw + template.axis), math.sin(pose.yaw + template.axis)
    centre = pose.apply(np.array([template.centre]))[0]
    ends = np.array([centre, centre + 0.05 * np.array([c, s]), centre + 0.05 * np.array([-s, c])])
    px = camera.world_to_pixel(np.column_stack([ends, np.full(3, z)]))
    along, across = px[1] - px[0], px[2] - px[0]
    along /= np.linalg.norm(along)
    across /= np.linalg.norm(across)
    ma, mc = m @ along, m @ across
    stretch_long = float(np.linalg.norm(ma))
    stretch_short = float(np.linalg.norm(mc))
    before = math.degrees(math.acos(float(np.clip(along @ across, -1.0, 1.0))))
    after = math.degrees(math.acos(float(np.clip(ma @ mc / (stretch_long * stretch_short),
                                                 -1.0, 1.0))))
    return ChannelFit(
        length_mm=(stretch_long - 1.0) * template.length * 1000,
        width_mm=(stretch_short - 1.0) * template.width * 1000,
        angle_deg=after - before,
        length_tol_mm=length_tol,
        width_tol_mm=width_tol,
        angles_checked=template.channel.closed,
        width_checked=hidden <= HIDDEN_OUTLINE,
    )
