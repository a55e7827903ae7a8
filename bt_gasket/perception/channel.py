"""The channel pipeline: from a Frame to a ChannelEstimate in world metres.

Steps (each a function of its own module, tested alone): Gaussian smoothing and pixel classes
(segmentation), candidate regions and their contours simplified by Ramer-Douglas-Peucker, the
minimum-area box, classification by aspect ratio (and length) against templates rendered from
the channel definitions, the paper's rotation search and an ECC refinement (alignment), and the
ordered centreline: the definition's own centreline at the fitted pose ("model", default), or
the paper's skeleton of the aligned template ordered by a graph walk ("skeleton").
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Literal

import cv2
import numpy as np

from bt_gasket.blackboard import ChannelEstimate, ChannelPose
from bt_gasket.geometry import ChannelDef, GasketSpec, Pose2D
from bt_gasket.geometry.camera import CameraModel, Frame
from bt_gasket.geometry.frames import wrap_angle
from bt_gasket.perception import skeleton as sk
from bt_gasket.perception.alignment import (
    Box,
    Roi,
    best_candidates,
    min_area_box,
    overlap,
    refine,
    rotated_candidates,
)
from bt_gasket.perception.colours import frame_colours
from bt_gasket.perception.errors import (
    BadImage,
    CameraMismatch,
    ChannelAmbiguous,
    ChannelNotFound,
    ChannelOutOfView,
)
from bt_gasket.perception.robot_mount import robot_mount_place
from bt_gasket.perception.segmentation import (
    Method,
    Segmentation,
    SegmentationParams,
    check_image,
    segment,
    smooth,
)
from bt_gasket.perception.selfcheck import ChannelFit, channel_fit, table_contrast
from bt_gasket.perception.templates import Template, registered_templates

CentrelineSource = Literal["model", "skeleton"]
MIN_SCORE = 0.6  # below this overlap nothing is called a channel
NEAR_SQUARE = 0.9  # footprint width / length above which every 15 degrees is tried
ACCEPT_SCORE = 0.85  # at or above it the first (nearest-aspect) template is taken
HALF_TURN_MARGIN = 0.1  # the worse half turn's residual must exceed the better's by this share
TOUCHED_MARGIN = 0.3  # that share when a dark object lies against the body
MIN_EVIDENCE = 0.3  # and this share of the pixels where the two differ must be seen
# a region of a template's aspect (within 5 %) but not its size (more than 5 % off) that fits
# no template is that channel seen through a wrong camera model, not a channel unknown
SCALED = 0.05


@dataclass
class Candidate:
    """One region that may be the channel, with its contour and box."""

    mask: np.ndarray  # bool, full image
    contour_px: np.ndarray  # (N,2) x, y simplified outer contour
    box: Box
    roi: Roi
    touches_border: bool


@dataclass
class ChannelDetection:
    """The estimate and what an overlay or a bench needs to show how it was reached."""

    estimate: ChannelEstimate
    template: Template
    pose: Pose2D
    candidate: Candidate
    tried: list[tuple[str, float]] = field(default_factory=list)
    skeleton_px: np.ndarray | None = None  # (N,2) x, y ordered skeleton (skeleton source)
    fit: ChannelFit | None = None  # the camera self-check's residuals


def pixel_scale(camera: CameraModel) -> float:
    """Metres per pixel at the table, with a clear error for a camera that cannot see it."""
    mpp = camera.metres_per_pixel
    if not math.isfinite(mpp) or mpp <= 0:
        raise BadImage("the camera model does not see the table plane (check cam_to_world)")
    return mpp


def opening_kernel(camera: CameraModel, templates: Sequence[Template]) -> int:
    """An odd kernel wider than the gasket and narrower than any channel body, px."""
    mpp = pixel_scale(camera)
    body = min(t.channel.body_width for t in templates)
    width = min(1.4 * GasketSpec().diameter, 0.7 * body) / mpp
    return max(3, math.ceil(width) | 1)


def find_candidates(seg: Segmentation, camera: CameraModel, templates: Sequence[Template],
                    limit: int = 4) -> list[Candidate]:
    """Regions off the table big enough to be a channel, largest first.

    Everything that is not table counts, so a rope lying in or across the body (and the grey
    pixels where rope and body blend) does not cut it apart; an opening wider than the rope
    then removes rope lying on the table. Only the dark pixels are matched to templates.
    """
    k = opening_kernel(camera, templates)
    kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (k, k))
    region = cv2.morphologyEx((~seg.table).astype(np.uint8), cv2.MORPH_OPEN, kernel)
    # the robot's mount is no channel: a channel placed against it would merge with it into
    # one region running out of the image (the plate sits at the image's edge)
    region[robot_mount_place(camera)] = 0
    _, labels, stats, _ = cv2.connectedComponentsWithStats(region, connectivity=8)
    mpp = pixel_scale(camera)
    min_area = 0.3 * min(t.top_area for t in templates) / mpp**2
    h, w = seg.channel.shape
    order = np.argsort(-stats[1:, cv2.CC_STAT_AREA]) + 1
    mean_height = float(np.mean([t.channel.height for t in templates]))
    out: list[Candidate] = []
    for lab in order[:limit]:
        if stats[lab, cv2.CC_STAT_AREA] < min_area:
            break
        mask = labels == lab
        if np.count_nonzero(mask & seg.channel) < 0.25 * np.count_nonzero(mask):
            continue  # mostly not dark: a bundle of rope, the gripper, a bright object
        # the box is fitted to the dark pieces only: an occluder (gripper, rope) merged into
        # the region must not stretch it; pieces as small as a gripper's dark parts are left out
        dark = (mask & seg.channel).astype(np.uint8)
        contours, _ = cv2.findContours(dark, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
        areas = [cv2.contourArea(c) for c in contours]
        pieces = [c for c, a in zip(contours, areas, strict=True) if a >= 0.05 * sum(areas)]
        # Ramer-Douglas-Peucker, as the paper, then the minimum-area box of every piece
        simplified = [cv2.approxPolyDP(c, 1.0, True).reshape(-1, 2) for c in pieces]
        x, y, bw, bh = (int(v) for v in stats[lab, :4])
        pad = 2 * k + 10
        roi = Roi(max(x - pad, 0), max(y - pad, 0), min(x + bw + pad, w), min(y + bh + pad, h))
        box = min_area_box(np.vstack(simplified), camera, camera.table_z + mean_height)
        contour = max(simplified, key=len)
        touches = x <= 0 or y <= 0 or x + bw >= w or y + bh >= h
        out.append(Candidate(mask, contour, box, roi, touches))
    return out


def classify_order(box: Box, templates: Sequence[Template]) -> list[Template]:
    """Templates nearest first by aspect ratio (the paper) and length (scale is known here)."""

    def distance(t: Template) -> float:
        return abs(math.log(box.aspect / t.aspect)) + abs(math.log(box.length / t.length))

    return sorted(templates, key=distance)


def detect_channel(frame: Frame, *, method: Method = "hsv",
                   centreline: CentrelineSource = "model",
                   params: SegmentationParams | None = None,
                   templates: Sequence[Template] | None = None,
                   min_score: float = MIN_SCORE,
                   segmentation: Segmentation | None = None,
                   check_camera: bool = True) -> ChannelDetection:
    """Find, classify and localise the channel; raise a PerceptionError saying why not.

    `segmentation` lets a caller that also looks for the gasket classify the pixels once.
    `check_camera` refuses (CameraMismatch) a channel whose size or shape through the camera
    model differs from its definition (selfcheck.py).
    """
    image = check_image(frame.image, frame.camera)
    camera = frame.camera
    temps = list(templates or registered_templates())
    if segmentation is None:
        params = params or frame_colours(frame, image)
    seg = segmentation or segment(smooth(image, params), method, params)
    candidates = find_candidates(seg, camera, temps)
    if not candidates:
        raise ChannelNotFound("no channel in view: no dark region as large as a channel body")
    k = opening_kernel(camera, temps)
    grow = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (k + 2, k + 2))
    best: tuple[float, Template, Pose2D, Candidate] | None = None
    tried: list[tuple[str, float]] = []
    for cand in candidates:
        roi = cand.roi
        observed, known = _observation(cand, seg, grow)
        for template in classify_order(cand.box, temps):
            score, pose = -1.0, None
            fits: list[tuple[float, Pose2D]] = []
            # the paper keeps the best-overlapping rotation; refining the second best too when
            # the first fits poorly keeps an occluder from locking in a half-turned fit
            for start in best_candidates(template, cand.box, camera, observed, known, roi, 2):
                fitted = refine(template, start, camera, observed, known, roi)
                s = overlap(template.render(fitted, camera, roi.shape, roi.offset), observed,
                            known)
                fits.append((s, fitted))
                if s > score:
                    score, pose = s, fitted
                if score >= ACCEPT_SCORE and not template.half_turn_near:
                    break
            # maybe the box lies along another side: turn wider. A nearly square footprint
            # (a near-equilateral triangle) also fits a third of a turn out at 0.87
            square = template.width > NEAR_SQUARE * template.length
            if score < ACCEPT_SCORE or square:
                # a near-equilateral triangle nearly fits a third of a turn out either way, so
                # the two best starts could both be wrong ones (a blue triangle: 0.90 overlap,
                # 120 degrees out); the best four hold a start near each of its three fits
                for start in rotated_candidates(template, camera, observed, known, roi,
                                                keep=4 if square else 2):
                    fitted = refine(template, start, camera, observed, known, roi)
                    s = overlap(template.render(fitted, camera, roi.shape, roi.offset),
                                observed, known)
                    if s > score:
                        score, pose = s, fitted
            assert pose is not None
            tried.append((template.kind, round(score, 4)))
            if best is None or score > best[0]:
                best = (score, template, pose, cand)
            if score >= ACCEPT_SCORE:
                break
        if best is not None and best[0] >= ACCEPT_SCORE:
            break
    assert best is not None
    score, template, pose, cand = best
    if score < min_score:
        size = cand.box.length / template.length
        if abs(math.log(size)) > SCALED and abs(math.log(cand.box.aspect / template.aspect)) \
                < SCALED:
            raise CameraMismatch(
                f"the camera model does not fit this image: recalibrate (the dark region has "
                f"the {template.kind} channel's shape at {size:.0%} of its size; overlap "
                f"{score:.2f})")
        raise ChannelNotFound(
            f"no channel matched a template: best was {template.kind} with overlap "
            f"{score:.2f} (need {min_score:.2f})")
    if cand.touches_border:
        raise ChannelOutOfView(
            f"the {template.kind} channel runs out of the image; move it (or the camera) so "
            "all of it is in view")
    observed, known = _observation(cand, seg, grow)
    for margin in (5, 2):  # coarse, then tight: a touching object's edge pixels go too
        pose = robust_refine(template, pose, camera, observed, known, cand.roi, margin)
    if template.half_turn_near:
        pose = which_way_round(template, pose, camera, image, seg, observed, known, cand.roi)
    pose = canonical_pose(template, pose)
    # the gasket and occluders are unknown; the thin band of blended pixels along the body's
    # edge (neither table nor dark) is where the edge is, so an opening keeps it in
    other = cv2.morphologyEx(seg.other.astype(np.uint8), cv2.MORPH_OPEN,
                             np.ones((5, 5), np.uint8)).astype(bool)
    unknown = cand.roi.crop(seg.gasket | other)
    # and whatever is off the table outside this region (a black box 2 cm away): in the crop,
    # the affine fit would otherwise lean towards it (corner angles +1.6 to +2.3 degrees)
    region = cand.roi.crop(cv2.dilate(cand.mask.astype(np.uint8), grow)).astype(bool)
    unknown |= cand.roi.crop(~seg.table) & ~region
    fit = channel_fit(template, pose, camera, image, seg.table, unknown, cand.roi)
    touching = ""
    if not fit.ok:
        # a dark object pressed against the body also bends the fit: without its blob, the
        # rest of the outline must fit (the channel is then right); a wrong camera model
        # misfits the whole outline, not one place
        blob = touching_blob(template, pose, camera, observed, cand.roi)
        if blob is not None:
            fit = channel_fit(template, pose, camera, image, seg.table, unknown | blob,
                              cand.roi)
            ys, xs = np.nonzero(blob)
            touching = (f", or a dark object lies against the channel near pixel "
                        f"({xs.mean() + cand.roi.x0:.0f}, {ys.mean() + cand.roi.y0:.0f}): "
                        "move it")
    if check_camera and not fit.ok:
        raise CameraMismatch(f"the camera model does not fit this image: recalibrate (the "
                             f"{template.kind} channel measures {fit.summary()}){touching}")
    # what is left of a dark object pressed against the body lies within robust_refine's
    # margins and still pulls the fit (1.2-3.8 mm, up to 1.4 degrees): without the object's
    # blob, grown, the rest of the outline decides. Only after the self-check: through a
    # stale model a bar's overshooting end is such a blob too, and fitted without it the
    # bar's length no longer showed the camera's move
    blob = touching_blob(template, pose, camera, observed, cand.roi)
    if blob is not None:
        pose = canonical_pose(template, refine(template, pose, camera, observed & ~blob,
                                               known & ~blob, cand.roi))
    skel_px = None
    if centreline == "skeleton":
        skel_px = template_skeleton(template, pose, camera, cand.roi)
        estimate = channel_estimate(template.channel, pose, score,
                                    skeleton_points(template, skel_px, camera))
    else:
        estimate = channel_estimate(template.channel, pose, score)
    return ChannelDetection(estimate, template, pose, cand, tried, skel_px, fit)


def which_way_round(template: Template, pose: Pose2D, camera: CameraModel, image: np.ndarray,
                    seg: Segmentation, observed: np.ndarray, known: np.ndarray,
                    roi: Roi) -> Pose2D:
    """Of the fit and its half turn (refined the same way), the one the image's grey levels
    agree with where they differ.

    A nearly half-turn symmetric shape (an S-bend whose two straight ends differ by 6.6 mm)
    fits both ways with overlaps within noise (0.890 against 0.888); the wrong way is about
    3.5 mm off, one to two pixels at each end and along the bends' flanks. Thresholded, those
    pixels are the blended edge itself, and a blurred, JPEG-compressed photo moves them by as
    much, so the vote on the mask was wrong in 16 of 40 photo-like frames. The grey levels
    keep the sub-pixel edge: each fit, rendered antialiased and blurred as the image, is
    compared with each pixel's colour distance from the table (the self-check's observation)
    over the band where the fits differ, as a least-squares fit of gain and offset; the same
    pixels, the same noise, for both, so only the shape tells. A margin below `HALF_TURN_MARGIN`
    is no evidence either way: refused. The search's overlaps cannot decide it: under the
    photo-like degradation the wider rotation search's best overlap was the wrong way round.
    """
    other = refine(template, template.half_turned(pose), camera, observed, known, roi)
    for margin in (5, 2):
        other = robust_refine(template, other, camera, observed, known, roi, margin)
    fits = [pose, other]
    # the rope and objects are unknown; the thin band of blended pixels along the body's
    # edge ("other" too, and the whole edge of a coloured body through JPEG's chroma
    # subsampling) is the evidence itself, so an opening keeps it in
    objects = cv2.morphologyEx(seg.other.astype(np.uint8), cv2.MORPH_OPEN,
                               np.ones((5, 5), np.uint8)).astype(bool)
    unknown = roi.crop(seg.gasket | objects)
    table = roi.crop(seg.table) & ~unknown
    if np.count_nonzero(table) < 20:
        raise ChannelAmbiguous(f"the {template.kind} channel fits its image both ways round "
                               "and no table around it is in view to tell which")
    soft = table_contrast(roi.crop(image), table)
    renders = [template.render(p, camera, roi.shape, roi.offset, antialias=True) for p in fits]
    differ = (renders[0] > 127) != (renders[1] > 127)
    band = cv2.dilate(differ.astype(np.uint8), np.ones((5, 5), np.uint8)) > 0
    whole = int(np.count_nonzero(band))
    band &= cv2.dilate(unknown.astype(np.uint8), np.ones((7, 7), np.uint8)) == 0
    o = soft[band].astype(float)
    if len(o) < max(20, MIN_EVIDENCE * whole):
        raise ChannelAmbiguous(f"the {template.kind} channel fits its image both ways round "
                               "and nothing in view tells which: too little of where the two "
                               "differ is visible")
    residuals = []
    for r in renders:
        x = cv2.GaussianBlur(r.astype(np.float32) / 255.0, (5, 5), 0)[band].astype(float)
        design = np.column_stack([x, np.ones_like(x)])
        coef, *_ = np.linalg.lstsq(design, o, rcond=None)
        residuals.append(float(np.sum((o - design @ coef) ** 2)))
    worse, better = max(residuals), min(residuals)
    # a dark object against the body adds dark pixels neither fit explains to both
    # residuals (a black box: wrong turns won by 15-21 %), so then more is asked
    touched = touching_blob(template, pose, camera, observed, roi) is not None
    if worse <= (1 + (TOUCHED_MARGIN if touched else HALF_TURN_MARGIN)) * better:
        raise ChannelAmbiguous(
            f"the {template.kind} channel fits its image both ways round (turned half round it "
            f"moves a few mm; residuals {better:.1f} and {worse:.1f}): take a sharper image, or "
            "clear what lies against it")
    return fits[int(np.argmin(residuals))]


def _observation(cand: Candidate, seg: Segmentation,
                 grow: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """In the candidate's crop: its dark pixels, and the pixels whose class is sure."""
    region = cand.roi.crop(cv2.dilate(cand.mask.astype(np.uint8), grow)).astype(bool)
    observed = cand.roi.crop(seg.channel) & region
    return observed, cand.roi.crop(seg.table) | observed


