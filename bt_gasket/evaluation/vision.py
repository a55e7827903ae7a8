"""Scoring from the cameras: alignment and insertion judged from the final images, so a real
cell scores like the twin.

The authors scored by the overlap of the gasket mask with the channel mask aligned to the
overhead image (`evaluate_overhead.py`). Here, as there, perception finds and aligns the
channel (in the image taken before the trial, when no gasket hides it); then along its
centreline:

- alignment is the share of the channel whose groove the overhead gasket mask covers;
- insertion is the share that is aligned and, in the front image, shows no gasket above the
  rim. From above a seated and a raised rope look alike, so height comes from the front
  camera: a point at rim + a few mm that is gasket-white means the rope stands proud there.
  A rope left on the mouth stands only 1-4 mm proud (it sinks part way into the soft lips),
  which the blurred mask erodes away at the front camera's 0.6 px per mm; so the unblurred
  mask is also probed at rim + 1 mm, the ground truth's own tolerance, plus half a pixel (a
  seated rope's top is 0.3 mm above the rim and stays below that probe).
  Rays through such a point go on down to the table behind it; where they would meet gasket
  the overhead image saw lying there, the point is ambiguous and left out of the estimate.
  Where the channel runs away from the camera, a rope seated further along images above a
  near probe; such a probe does not count, and a sample whose rim probe is so hidden is
  ambiguous too.

`iou` is the authors' own number: gasket mask vs aligned groove mask, intersection over union.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from pydantic import BaseModel, ConfigDict

from bt_gasket.blackboard import ChannelEstimate
from bt_gasket.evaluation.truth import Share, bin_label
from bt_gasket.geometry.camera import CameraModel, Frame
from bt_gasket.geometry.channels import channel_def
from bt_gasket.geometry.paths import Polyline, resample

__all__ = [
    "ChannelLine",
    "channel_length",
    "channel_line",
    "covered_samples",
    "front_masks",
    "groove_iou",
    "raised_samples",
    "raised_sections",
    "score_frames",
]

SAMPLES = 160  # centreline samples: ~4 mm apart on a 26.5 in channel
COVER_SHARE = 0.5  # of a groove-wide disc that must be gasket for the point to count aligned
RAISED_HEIGHTS = (0.002, 0.004, 0.006)  # above the rim, m, probed in the front image
RAISED_VOTES = 2  # of RAISED_HEIGHTS that must be gasket-coloured
RIM_PROBE = 0.001  # m above the rim probed in the unblurred front mask (truth's tolerance)
MIN_SECTION = 0.02  # m: a proud run shorter than this (about 5 samples) is pixel noise
ROPE_TOP = 0.0127  # a gasket lying on the table is this tall
MARCH_STEP = 0.002  # m in plan between the points a probe's ray is tested at
MARCH_REACH = 0.3  # m in plan past the probe: the ray is below the groove's floor by then
NEAR_SKIP = 0.03  # m behind a probe where the ray still passes above a seated neighbour


class VisionScore(BaseModel):
    """Alignment and insertion judged from camera images only, as on a real cell."""

    model_config = ConfigDict(extra="allow")

    alignment: Share = None
    insertion: Share = None
    alignment_bin: str | None = None
    insertion_bin: str | None = None
    iou: float | None = None  # gasket mask vs aligned channel mask (the authors' helper)
    method: str = ""
    error: str | None = None  # why a score could not be computed


@dataclass
class ChannelLine:
    """The aligned channel, as world samples along its centreline at rim height."""

    points: np.ndarray  # (N, 2) world xy
    rim: float
    groove_width: float
    closed: bool


def score_frames(overhead: Frame, front: Frame | None, channel: str | None = None,
                 estimate: ChannelEstimate | None = None) -> VisionScore:
    """Score one final state from its overhead image (and front image, for insertion).

    `estimate` is the channel as perceived before the trial (the channel is clamped to the
    table, and a gasket seated in a thin channel hides much of its body from perception);
    without it the channel is perceived in the final image itself.
    """
    from bt_gasket.perception import perceive_channel
    from bt_gasket.perception.segmentation import check_image, segment, smooth

    image = check_image(overhead.image)
    if estimate is None:
        estimate = perceive_channel(overhead)
    if channel is not None and estimate.kind != channel:
        return VisionScore(method="overhead+front",
                           error=f"perception saw a {estimate.kind} channel, not {channel}")
    line = channel_line(estimate)
    gasket = segment(smooth(image)).gasket
    covered = covered_samples(gasket, overhead, line)
    alignment = float(covered.mean())
    iou = groove_iou(gasket, overhead, line)
    insertion = None
    extra: dict[str, object] = {}
    if front is not None:
        front_gasket, front_raw = front_masks(front)
        raised, ambiguous = raised_samples(front_gasket, front, line, gasket, overhead,
                                           front_raw)
        judged = covered & ~ambiguous
        extra["ambiguous"] = float(ambiguous[covered].mean()) if covered.any() else 0.0
        if judged.any():
            seated_share = float((judged & ~raised).sum() / judged.sum())
            insertion = alignment * seated_share
        else:
            insertion = 0.0 if not covered.any() else None
    return VisionScore(alignment=alignment, insertion=insertion,
                       alignment_bin=bin_label(alignment), insertion_bin=bin_label(insertion),
                       iou=iou, method="overhead+front" if front is not None else "overhead",
                       **extra)


def channel_line(estimate: ChannelEstimate) -> ChannelLine:
    """Evenly spaced samples along an estimated centreline (wrapping when closed)."""
    closed = bool(estimate.closed)
    samples = resample(estimate.centreline, SAMPLES, closed=closed)
    definition = channel_def(estimate.kind)
    return ChannelLine(samples, float(estimate.rim_height), definition.inner_width, closed)


def covered_samples(gasket: np.ndarray, frame: Frame, line: ChannelLine) -> np.ndarray:
    """Per sample: is the groove there covered by gasket pixels in the overhead image?"""
    cam = frame.camera
    px = cam.world_to_pixel(np.column_stack([line.points, np.full(len(line.points), line.rim)]))
    radius = max(1, round(line.groove_width / 2 / cam.metres_per_pixel))
    disc = np.zeros((2 * radius + 1, 2 * radius + 1), np.uint8)
    cv2.circle(disc, (radius, radius), radius, 1, thickness=-1)
    share = cv2.filter2D(gasket.astype(np.float32), -1, disc.astype(np.float32) / disc.sum(),
                         borderType=cv2.BORDER_CONSTANT)
    return _lookup(share, px) >= COVER_SHARE


def groove_iou(gasket: np.ndarray, frame: Frame, line: ChannelLine) -> float:
    """The authors' score: IoU of the gasket mask with the aligned groove mask."""
    cam = frame.camera
    px = cam.world_to_pixel(np.column_stack([line.points, np.full(len(line.points), line.rim)]))
    groove = np.zeros(gasket.shape, np.uint8)
    width = max(1, round(line.groove_width / cam.metres_per_pixel))
    cv2.polylines(groove, [np.round(px).astype(np.int32)], line.closed, 1, thickness=width)
    g = groove.astype(bool)
    union = (g | gasket).sum()
    return float((g & gasket).sum() / union) if union else 0.0


