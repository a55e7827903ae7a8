"""Where a plan's fractions lie: the perceived channel as a path with sides, and the gasket's.

A plan speaks in arc-length fractions (per side on a closed channel); the skills turn them into
points here. `ChannelPath.of(estimate)` is built once per estimate and shared by every skill
that reads it, so its nearest-point tree is built once too.
"""

from __future__ import annotations

import math
from collections.abc import Iterable

import numpy as np

from bt_gasket.blackboard import ChannelEstimate, GasketEstimate, InsertionPlan, PickPlace, Step
from bt_gasket.geometry.paths import Polyline


class ChannelPath(Polyline):
    """A perceived channel's centreline, with the trapezoid's sides as perimeter spans."""

    def __init__(self, channel: ChannelEstimate) -> None:
        super().__init__(channel.centreline, closed=channel.closed)
        self.estimate = channel
        self._side_u = self._side_bounds(channel)

    @classmethod
    def of(cls, channel: ChannelEstimate) -> ChannelPath:
        """The path of this estimate, built on first use and kept with it."""
        cached = getattr(channel, "_path", None)
        if isinstance(cached, cls) and cached.estimate is channel:
            return cached
        path = cls(channel)
        if isinstance(channel, ChannelEstimate):
            channel._path = path
        return path

    def _side_bounds(self, channel: ChannelEstimate) -> list[tuple[float, float]]:
        if not channel.closed:
            return [(0.0, 1.0)]
        index = getattr(channel, "corner_index", None)
        if index is not None and len(index) >= 3:
            # a corner is a centreline vertex: its fraction is its arc length, the number
            # projecting the corner point onto the centreline would give, bit for bit
            length = max(self.length, 1e-12)
            starts = [float(self.cum[i] / length) for i in index]
        elif channel.corners is not None and len(channel.corners) >= 3:
            starts = [self.nearest(c)[0] for c in channel.corners]
        elif channel.segments:
            starts = [self.nearest(seg[0])[0] for seg in channel.segments]
        else:
            raise ValueError("a closed channel estimate needs corners or segments")
        base = starts[0]
        rel = [(u - base) % 1.0 for u in starts]
        bounds = [(base + rel[i], base + (rel[i + 1] if i + 1 < len(rel) else 1.0))
                  for i in range(len(rel))]
        return bounds

    def side_lengths(self) -> list[float]:
        return [(b - a) * self.length for a, b in self._side_u]

    def u(self, s: float, segment: int | None = None) -> float:
        """Perimeter fraction of fraction s along segment; with no segment, of fraction s of
        the whole channel (a closed one from corner 0, so a slide may span sides)."""
        if segment is None:
            return self._side_u[0][0] + s if self.closed else s
        if not 0 <= segment < len(self._side_u):
            raise ValueError(f"segment {segment} does not exist; the channel has "
                             f"{len(self._side_u)} sides")
        a, b = self._side_u[segment]
        return a + s * (b - a)

    def side_tangent(self, s: float, segment: int | None, span: float = 0.015) -> np.ndarray:
        """Unit tangent at fraction s of side `segment`, from a chord that stays on that side.

        At a corner (s = 0 or 1) the whole-channel tangent is the corner's bisector, half a
        turn off both sides; a plan that lays each side as a straight channel (the paper's)
        lays a side's end along that side, so the stretch of it already laid is not turned.
        """
        if segment is None or not self.closed:
            return self.tangent(self.u(s, segment), span)
        a, b = self._side_u[segment]
        du = span / max(self.length, 1e-9)
        u = self.u(s, segment)
        lo = min(max(u - du, a), max(b - 2 * du, a))  # a chord of 2 span kept on the side
        hi = min(lo + 2 * du, b)
        t = self.point(hi) - self.point(lo)
        return np.asarray(t / (float(np.linalg.norm(t)) + 1e-12), dtype=float)

    def side_path(self, from_s: float, to_s: float, segment: int | None,
                  spacing: float = 0.01) -> np.ndarray:
        """Points from from_s to to_s along segment, about spacing metres apart."""
        ua, ub = self.u(from_s, segment), self.u(to_s, segment)
        n = max(2, int(abs(ub - ua) * self.length / spacing) + 1)
        return np.array([self.point(u) for u in np.linspace(ua, ub, n)])


def gasket_path(gasket: GasketEstimate) -> Polyline:
    return Polyline(gasket.centreline, closed=False)


def gasket_flipped(plan: InsertionPlan, channel: ChannelPath, gasket: Polyline) -> bool:
    """Whether the perceived gasket runs against the plan's s (perception orders it freely).

    The orientation that puts the already placed points nearest their channel points wins;
    before anything discriminates, the one that keeps all planned pairs nearest.
    """
    def cost(flip: bool, steps: Iterable[Step]) -> float:
        total = 0.0
        for st in steps:
            if isinstance(st, PickPlace):
                g = gasket.point(1.0 - st.gasket_s if flip else st.gasket_s)
                total += float(np.linalg.norm(g - channel.point(channel.u(st.channel_s,
                                                                          st.segment))))
        return total

    placed = plan.steps[: plan.cursor]
    a, b = cost(False, placed), cost(True, placed)
    if abs(a - b) > 0.01:
        return b < a
    if plan.gasket_start is not None and not any(isinstance(st, PickPlace) for st in placed):
        start = np.asarray(plan.gasket_start)
        return bool(np.linalg.norm(gasket.point(1.0) - start)
                    < np.linalg.norm(gasket.point(0.0) - start))
    return cost(True, plan.steps) < cost(False, plan.steps)


def gasket_fraction_at(plan: InsertionPlan, channel: ChannelPath, u: float,
                       gasket_length: float) -> float:
    """The gasket fraction the plan lays at channel fraction u (for presses, re-placements).

    Taken from the plan's nearest pick-place pair and moved by the arc length between.
    """
    pairs = [(channel.u(st.channel_s, st.segment), st.gasket_s) for st in plan.steps
             if isinstance(st, PickPlace)]
    if not pairs:
        return min(max(u, 0.0), 1.0)

    def gap(pu: float) -> float:
        d = abs(pu - u)
        return min(d, 1.0 - d) if channel.closed else d

    pu, pg = min(pairs, key=lambda pair: gap(pair[0]))
    delta = u - pu
    if channel.closed and abs(delta) > 0.5:
        delta -= math.copysign(1.0, delta)
    return min(max(pg + delta * channel.length / max(gasket_length, 1e-6), 0.0), 1.0)