def robust_refine(template: Template, pose: Pose2D, camera: CameraModel, observed: np.ndarray,
                  known: np.ndarray, roi: Roi, margin_px: int = 5) -> Pose2D:
    """Refit once more without dark pixels the fit cannot explain (a dark object touching).

    Pixels more than margin_px outside the fitted silhouette are no misfit of a pose that is
    already within a pixel or two: they belong to something else. They become unknown, like
    the rope, and the pose is refined again; the new pose is kept only if it explains the
    rest better.
    """
    fitted = template.render(pose, camera, roi.shape, roi.offset)
    k = 2 * margin_px + 1
    near = cv2.dilate(fitted, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (k, k))) > 0
    outliers = observed & ~near
    if np.count_nonzero(outliers) < 0.01 * np.count_nonzero(observed):
        return pose
    kept, sure = observed & ~outliers, known & ~outliers
    moved = refine(template, pose, camera, kept, sure, roi)
    before = overlap(fitted, kept, sure)
    after = overlap(template.render(moved, camera, roi.shape, roi.offset), kept, sure)
    return moved if after > before else pose


def touching_blob(template: Template, pose: Pose2D, camera: CameraModel,
                  observed: np.ndarray, roi: Roi, margin_px: int = 4) -> np.ndarray | None:
    """The largest blob of dark pixels outside the fitted silhouette (grown by a margin), or
    None when there are hardly any."""
    fitted = template.render(pose, camera, roi.shape, roi.offset)
    k = 2 * margin_px + 1
    near = cv2.dilate(fitted, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (k, k))) > 0
    outliers = (observed & ~near).astype(np.uint8)
    if np.count_nonzero(outliers) < 0.01 * max(int(np.count_nonzero(observed)), 1):
        return None
    _, labels, stats, _ = cv2.connectedComponentsWithStats(outliers, connectivity=8)
    biggest = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
    grow = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (4 * margin_px + 1,) * 2)
    return cv2.dilate((labels == biggest).astype(np.uint8), grow).astype(bool)