def front_masks(front: Frame) -> tuple[np.ndarray, np.ndarray]:
    """The front image's gasket mask blurred (as every mask) and unblurred (for thin rims)."""
    from bt_gasket.perception.segmentation import check_image, segment, smooth

    image = check_image(front.image)
    return segment(smooth(image)).gasket, segment(image).gasket


def raised_samples(front_gasket: np.ndarray, front: Frame, line: ChannelLine,
                   overhead_gasket: np.ndarray, overhead: Frame,
                   front_raw: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(raised, ambiguous) per sample, from the front image and the overhead gasket mask.

    `front_raw`, the unblurred front mask, adds the probe at rim + RIM_PROBE. A probe's pixel
    counts only where no seated rope further along the groove could show in it: where the
    channel runs away from the camera, its far part is foreshortened into a few pixel rows
    and a seated rope's top there (rim + 0.3 mm) images above a near probe at rim + 1 mm.
    A sample whose rim probe is hidden so is ambiguous: the camera cannot tell 1 mm there.
    """
    cam = front.camera
    n = len(line.points)
    seated = covered_samples(overhead_gasket, overhead, line)
    votes = np.zeros(n, int)
    for dz in RAISED_HEIGHTS:
        at = np.column_stack([line.points, np.full(n, line.rim + dz)])
        white = _lookup(front_gasket.astype(np.float32), cam.world_to_pixel(at)) > 0.5
        votes += white & ~_seated_behind(at, line, cam, seated)
    raised = votes >= RAISED_VOTES
    hidden = np.zeros(n, bool)
    if front_raw is not None:
        # half a pixel higher still: a rendered or real edge bleeds about that far, and near
        # the camera a seated rope's top (rim + 0.3 mm) then reads at up to rim + 1 mm
        at = np.column_stack([line.points, np.full(n, line.rim + RIM_PROBE)])
        px = cam.world_to_pixel(at)
        up = at + np.array([0.0, 0.0, 0.001])
        per_m = np.abs(cam.world_to_pixel(up)[:, 1] - px[:, 1]) / 0.001
        probe = at + np.column_stack([np.zeros((n, 2)), 0.5 / np.maximum(per_m, 1.0)])
        hidden = _seated_behind(probe, line, cam, seated)
        raised |= (_lookup(front_raw.astype(np.float32), cam.world_to_pixel(probe)) > 0.5) & ~hidden
    ambiguous = _background_gasket(line, cam.cam_to_world[:3, 3], overhead_gasket, overhead)
    return raised, ambiguous | (hidden & ~raised)


def _seated_behind(probe: np.ndarray, line: ChannelLine, cam: CameraModel,
                   seated: np.ndarray) -> np.ndarray:
    """Per probe (N,3): does the camera's ray through it, followed on past it, meet a rope
    seated in the groove before it meets a wall, the groove's floor or the table?

    The seated rope's top is taken at rim + RIM_PROBE (the most a rope counted inserted
    stands), its section a circle as wide as the groove. Below the rim the ray sees into the
    groove only while it stays between the walls: looking along a groove (a channel running
    away from the camera) it can meet the rope metres on; across one, the far wall stops it.
    """
    n, r = len(probe), line.groove_width / 2
    ray = probe - cam.cam_to_world[:3, 3]
    ahead = ray / np.maximum(np.linalg.norm(ray[:, :2], axis=1), 1e-9)[:, None]  # per m in plan
    reach = np.arange(1, int(MARCH_REACH / MARCH_STEP) + 1) * MARCH_STEP
    points = probe[:, None, :] + ahead[:, None, :] * reach[None, :, None]  # [probe, step, xyz]
    u, off = Polyline(line.points, closed=line.closed).nearest_many(points[..., :2].reshape(-1, 2))
    sample = np.rint(u * (n if line.closed else n - 1)).astype(int) % n
    off, sample = off.reshape(points.shape[:2]), sample.reshape(points.shape[:2])
    z = points[..., 2]
    inside = off < r
    surface = line.rim + RIM_PROBE - (r - np.sqrt(np.maximum(r * r - off * off, 0.0)))
    hit = inside & seated[sample] & (z <= surface)
    blocked = ((z < line.rim) & ~inside) | (z < line.rim - 2 * r)
    first_hit = np.where(hit.any(axis=1), hit.argmax(axis=1), len(reach))
    first_block = np.where(blocked.any(axis=1), blocked.argmax(axis=1), len(reach))
    return np.asarray(first_hit < first_block)


def raised_sections(overhead: Frame, front: Frame, estimate: ChannelEstimate,
                    min_length: float = MIN_SECTION) -> list[tuple[float, float]]:
    """The stretches of the channel, as (from_s, to_s) fractions of its centreline, where
    the gasket lies over the groove but stands proud of the rim in the front image.

    What the final check and its re-press use: only the images and the perceived channel.
    Samples the front camera cannot judge (gasket lying behind them) count as not proud.
    Each proud sample stands for half a sample spacing either side, so (to_s - from_s) times
    the channel's length is the stretch's length, the one measure tested against
    `min_length` and reported.
    """
    from bt_gasket.perception.segmentation import check_image, segment, smooth

    line = channel_line(estimate)
    gasket = segment(smooth(check_image(overhead.image))).gasket
    covered = covered_samples(gasket, overhead, line)
    front_gasket, front_raw = front_masks(front)
    raised, ambiguous = raised_samples(front_gasket, front, line, gasket, overhead, front_raw)
    proud = covered & raised & ~ambiguous
    n = len(proud)
    step = 1.0 / (n if line.closed else n - 1)
    length = channel_length(line)
    runs: list[list[int]] = []
    for i in np.flatnonzero(proud):
        if runs and (i - runs[-1][1]) * step * length < min_length:  # a gap of a pixel or two
            runs[-1][1] = int(i)
        else:
            runs.append([int(i), int(i)])
    ends = [(max((a - 0.5) * step, 0.0), min((b + 0.5) * step, 1.0)) for a, b in runs]
    return [(a, b) for a, b in ends if (b - a) * length >= min_length]


def channel_length(line: ChannelLine) -> float:
    """The centreline's length, m (round the loop when closed)."""
    pts = np.vstack([line.points, line.points[:1]]) if line.closed else line.points
    return float(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum())


