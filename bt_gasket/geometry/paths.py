"""Polylines: cumulative arc length, arc-length resampling, points at a fraction, nearest points.

Every part of bt-gasket walks centrelines (the channel's, the gasket's, a slide's path) by arc
length; these are the one implementation of that walk. Nearest points are exact: a projection
onto every segment that can be nearest. `Polyline.nearest_many` uses a KD-tree over the
vertices only to skip the segments that cannot be, so its answers are bit-identical to
projecting onto all of them; that matters because pick and place decisions compare these
distances with millimetre margins, and a run must not change with the speed-up.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from scipy.spatial import cKDTree

__all__ = ["Polyline", "covered", "cumulative_length", "resample"]

_EPS = 1e-12  # keeps a zero-length segment's projection finite
_TREE_MIN_SEGMENTS = 48  # below this, projecting onto every segment is as fast as the tree
_NEIGHBOURS = 32  # vertices whose segments are projected onto (the rest are bounded)
_RADIUS_SLACK = 1e-9  # m of margin on that bound, far above rounding error


def cumulative_length(points: np.ndarray) -> np.ndarray:
    """Arc length from the first point to each point of an (N,D) polyline: (N,), starts at 0."""
    seg = np.linalg.norm(np.diff(points, axis=0), axis=1)
    return np.concatenate([[0.0], np.cumsum(seg)])


def resample(points: np.ndarray, n: int | None = None, *, spacing: float | None = None,
             closed: bool = False, length: float | None = None) -> np.ndarray:
    """Points evenly spaced in arc length along an (N,D) polyline.

    Give n (the number of points) or spacing (about that many metres apart: the fewest points
    at most spacing apart, ends kept; a polyline of zero length gives its first point).
    closed: the last point joins the first and the n points cover the loop without repeating
    the start. length: the points run from the start to this arc length instead of the end,
    continuing along the last segment's direction past it (an open polyline only).
    """
    pts = np.asarray(points, dtype=float)
    if closed:
        pts = np.vstack([pts, pts[:1]])
    cum = cumulative_length(pts)
    if spacing is not None:
        if cum[-1] <= 0:
            return pts[:1]
        n = max(2, math.ceil(cum[-1] / spacing) + 1)
    if n is None:
        raise ValueError("resample needs n or spacing")
    end = cum[-1] if length is None else length
    d = np.linspace(0.0, end, n, endpoint=not closed)
    return _at(pts, cum, d)


def at_distances(points: np.ndarray, d: np.ndarray, *, closed: bool = False) -> np.ndarray:
    """The points at arc distances d along an (N,D) polyline: round a closed one they wrap;
    past an open one's end they continue along its last segment's direction."""
    pts = np.asarray(points, dtype=float)
    if closed:
        pts = np.vstack([pts, pts[:1]])
    cum = cumulative_length(pts)
    d = np.asarray(d, dtype=float)
    if closed:
        d = np.mod(d, cum[-1])
    return _at(pts, cum, d)


def _at(pts: np.ndarray, cum: np.ndarray, d: np.ndarray) -> np.ndarray:
    out = np.column_stack([np.interp(d, cum, pts[:, k]) for k in range(pts.shape[1])])
    beyond = d > cum[-1]
    if np.any(beyond):
        t = (pts[-1] - pts[-2]) / np.linalg.norm(pts[-1] - pts[-2])
        out[beyond] = pts[-1] + (d[beyond] - cum[-1])[:, None] * t
    return out


class Polyline:
    """An ordered polyline with arc-length lookups (closed: the start joins the end)."""

    def __init__(self, points: np.ndarray, closed: bool = False) -> None:
        pts = np.asarray(points, dtype=float)
        if closed and len(pts) > 2 and np.linalg.norm(pts[0] - pts[-1]) < 1e-9:
            pts = pts[:-1]
        self.vertices = pts
        self.closed = closed
        self.points = np.vstack([pts, pts[:1]]) if closed else pts
        self.cum = cumulative_length(self.points)
        self._tree: cKDTree | None = None
        self._half_segment = 0.0

    @property
    def length(self) -> float:
        return float(self.cum[-1])

    def point(self, u: float) -> np.ndarray:
        """The point at fraction u of the length (wrapping when closed, clamped when open)."""
        u = u % 1.0 if self.closed and not math.isclose(u, 1.0) else min(max(u, 0.0), 1.0)
        d = u * self.length
        return np.array([np.interp(d, self.cum, self.points[:, 0]),
                         np.interp(d, self.cum, self.points[:, 1])])

    def tangent(self, u: float, span: float = 0.015) -> np.ndarray:
        """Unit tangent at u, from the chord of +-span metres (robust to pixel noise)."""
        du = span / max(self.length, 1e-9)
        a = self.point(u - du if self.closed else max(u - du, 0.0))
        b = self.point(u + du if self.closed else min(u + du, 1.0))
        t = b - a
        return t / (np.linalg.norm(t) + 1e-12)

    def nearest(self, xy: np.ndarray) -> tuple[float, float]:
        """(fraction u of the nearest point, distance to it) for a point xy.

        Ties go to the first segment, as projecting onto all of them in order would.
        """
        return self._project(np.asarray(xy), np.arange(len(self.points) - 1))

    def nearest_many(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """`nearest` of each of (N,2) points at once: (u, distance), each (N,), bit-identical.

        For many points on a long polyline a KD-tree over the vertices picks the segments
        worth projecting onto (one point alone is faster projected onto all of them).
        """
        q = np.asarray(points, dtype=float).reshape(-1, 2)
        n_seg = len(self.points) - 1
        if n_seg < _TREE_MIN_SEGMENTS:
            return self._project_rows(q, np.broadcast_to(np.arange(n_seg), (len(q), n_seg)))
        # The segments at the k nearest vertices. Any other segment has both ends at least
        # d_k away, so it lies at least d_k - half the longest segment away: where the best
        # candidate is nearer than that, it is the nearest of all segments.
        k = min(_NEIGHBOURS, len(self.points))
        d, v = self._kdtree().query(q, k=k)
        candidates = np.sort(np.clip(np.hstack([v - 1, v]), 0, n_seg - 1), axis=1)
        u, dist = self._project_rows(q, candidates)
        if k < len(self.points):
            for r in np.nonzero(dist >= d[:, -1] - self._half_segment - _RADIUS_SLACK)[0]:
                u[r], dist[r] = self._project(q[r], np.arange(n_seg))
        return u, dist

    def distance(self, xy: np.ndarray) -> float:
        return self.nearest(xy)[1]

    def distances(self, points: np.ndarray) -> np.ndarray:
        """Distance from each of (N,2) points to the polyline, (N,)."""
        return self.nearest_many(points)[1]

    def _project(self, q: np.ndarray, segments: np.ndarray) -> tuple[float, float]:
        """The nearest point to q on the given segments (ascending indices): (u, distance)."""
        a = self.points[segments]
        ab = self.points[segments + 1] - a
        t = np.clip(np.einsum("ij,ij->i", q - a, ab) / (np.einsum("ij,ij->i", ab, ab) + _EPS),
                    0.0, 1.0)
        dist = np.linalg.norm(a + ab * t[:, None] - q, axis=1)
        j = int(np.argmin(dist))
        i = int(segments[j])
        u = (self.cum[i] + t[j] * (self.cum[i + 1] - self.cum[i])) / max(self.length, 1e-12)
        return float(u), float(dist[j])

    def _project_rows(self, q: np.ndarray, segments: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """`_project` of each q[r] onto segments[r] (M ascending indices per row)."""
        rows, m = segments.shape
        # flat (rows * m, 2) arrays: the same arithmetic, element for element, as _project
        a = self.points[segments].reshape(-1, 2)
        ab = self.points[segments + 1].reshape(-1, 2) - a
        qq = np.repeat(q, m, axis=0)
        t = np.clip(np.einsum("ij,ij->i", qq - a, ab) / (np.einsum("ij,ij->i", ab, ab) + _EPS),
                    0.0, 1.0)
        dist = np.linalg.norm(a + ab * t[:, None] - qq, axis=1).reshape(rows, m)
        j = np.argmin(dist, axis=1)
        r = np.arange(rows)
        i = segments[r, j]
        t_best = t.reshape(rows, m)[r, j]
        u = (self.cum[i] + t_best * (self.cum[i + 1] - self.cum[i])) / max(self.length, 1e-12)
        return u, dist[r, j]

    def _kdtree(self) -> cKDTree:
        if self._tree is None:
            from scipy.spatial import cKDTree  # on demand: importing geometry stays light

            self._tree = cKDTree(self.points)
            self._half_segment = float(np.max(np.diff(self.cum))) / 2
        return self._tree


def covered(line: Polyline, other: Polyline, u: float, tolerance: float,
            span: float = 0.0) -> bool:
    """Whether `other` runs within tolerance of `line` at fraction u of it.

    With span (m) the points span before and after u must be covered too, so a gasket that
    only crosses the channel there (at an angle, resting on the rims) does not count.
    """
    du = span / max(line.length, 1e-9)
    us = [u] if du == 0 else [u - du, u, u + du]
    if not line.closed:
        us = [min(max(x, 0.0), 1.0) for x in us]
    return all(other.distance(line.point(x)) <= tolerance for x in us)