def perceive_channel(frame: Frame, **options: object) -> ChannelEstimate:
    """The channel in a frame, in world metres (see detect_channel for the options)."""
    return detect_channel(frame, **options).estimate  # type: ignore[arg-type]


def canonical_pose(template: Template, pose: Pose2D) -> Pose2D:
    """For a shape that looks the same turned half way, the yaw in (-90, 90] degrees.

    The half turn is about the footprint's centre, the point the shape is symmetric about
    (a straight bar's origin; a rounded rectangle's middle, not its first corner).
    """
    yaw = wrap_angle(pose.yaw)
    if template.half_turn_symmetric and not (-math.pi / 2 < yaw <= math.pi / 2):
        return template.half_turned(pose)
    return Pose2D(pose.x, pose.y, yaw)


def template_skeleton(template: Template, pose: Pose2D, camera: CameraModel,
                      roi: Roi) -> np.ndarray:
    """The paper's step: skeletonise the aligned template's top face and order it, (N,2) x, y."""
    top = template.render(pose, camera, roi.shape, roi.offset, prism=False) > 0
    skel = sk.skeletonize(top)
    z = camera.table_z + template.channel.height
    model = camera.world_to_pixel(np.column_stack([
        template.channel.sample(8, pose), np.full(8, z)])) - np.asarray(roi.offset)
    if template.channel.closed:
        corners = camera.world_to_pixel(np.column_stack([
            template.channel.point_at(template.channel.corner_fractions()[:2], pose),
            np.full(2, z)])) - np.asarray(roi.offset)
        path = sk.order_loop(sk.loop_core(skel), (corners[0][1], corners[0][0]),
                             (corners[1][1], corners[1][0]))
    else:
        path, _ = sk.main_path(skel, 10**9)
        if len(path) and (np.linalg.norm(path[0][::-1] - model[0])
                          > np.linalg.norm(path[-1][::-1] - model[0])):
            path = path[::-1]
    if len(path) < 2:
        raise ChannelNotFound("the aligned template's skeleton is empty (channel too small?)")
    return path[:, ::-1].astype(float) + np.asarray(roi.offset)