def _background_gasket(line: ChannelLine, eye: np.ndarray, overhead_gasket: np.ndarray,
                       overhead: Frame) -> np.ndarray:
    """Per sample: would the front camera's ray past the probe meet gasket lying behind it?"""
    top = line.rim + RAISED_HEIGHTS[0]
    probe = np.column_stack([line.points, np.full(len(line.points), top)])
    direction = probe - eye
    # from the probe on, until the ray falls below a lying gasket's top
    t_end = np.where(direction[:, 2] < 0, (ROPE_TOP - top) / direction[:, 2], 0.0)
    ambiguous = np.zeros(len(probe), bool)
    lying = cv2.erode(overhead_gasket.astype(np.uint8), np.ones((3, 3), np.uint8))
    for frac in np.linspace(0.05, 1.0, 16):
        beyond = probe + direction * (np.maximum(t_end, 0.0) * frac)[:, None]
        # the rope's own neighbours in the groove lie below the ray this close to the probe
        far_enough = np.linalg.norm(beyond[:, :2] - probe[:, :2], axis=1) > NEAR_SKIP
        px = overhead.camera.world_to_pixel(np.column_stack([beyond[:, :2],
                                                             np.full(len(beyond), ROPE_TOP)]))
        ambiguous |= far_enough & (_lookup(lying.astype(np.float32), px) > 0.5)
    return ambiguous


def _lookup(image: np.ndarray, px: np.ndarray) -> np.ndarray:
    """Values of a single-channel image at pixel positions (nearest; 0 outside the image)."""
    u = np.round(px[:, 0]).astype(int)
    v = np.round(px[:, 1]).astype(int)
    inside = (u >= 0) & (u < image.shape[1]) & (v >= 0) & (v < image.shape[0])
    out = np.zeros(len(px), np.float32)
    out[inside] = image[v[inside], u[inside]]
    return out
