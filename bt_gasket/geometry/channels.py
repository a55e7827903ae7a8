"""Channels as data: a centreline plus cross-section dimensions.

The twin builds its walls from a definition, perception renders its template from the same
definition, and planning walks its centreline, so a new channel shape is a new definition and
no new code. Dimensions are the paper's (section "Channels and Gasket") and the authors' own
channel files, converted from inches. `CHANNEL_KINDS` names the three built-in kinds; the
registry (`bt_gasket.geometry.channel_registry`) holds them and the user's channel files, and
`channel_def(name_or_file)` reads it. A definition's corners and tightest bend come from its
geometry (`bends`), so trees and planning branch on properties, not on a kind's name.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from bt_gasket.geometry.frames import Pose2D
from bt_gasket.geometry.paths import cumulative_length

__all__ = [
    "BUILTINS",
    "CHANNEL_KINDS",
    "INCH",
    "ChannelDef",
    "ChannelKind",
    "GasketSpec",
    "Pose2D",
    "channel_def",
    "corner_vertices",
    "curved",
    "straight",
    "trapezoid",
]

INCH = 0.0254
# a channel's name: a built-in kind or the `name:` of a channel file (the registry checks it)
ChannelKind = str
BuiltinKind = Literal["straight", "curved", "trapezoid"]
CHANNEL_KINDS: tuple[BuiltinKind, ...] = ("straight", "curved", "trapezoid")
# A vertex turning more than SHARP_TURN is a sharp corner (arcs are sampled far finer); a run of
# bends tighter than CORNER_RADIUS turning at least CORNER_TURN in all is one rounded corner.
SHARP_TURN = math.radians(10.0)
CORNER_RADIUS = 0.05
CORNER_TURN = math.radians(20.0)


@dataclass(frozen=True)
class ChannelDef:
    """A channel in its own frame, centred on the origin.

    `vertices` is the centreline polyline (densely sampled for arcs); for a closed channel the
    last vertex is not repeated. `corners` index into `vertices` for closed channels; `sides`
    names them in perimeter order.
    """

    kind: ChannelKind
    vertices: np.ndarray  # (N,2) local centreline, metres
    closed: bool
    inner_width: float  # groove width, m
    depth: float  # groove depth below the rim, m
    height: float  # rim height above the table, m
    body_width: float  # outer width of the channel body across the centreline, m
    corner_radius: float = 0.0  # fillet of the groove's inner face at corners, m (0: sharp)
    corners: tuple[int, ...] = ()
    side_names: tuple[str, ...] = ()
    source: str = ""  # the channel file it was read from; "" for a built-in
    gasket_length: float | None = None  # the gasket cut for it, m; None: the paper's 26.5 in
    _cum: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "_cum", cumulative_length(self.polyline()))

    @property
    def floor_z(self) -> float:
        return self.height - self.depth

    @property
    def length(self) -> float:
        return float(self._cum[-1])

    def polyline(self) -> np.ndarray:
        """Vertices, with the first repeated at the end when the channel is closed."""
        v = np.asarray(self.vertices, dtype=float)
        return np.vstack([v, v[:1]]) if self.closed else v

    def point_at(self, s: float | Sequence[float] | np.ndarray,
                 pose: Pose2D | None = None) -> np.ndarray:
        """Point(s) at arc-length fraction s in [0, 1] (wrapping for closed channels)."""
        s_arr = np.atleast_1d(np.asarray(s, dtype=float))
        if self.closed:
            s_arr = np.mod(s_arr, 1.0)
        d = np.clip(s_arr, 0.0, 1.0) * self.length
        pts = self.polyline()
        out = np.column_stack(
            [np.interp(d, self._cum, pts[:, 0]), np.interp(d, self._cum, pts[:, 1])]
        )
        if pose is not None:
            out = pose.apply(out)
        return out[0] if np.ndim(s) == 0 else out

    def tangent_at(self, s: float, pose: Pose2D | None = None) -> np.ndarray:
        """Unit tangent at s, in the world frame when pose is given."""
        eps = 1e-3
        a = self.point_at(max(s - eps, 0.0) if not self.closed else s - eps)
        b = self.point_at(min(s + eps, 1.0) if not self.closed else s + eps)
        t = b - a
        t = t / (np.linalg.norm(t) + 1e-12)
        if pose is not None:
            c, sn = math.cos(pose.yaw), math.sin(pose.yaw)
            t = np.array([c * t[0] - sn * t[1], sn * t[0] + c * t[1]])
        return t

    def sample(self, n: int, pose: Pose2D | None = None) -> np.ndarray:
        """n points evenly spaced in arc length (closed: without the repeated start)."""
        s = np.linspace(0.0, 1.0, n, endpoint=not self.closed)
        return self.point_at(s, pose)

    def corner_fractions(self) -> tuple[float, ...]:
        """Arc-length fractions of the corners (closed channels)."""
        return tuple(float(self._cum[i] / self.length) for i in self.corners)

    def side_bounds(self) -> list[tuple[float, float]]:
        """(start_s, end_s) of each side in perimeter order; the last may wrap to 1.0."""
        f = list(self.corner_fractions())
        if not f:
            return [(0.0, 1.0)]
        return [(f[i], f[i + 1] if i + 1 < len(f) else 1.0 + f[0]) for i in range(len(f))]

    def bends(self) -> tuple[tuple[int, ...], float]:
        """(vertex indices of the corners, tightest bend radius in m) from the geometry alone.

        A sharp vertex is a corner of radius 0; a rounded one is the middle vertex of a run
        of bends tighter than CORNER_RADIUS that turns at least CORNER_TURN. A straight
        channel's tightest bend is inf.
        """
        return corner_vertices(self.vertices, self.closed)

    @property
    def tightest_bend(self) -> float:
        return self.bends()[1]

    @property
    def n_corners(self) -> int:
        """Corners of the shape: the listed ones of a closed channel, else the derived ones."""
        return len(self.corners) if self.closed and self.corners else len(self.bends()[0])

    def outline(self, pose: Pose2D | None = None, width: float | None = None) -> list[np.ndarray]:
        """Polygons (closed rings) of the body footprint, for rendering masks and templates.

        An open channel gives one ring; a closed one gives the outer ring, then the inner.
        """
        w = (self.body_width if width is None else width) / 2.0
        ring = _offset_polyline(self.vertices, w, closed=self.closed)
        if pose is not None:
            ring = [pose.apply(r) for r in ring]
        return ring


def corner_vertices(vertices: np.ndarray, closed: bool) -> tuple[tuple[int, ...], float]:
    """Corner vertex indices and the tightest bend radius of a centreline (see ChannelDef.bends)."""
    v = np.asarray(vertices, dtype=float)
    n = len(v)
    if n < 3:
        return (), math.inf
    idx = range(n) if closed else range(1, n - 1)
    turn = np.zeros(n)
    radius = np.full(n, math.inf)
    for i in idx:
        a, b = v[i] - v[i - 1], v[(i + 1) % n] - v[i]
        la, lb = float(np.linalg.norm(a)), float(np.linalg.norm(b))
        if la < 1e-12 or lb < 1e-12:
            continue
        cross = a[0] * b[1] - a[1] * b[0]
        turn[i] = math.atan2(cross, float(a @ b))
        if abs(turn[i]) > SHARP_TURN:
            radius[i] = 0.0
        elif abs(turn[i]) > 1e-9:
            radius[i] = (la + lb) / 2 / abs(turn[i])
    corners: list[int] = []
    sharp = np.abs(turn) > SHARP_TURN
    rounded = (radius < CORNER_RADIUS) & ~sharp
    order = list(range(n))
    if closed and not rounded.all():  # start outside a run so no run is split at index 0
        start = int(np.argmin(rounded))
        order = order[start:] + order[:start]
    i = 0
    while i < n:
        j = order[i]
        if sharp[j]:
            corners.append(j)
        if not rounded[j]:
            i += 1
            continue
        run = []
        while i < n and rounded[order[i]]:
            run.append(order[i])
            i += 1
        total = float(np.sum(turn[run]))
        if abs(total) >= CORNER_TURN:  # the vertex where half the run's turn is done
            acc = np.cumsum(turn[run]) / total
            corners.append(run[min(int(np.searchsorted(acc, 0.5 - 1e-9)), len(run) - 1)])
    return tuple(sorted(corners)), float(radius.min())


def _offset_polyline(vertices: np.ndarray, half_width: float, closed: bool) -> list[np.ndarray]:
    """Mitred offset of a polyline on both sides."""
    v = np.asarray(vertices, dtype=float)
    n = len(v)
    left, right = [], []
    for i in range(n):
        if closed:
            prev_pt, next_pt = v[i - 1], v[(i + 1) % n]
        else:
            prev_pt = v[i - 1] if i > 0 else v[i] - (v[i + 1] - v[i])
            next_pt = v[i + 1] if i < n - 1 else v[i] + (v[i] - v[i - 1])
        t1 = v[i] - prev_pt
        t2 = next_pt - v[i]
        t1 /= np.linalg.norm(t1) + 1e-12
        t2 /= np.linalg.norm(t2) + 1e-12
        n1 = np.array([-t1[1], t1[0]])
        n2 = np.array([-t2[1], t2[0]])
        bis = n1 + n2
        bis /= np.linalg.norm(bis) + 1e-12
        scale = half_width / max(float(np.dot(bis, n1)), 0.2)
        left.append(v[i] + bis * scale)
        right.append(v[i] - bis * scale)
    if closed:
        rings = sorted([np.array(left), np.array(right)], key=_ring_area, reverse=True)
        return rings  # outer first
    return [np.vstack([np.array(left), np.array(right)[::-1]])]


def _ring_area(ring: np.ndarray) -> float:
    x, y = ring[:, 0], ring[:, 1]
    return abs(float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))) / 2.0


def _centred(points: np.ndarray) -> np.ndarray:
    lo, hi = points.min(axis=0), points.max(axis=0)
    return points - (lo + hi) / 2.0


def straight() -> ChannelDef:
    """26.5 in long, 2.68 in wide body, 0.56 in tall; 0.5 in groove."""
    half = 26.5 * INCH / 2
    return ChannelDef(
        kind="straight",
        vertices=np.array([[-half, 0.0], [half, 0.0]]),
        closed=False,
        inner_width=0.5 * INCH,
        depth=0.5 * INCH,
        height=0.56 * INCH,
        body_width=2.68 * INCH,
    )


def curved(n: int = 91) -> ChannelDef:
    """A 90 degree arc, inner diameter 32.4 in, outer 35.1 in, 0.75 in tall; 0.5 in groove.

    The centreline radius is the mean, 16.875 in, which gives the paper's 26.5 in arc length.
    """
    r_in, r_out = 32.4 * INCH / 2, 35.1 * INCH / 2
    radius = (r_in + r_out) / 2
    theta = np.linspace(math.pi / 4, 3 * math.pi / 4, n)[::-1]
    pts = np.column_stack([radius * np.cos(theta), radius * np.sin(theta)])
    return ChannelDef(
        kind="curved",
        vertices=_centred(pts),
        closed=False,
        inner_width=0.5 * INCH,
        depth=0.5 * INCH,
        height=0.75 * INCH,
        body_width=r_out - r_in,
    )


def trapezoid() -> ChannelDef:
    """Closed isosceles trapezoid: long side 10 in, short 7.5 in, legs 4.5 in, 0.75 in tall.

    Perimeter order from corner 0: long (c0->c1), medium (c1->c2), short (c2->c3),
    medium (c3->c0), counter-clockwise, as the paper's unidirectional order.
    """
    long_s, short_s, leg = 10 * INCH, 7.5 * INCH, 4.5 * INCH
    h = math.sqrt(leg**2 - ((long_s - short_s) / 2) ** 2)
    pts = np.array(
        [[-long_s / 2, 0.0], [long_s / 2, 0.0], [short_s / 2, h], [-short_s / 2, h]]
    )
    return ChannelDef(
        kind="trapezoid",
        vertices=_centred(pts),
        closed=True,
        inner_width=0.5 * INCH,
        depth=0.5 * INCH,
        height=0.75 * INCH,
        body_width=1.35 * INCH,
        corners=(0, 1, 2, 3),
        side_names=("long", "medium", "short", "medium"),
    )


BUILTINS = {"straight": straight, "curved": curved, "trapezoid": trapezoid}


def channel_def(kind: str) -> ChannelDef:
    """The definition of a registered channel name or a channel file (.yaml or .svg).

    A ValueError names the registered channels when there is none of that name.
    """
    from bt_gasket.geometry.channel_registry import get  # the registry builds on this module

    return get(kind)


@dataclass(frozen=True)
class GasketSpec:
    """The paper's gasket: white 0.5 in braided nylon rope cut to the channel length."""

    length: float = 26.5 * INCH
    diameter: float = 0.5 * INCH
    mass: float = 0.065
