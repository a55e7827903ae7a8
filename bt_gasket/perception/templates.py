"""Channel templates rendered from the registered channel definitions (the twin's CAD).

A template knows its definition's footprint box (for classification by aspect ratio) and
renders the silhouette the overhead camera sees of the channel body at any pose: the union of
the body's horizontal slices from the table to the rim, so perspective parallax is modelled.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from functools import cache

import cv2
import numpy as np

from bt_gasket.geometry import CHANNEL_KINDS, ChannelDef, Pose2D, channel_def, channel_registry
from bt_gasket.geometry.camera import CameraModel
from bt_gasket.geometry.frames import wrap_angle

SHIFT = 4  # fixed-point bits for sub-pixel polygon drawing


def to_fixed(pixels: np.ndarray) -> np.ndarray:
    """Pixel coordinates as OpenCV's fixed-point polygon vertices (shift=SHIFT)."""
    return np.round(np.asarray(pixels) * (1 << SHIFT)).astype(np.int32)


class _Projector:
    """world_to_pixel of one CameraModel with its matrices inverted once, not per call."""

    def __init__(self, camera: CameraModel) -> None:
        self.camera = camera
        self.key = _camera_key(camera)
        if camera.homography is None:
            world_to_cam = np.linalg.inv(camera.cam_to_world)
            self.P = camera.K @ world_to_cam[:3, :]
        else:
            self.H_inv = np.linalg.inv(camera.homography)

    def __call__(self, points: np.ndarray) -> np.ndarray:
        pts = np.asarray(points, dtype=float)
        if self.camera.homography is not None:
            hom = self.H_inv @ np.column_stack([pts[:, :2], np.ones(len(pts))]).T
        else:
            hom = self.P[:, :3] @ pts.T + self.P[:, 3:4]
        return (hom[:2] / hom[2]).T


def _camera_key(camera: CameraModel) -> bytes:
    h = b"" if camera.homography is None else np.asarray(camera.homography).tobytes()
    return np.asarray(camera.K).tobytes() + np.asarray(camera.cam_to_world).tobytes() + h


_PROJECTORS: dict[int, _Projector] = {}


def projector(camera: CameraModel) -> _Projector:
    """A cached fast world_to_pixel for (N,3) world points of this camera."""
    cached = _PROJECTORS.get(id(camera))
    if cached is None or cached.camera is not camera or cached.key != _camera_key(camera):
        if len(_PROJECTORS) > 16:
            _PROJECTORS.clear()
        cached = _PROJECTORS[id(camera)] = _Projector(camera)
    return cached


def fill_prism(image: np.ndarray, rings: list[np.ndarray], camera: CameraModel, top: float,
               color: tuple[int, ...] | int, offset: tuple[float, float] = (0.0, 0.0),
               bottom: float = 0.0, antialias: bool = False) -> None:
    """Fill the silhouette of world rings (N,2) extruded from z=bottom to z=top.

    The silhouette of a prism is the union of its horizontal slices; slices less than a pixel
    apart leave no gap. A closed channel's inner ring stays a hole (even-odd fill).
    """
    n = 1
    project = projector(camera)
    if top > bottom:
        pts = np.vstack(rings)
        low = project(np.column_stack([pts, np.full(len(pts), bottom)]))
        high = project(np.column_stack([pts, np.full(len(pts), top)]))
        n = max(2, math.ceil(float(np.linalg.norm(high - low, axis=1).max()) / 0.7) + 1)
    line = cv2.LINE_AA if antialias else cv2.LINE_8
    shift = np.asarray(offset, dtype=float)
    for z in np.linspace(top, bottom, n):
        polys = [
            to_fixed(project(np.column_stack([r, np.full(len(r), z)])) - shift)
            for r in rings
        ]
        cv2.fillPoly(image, polys, color, lineType=line, shift=SHIFT)


