"""The gasket pipeline: white mask, skeleton, spurs pruned, exactly two ends, ordered, to metres.

Every way this can go wrong is a PerceptionError with a reason and a code, never a guess: no
gasket in view, seen in pieces (the gripper or another object hides part of it), running out
of the image, crossing itself or forming a loop, or much shorter than the gasket is.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from scipy.signal import savgol_filter

from bt_gasket.blackboard import ChannelEstimate, GasketEstimate
from bt_gasket.geometry import GasketSpec, Pose2D, channel_def
from bt_gasket.geometry.camera import CameraModel, Frame
from bt_gasket.geometry.paths import resample
from bt_gasket.perception import skeleton as sk
from bt_gasket.perception.channel import pixel_scale
from bt_gasket.perception.colours import frame_colours
from bt_gasket.perception.errors import (
    GasketCrossing,
    GasketEndpoints,
    GasketLoop,
    GasketNotFound,
    GasketOccluded,
    GasketOutOfView,
)
from bt_gasket.perception.landmarks import landmark_places
from bt_gasket.perception.robot_mount import robot_mount_place
from bt_gasket.perception.segmentation import (
    Segmentation,
    SegmentationParams,
    check_image,
    segment,
    smooth,
)
from bt_gasket.perception.templates import fill_prism, template_of

MIN_VISIBLE = 0.85  # share of the gasket's length that must be seen end to end


@dataclass
class GasketDetection:
    """The estimate and the pixels behind it (for overlays)."""

    estimate: GasketEstimate
    path_px: np.ndarray  # (N,2) x, y, ordered, ends extended to the mask edge
    mask: np.ndarray  # bool, the gasket region used
    partial: bool = False  # runs out of the image: an end at the edge is not the rope's end


def gasket_mask(seg: Segmentation, camera: CameraModel, spec: GasketSpec) -> list[np.ndarray]:
    """The white regions big enough to be part of a gasket, largest first (closed 5x5)."""
    mask = cv2.morphologyEx(seg.gasket.astype(np.uint8), cv2.MORPH_CLOSE, np.ones((5, 5),
                                                                                  np.uint8))
    n, labels, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=8)
    mpp = pixel_scale(camera)
    rope_area = spec.length * spec.diameter / mpp**2
    keep = [i for i in range(1, n) if stats[i, cv2.CC_STAT_AREA] >= 0.015 * rope_area]
    keep.sort(key=lambda i: -stats[i, cv2.CC_STAT_AREA])
    return [labels == i for i in keep]


def detect_gasket(frame: Frame, channel: ChannelEstimate | None = None, *,
                  params: SegmentationParams | None = None,
                  spec: GasketSpec | None = None,
                  min_visible: float = MIN_VISIBLE,
                  segmentation: Segmentation | None = None) -> GasketDetection:
    """Find the gasket and order it end to end; raise a PerceptionError saying why not.

    `min_visible` is the share of the gasket's length that must be seen. Below the default
    (0.85) a gasket running out of the image is accepted too, for recovery: its end at the
    image edge is then where it leaves the view, not the rope's end (`partial` says so).
    `segmentation` lets a caller that also looks for the channel classify the pixels once.
    """
    image = check_image(frame.image, frame.camera)
    camera = frame.camera
    spec = spec or gasket_for(channel)
    if segmentation is None:
        params = params or frame_colours(frame, image)
    seg = segmentation or segment(smooth(image, params), "hsv", params)
    parts = gasket_mask(seg, camera, spec)
    if not parts:
        raise GasketNotFound("no gasket in view: no white region as large as a piece of it")
    mpp = pixel_scale(camera)
    diameter_px = spec.diameter / mpp
    if len(parts) > 1 and frame.in_view:
        parts = _off_the_tool(parts, seg, diameter_px)
    if len(parts) > 1:
        blocker = _occluder(parts, seg, frame.in_view)
        raise GasketOccluded(f"the gasket is seen in {len(parts)} pieces: {blocker} hides part "
                             "of it")
    mask = with_shaded_flank(parts[0], seg, diameter_px)
    edges = _edges_touched(mask)
    out_of_view = bool(edges)
    if out_of_view and min_visible >= MIN_VISIBLE:
        raise GasketOutOfView(f"the gasket runs out of the image at its {edges}; it cannot be "
                              "seen end to end")
    rows, cols = np.nonzero(mask)
    y0, x0 = max(int(rows.min()) - 3, 0), max(int(cols.min()) - 3, 0)
    crop = mask[y0:int(rows.max()) + 4, x0:int(cols.max()) + 4]
    skel = sk.skeletonize(crop)
    if sk.count_loops(skel):
        where = np.argwhere(skel)[0] + [y0, x0]
        if channel is not None and channel.closed:
            over = _footprint(channel, camera)[y0:y0 + crop.shape[0], x0:x0 + crop.shape[1]]
            if np.count_nonzero(skel & over) >= 0.9 * np.count_nonzero(skel):
                raise GasketLoop("the gasket lies closed along the closed channel: its ends "
                                 "meet, so they cannot be told apart")
        raise GasketCrossing(f"the gasket crosses itself or its ends touch (a loop near pixel "
                             f"({int(where[1])}, {int(where[0])}))")
    path, branches = sk.main_path(skel, max(6, round(1.5 * diameter_px)))
    if len(path) == 0:
        raise GasketEndpoints("the gasket's skeleton has fewer than two ends")
    if branches:
        where = branches[0][0]
        raise GasketCrossing(
            f"the gasket crosses or touches itself ({len(branches)} extra branch"
            f"{'es' if len(branches) > 1 else ''} beside the path near pixel "
            f"({int(where[1]) + x0}, {int(where[0]) + y0})); it has more than two ends")
    # a cut rope ends flat at its last centreline point, as the twin renders it
    path_px = sk.extend_to_mask(path, crop)[:, ::-1]  # x, y
    path_px = path_px + np.array([x0, y0], dtype=float)
    path_px = _smooth_path(path_px, diameter_px)
    hidden = _hidden_end(path_px, seg, camera, channel, diameter_px)
    if hidden is not None:
        raise GasketOccluded(f"an end of the gasket disappears under an object near pixel "
                             f"({hidden[0]:.0f}, {hidden[1]:.0f}): its true end is hidden")
    world = to_world(path_px, camera, spec, channel)
    length = float(np.linalg.norm(np.diff(world, axis=0), axis=1).sum())
    if length < min_visible * spec.length:
        if out_of_view:
            raise GasketOutOfView(
                f"only {length * 1000:.0f} mm of the {spec.length * 1000:.0f} mm gasket is in "
                f"view (need {min_visible:.0%}): it runs out of the image at its {edges}")
        raise GasketOccluded(
            f"only {length * 1000:.0f} mm of the {spec.length * 1000:.0f} mm gasket is seen end "
            f"to end: part of it is hidden{_by(frame.in_view)} or lifted")
    if length > 1.25 * spec.length:
        raise GasketNotFound(
            f"the white region is {length * 1000:.0f} mm long, more than the "
            f"{spec.length * 1000:.0f} mm gasket: is something else white in view?")
    if _reverse(world, channel):
        world, path_px = world[::-1], path_px[::-1]
    world = resample(world, spacing=0.002)
    return GasketDetection(
        GasketEstimate(centreline=world, endpoints=np.vstack([world[0], world[-1]]),
                       length=length),
        path_px, mask, out_of_view)


def _edges_touched(mask: np.ndarray) -> str:
    """The image edges the gasket's region touches, in words ('' for none): which side the
    rope leaves the view by, for the log and the person reading it."""
    named = (("top", mask[0]), ("bottom", mask[-1]), ("left", mask[:, 0]),
             ("right", mask[:, -1]))
    touched = [name for name, row in named if row.any()]
    if not touched:
        return ""
    return " and ".join(touched) + (" edges" if len(touched) > 1 else " edge")


NARROW = 0.7  # a white region narrower than this share of the rope's width is half shaded


def with_shaded_flank(mask: np.ndarray, seg: Segmentation, diameter_px: float) -> np.ndarray:
    """The rope's region with its shaded flank, when a low side light has left only the lit
    half white.

    Under a low sun from one side the rope's far flank falls to grey; the frame's brightness
    split can put it below the rope's class (a trapezoid scene's white region was 4.5 px wide
    against the rope's 8), and the centreline then runs along the lit half, 3 mm off. The
    mean width of the white region (its area over its skeleton's length) says so; the grey
    pixels within the missing width of it are then the rope's too. A region as wide as the
    rope is returned as it is, so an object beside a fully lit rope is never taken in.
    """
    length = max(int(np.count_nonzero(sk.skeletonize(mask))), 1)
    width = np.count_nonzero(mask) / length
    if width >= NARROW * diameter_px:
        return mask
    reach = max(1, round(diameter_px - width))
    near = cv2.dilate(mask.astype(np.uint8), cv2.getStructuringElement(
        cv2.MORPH_ELLIPSE, (2 * reach + 1, 2 * reach + 1))) > 0
    return mask | (seg.other & near)


def gasket_for(channel: ChannelEstimate | None) -> GasketSpec:
    """The gasket cut for the perceived channel (a definition's `gasket_length`), else the
    paper's 26.5 in: a filleted triangle's perimeter is 18 % shorter, and its whole rope
    would otherwise read as a hidden sixth of the paper's."""
    if channel is None:
        return GasketSpec()
    try:
        length = channel_def(channel.kind).gasket_length
    except ValueError:  # an estimate of a channel no longer registered
        return GasketSpec()
    return GasketSpec(length=length) if length else GasketSpec()


def perceive_gasket(frame: Frame, channel: ChannelEstimate | None = None,
                    **options: object) -> GasketEstimate:
    """The gasket's ordered centreline in world metres (see detect_gasket for the options)."""
    return detect_gasket(frame, channel, **options).estimate  # type: ignore[arg-type]


def _by(in_view: tuple[str, ...]) -> str:
    """' (by the gripper)' when the capturer said an object is in view, else nothing."""
    return f" (by the {' or the '.join(in_view)})" if in_view else ""


def _off_the_tool(parts: list[np.ndarray], seg: Segmentation, diameter_px: float
                  ) -> list[np.ndarray]:
    """The white parts that could be rope, when a tool is in view.

    A light tube or cap of the arm or the gripper is a blob far thicker than the rope (its
    widest inscribed circle over 0.8 rope diameters; a single strand's is half one; two
    strands side by side would fail as touching anyway). The robot is the off-table region
    around such blobs, and a white sliver inside it (a highlight, a seam) goes with it; the
    rope lies on the table or the channel, apart from the robot when the look pose keeps them
    clear. All the parts when nothing is left.
    """
    thick = np.zeros(parts[0].shape, bool)
    for p in parts:
        depth = cv2.distanceTransform(np.pad(p.astype(np.uint8), 1), cv2.DIST_L2, 5)
        if float(depth.max()) > 0.8 * diameter_px:
            thick |= p
    if not thick.any():
        return parts
    _, labels = cv2.connectedComponents((~seg.table | thick).astype(np.uint8), connectivity=8)
    robot = np.isin(labels, np.unique(labels[thick]))
    kept = [p for p in parts if np.count_nonzero(p & robot) < 0.5 * np.count_nonzero(p)]
    return kept or parts


def _occluder(parts: list[np.ndarray], seg: Segmentation, in_view: tuple[str, ...] = ()) -> str:
    """Name what lies between the pieces, for the failure message.

    Only an object the capturer said is in view is named: with no tool in view, a grey
    occluder is "an object", never a guessed gripper.
    """
    near = np.zeros(seg.other.shape, bool)
    for p in parts:
        near |= cv2.dilate(p.astype(np.uint8), np.ones((9, 9), np.uint8)) > 0
    if np.count_nonzero(near & seg.other) > 20:
        return f"the {' or the '.join(in_view)}" if in_view else "an object"
    if np.count_nonzero(near & seg.channel) > 20:
        return "the channel or a dark object"
    return "something"


def _hidden_end(path_px: np.ndarray, seg: Segmentation, camera: CameraModel,
                channel: ChannelEstimate | None, diameter_px: float) -> np.ndarray | None:
    """The end (x, y) whose continuation is covered by something, or None.

    A free rope end has table beyond it (or, with the channel known, the channel body). An
    object that hides the end leaves the visible rope ending against it: grey, coloured, or
    dark where no channel is, so that is called hidden rather than taken for the end.
    """
    suspect = seg.other.copy()
    if channel is not None:
        suspect |= seg.channel & ~_footprint(channel, camera)
    # a landmark disc is flat on the table: a rope end lying against one is not under it
    # (a generated triangle's rope ending beside a disc was refused as hidden)
    marks = landmark_places(camera)
    if marks is not None:
        suspect &= ~marks
    # nor is one lying against the robot's mount: it is solid down to the table (the ends of
    # a rope dragged against the base were refused as hidden from every look)
    suspect &= ~robot_mount_place(camera)
    h, w = suspect.shape
    radius = max(2.0, diameter_px / 2)
    look = max(3, round(diameter_px))
    for end, before in ((path_px[0], path_px[min(look, len(path_px) - 1)]),
                        (path_px[-1], path_px[max(-look - 1, -len(path_px))])):
        d = end - before
        d = d / (np.linalg.norm(d) + 1e-12)
        centre = end + d * (radius + 2.5)
        x0, x1 = int(max(centre[0] - radius, 0)), int(min(centre[0] + radius + 1, w))
        y0, y1 = int(max(centre[1] - radius, 0)), int(min(centre[1] + radius + 1, h))
        if x1 <= x0 or y1 <= y0:
            continue
        yy, xx = np.mgrid[y0:y1, x0:x1]
        disc = (xx - centre[0]) ** 2 + (yy - centre[1]) ** 2 <= radius**2
        if disc.any() and np.count_nonzero(suspect[y0:y1, x0:x1] & disc) >= 0.35 * disc.sum():
            return end
    return None


def _smooth_path(path_px: np.ndarray, diameter_px: float) -> np.ndarray:
    """Take the pixel staircase out of the path (Savitzky-Golay, about one rope width)."""
    window = max(5, round(diameter_px) | 1)
    if len(path_px) <= window:
        return path_px
    return savgol_filter(path_px, window, 2, axis=0, mode="interp")


def to_world(path_px: np.ndarray, camera: CameraModel, spec: GasketSpec,
             channel: ChannelEstimate | None) -> np.ndarray:
    """Pixels to world xy at the rope's centre height: on the table, or on the channel's rim."""
    on_table = camera.pixel_to_table(path_px, camera.table_z + spec.diameter / 2)
    if channel is None:
        return on_table
    over = _footprint(channel, camera)
    cols = np.clip(np.rint(path_px[:, 0]).astype(int), 0, camera.width - 1)
    rows = np.clip(np.rint(path_px[:, 1]).astype(int), 0, camera.height - 1)
    on_rim = camera.pixel_to_table(path_px, camera.table_z + channel.rim_height)
    return np.where(over[rows, cols][:, None], on_rim, on_table)


def _footprint(channel: ChannelEstimate, camera: CameraModel) -> np.ndarray:
    """Boolean image of the channel body's top face as the estimate places it."""
    pose = Pose2D(channel.pose.x, channel.pose.y, channel.pose.yaw)
    top = camera.table_z + channel.rim_height
    mask = np.zeros((camera.height, camera.width), np.uint8)
    fill_prism(mask, template_of(channel.kind).rings(pose), camera, top, 1, bottom=top)
    return mask.astype(bool)


def _reverse(world: np.ndarray, channel: ChannelEstimate | None) -> bool:
    """Whether to flip the gasket so that its end 0 pairs with the channel's start.

    Open channel: the pairing of ends with the smaller total distance. Closed: end 0 nearest
    corner 0. No channel: end 0 has the smaller x (then y), so the order is repeatable.
    """
    g0, g1 = world[0], world[-1]
    if channel is not None and len(channel.centreline):
        c0 = channel.centreline[0]
        if channel.closed or channel.endpoints is None:
            return bool(np.linalg.norm(g1 - c0) < np.linalg.norm(g0 - c0))
        c1 = channel.centreline[-1]
        keep = np.linalg.norm(g0 - c0) + np.linalg.norm(g1 - c1)
        swap = np.linalg.norm(g1 - c0) + np.linalg.norm(g0 - c1)
        return bool(swap < keep)
    return bool((g1[0], g1[1]) < (g0[0], g0[1]))