def skeleton_points(template: Template, skel_px: np.ndarray, camera: CameraModel) -> np.ndarray:
    """Skeleton pixels mapped to the rim plane, world (N,2)."""
    return camera.pixel_to_table(skel_px, camera.table_z + template.channel.height)


def channel_estimate(channel: ChannelDef, pose: Pose2D, score: float,
                     centreline: np.ndarray | None = None,
                     spacing: float = 0.002) -> ChannelEstimate:
    """The blackboard estimate: ordered centreline, ends or corners and sides, in world metres."""
    if centreline is None:
        centreline = model_centreline(channel, pose, spacing)
    closed_line = np.vstack([centreline, centreline[:1]]) if channel.closed else centreline
    length = float(np.linalg.norm(np.diff(closed_line, axis=0), axis=1).sum())
    estimate = ChannelEstimate(
        kind=channel.kind,
        pose=ChannelPose(x=pose.x, y=pose.y, yaw=pose.yaw),
        centreline=centreline,
        length=length,
        closed=channel.closed,
        rim_height=channel.height,
        score=float(score),
    )
    if not channel.closed:
        estimate.endpoints = np.vstack([centreline[0], centreline[-1]])
        return estimate
    model_corners = channel.point_at(np.array(channel.corner_fractions()), pose)
    idx = [int(np.argmin(np.linalg.norm(centreline - c, axis=1))) for c in model_corners]
    estimate.corners = centreline[idx]
    estimate.corner_index = idx
    segments = []
    for i, start in enumerate(idx):
        end = idx[(i + 1) % len(idx)]
        if end > start:
            segments.append(centreline[start:end + 1])
        else:
            segments.append(np.vstack([centreline[start:], centreline[:end + 1]]))
    estimate.segments = segments
    estimate.segment_names = list(channel.side_names)
    return estimate


def model_centreline(channel: ChannelDef, pose: Pose2D, spacing: float = 0.002) -> np.ndarray:
    """The definition's centreline at pose, every `spacing` m; a closed one holds its corners."""
    if not channel.closed or not channel.corners:
        n = max(2, math.ceil(channel.length / spacing) + (0 if channel.closed else 1))
        return channel.sample(n, pose)
    parts = []
    for s0, s1 in channel.side_bounds():
        n = max(2, math.ceil((s1 - s0) * channel.length / spacing))
        parts.append(channel.point_at(np.linspace(s0, s1, n, endpoint=False), pose))
    return np.vstack(parts)