@dataclass(frozen=True)
class Template:
    """A channel definition with the footprint box perception classifies and aligns by."""

    channel: ChannelDef
    length: float  # long side of the footprint's minimum-area box, m
    width: float  # short side, m
    axis: float  # direction of the long side in the channel frame, rad
    centre: tuple[float, float]  # box centre in the channel frame, m
    half_turn_symmetric: bool  # the same shape after a half turn about `centre` (straight)
    local_rings: tuple[np.ndarray, ...]  # the footprint outline in the channel frame
    top_area: float  # footprint area, m^2
    # nearly so, about its box centre (an S-bend with ends a few mm apart in length): both
    # half turns must be fitted, since the first fits well enough to be taken otherwise
    half_turn_near: bool = False

    @property
    def kind(self) -> str:
        return self.channel.kind

    @property
    def aspect(self) -> float:
        return self.length / self.width

    def rings(self, pose: Pose2D) -> list[np.ndarray]:
        """The footprint outline rings in the world at pose."""
        return [pose.apply(r) for r in self.local_rings]

    def half_turned(self, pose: Pose2D) -> Pose2D:
        """The pose turned half round about the footprint box's centre (the point about which
        a nearly half-turn symmetric shape nearly maps onto itself)."""
        centre = pose.apply(np.array([self.centre]))[0]
        return Pose2D(float(2 * centre[0] - pose.x), float(2 * centre[1] - pose.y),
                      wrap_angle(pose.yaw + math.pi))

    def render(self, pose: Pose2D, camera: CameraModel, shape: tuple[int, int],
               offset: tuple[float, float] = (0.0, 0.0), antialias: bool = False,
               prism: bool = True) -> np.ndarray:
        """uint8 mask (0/255) of the body silhouette (prism) or of its top face only."""
        mask = np.zeros(shape, np.uint8)
        top = camera.table_z + self.channel.height  # heights count from the table plane
        bottom = camera.table_z if prism else top
        fill_prism(mask, self.rings(pose), camera, top, 255, offset, bottom=bottom,
                   antialias=antialias)
        return mask


NEAR_HALF_TURN_M = 0.02  # a half turn about the box centre moves no centreline point further
SYMMETRIC_M = 1e-3  # nor this far: the same shape (a half turn maps it onto itself)


def make_template(channel: ChannelDef) -> Template:
    """Measure a definition's footprint box and symmetry."""
    rings = tuple(channel.outline())
    outer = rings[0].astype(np.float32)
    (cx, cy), (w, h), angle = cv2.minAreaRect(outer)
    axis = math.radians(angle) if w >= h else math.radians(angle + 90.0)
    # a half turn about the footprint box's centre: a shape that maps onto itself (a straight
    # bar, a rounded rectangle) is the same channel either way round; one that nearly does
    # (an S-bend with ends a few mm apart) must be told apart by its small differences
    centreline = channel.polyline()
    about_centre = 2 * np.array([cx, cy]) - centreline
    near = np.min(np.linalg.norm(about_centre[:, None, :] - _densify(centreline)[None], axis=2),
                  axis=1)
    return Template(
        channel=channel,
        length=float(max(w, h)),
        width=float(min(w, h)),
        axis=axis,
        centre=(float(cx), float(cy)),
        half_turn_symmetric=bool(near.max() < SYMMETRIC_M),
        half_turn_near=bool(SYMMETRIC_M <= near.max() < NEAR_HALF_TURN_M),
        local_rings=rings,
        top_area=float(abs(cv2.contourArea(outer))
                       - sum(abs(cv2.contourArea(r.astype(np.float32))) for r in rings[1:])),
    )


def _densify(points: np.ndarray, step: float = 5e-4) -> np.ndarray:
    out = [points[:1]]
    for a, b in itertools.pairwise(points):
        n = max(1, math.ceil(float(np.linalg.norm(b - a)) / step))
        t = np.linspace(0.0, 1.0, n + 1)[1:, None]
        out.append(a + (b - a) * t)
    return np.vstack(out)


@cache
def builtin_templates() -> tuple[Template, ...]:
    """Templates of every channel kind the project defines."""
    return tuple(make_template(channel_def(kind)) for kind in CHANNEL_KINDS)


def builtin_template(kind: str) -> Template:
    """The template of one built-in kind (any registered one: see template_of)."""
    return template_of(kind)


_REGISTERED: dict[str, Template] = {}


def template_of(kind: str) -> Template:
    """The template of a registered channel (built once per definition)."""
    definition = channel_def(kind)
    cached = _REGISTERED.get(kind)
    if cached is None or cached.channel is not definition:
        if kind in CHANNEL_KINDS:
            cached = next(t for t in builtin_templates() if t.kind == kind)
        else:
            cached = make_template(definition)
        _REGISTERED[kind] = cached
    return cached


def registered_templates() -> tuple[Template, ...]:
    """The templates of every registered channel, the set perception classifies among."""
    return tuple(template_of(name) for name in channel_registry.names())
