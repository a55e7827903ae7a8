"""Waypoint plans for the three insertion strategies, and the geometry their skills walk.

Pure functions, no backend: a plan is an `InsertionPlan` of `PickPlace`, `Press` and `Slide`
steps whose positions are arc-length fractions s in [0, 1]. Open channels (straight, curved)
map gasket fraction s onto channel fraction s. The closed trapezoid is planned side by side as
four straight channels (`segment` is the side, `channel_s` the fraction within it); gasket
fractions follow the perimeter, so the gasket wraps the whole channel.

Orders follow the paper (section "3 Insertion Algorithms") and the authors' code
(shared/reference/seed_code.md); docs/strategies.md lists them and where they differ.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from fractions import Fraction
from typing import Literal

import numpy as np

from bt_gasket.blackboard import (
    ChannelEstimate,
    GasketEstimate,
    InsertionPlan,
    PickPlace,
    Press,
    SlideStep,
    Step,
)

Strategy = Literal["unidirectional", "binary", "binary_plus", "zipper"]
# the paper's three; "zipper" (ours, closed channels, bt_gasket/zipper.py) also needs the gasket
STRATEGIES: tuple[Strategy, ...] = ("unidirectional", "binary", "binary_plus")
OPEN_DEPTH = 1 / 8  # the paper's termination limit for the straight and curved channels
CLOSED_DEPTH = 1 / 4  # ... and for each side of the trapezoid


# --- fraction orders ------------------------------------------------------------------------


def _levels(depth: float) -> int:
    levels = round(math.log2(1 / depth)) if depth > 0 else 0
    if levels < 1 or not math.isclose(2.0**-levels, depth, rel_tol=1e-9):
        raise ValueError(f"depth must be 1/2, 1/4, 1/8, ... (a power of 1/2), got {depth}")
    return levels


def unidirectional_fractions(depth: float = OPEN_DEPTH) -> list[float]:
    """0, depth, 2 depth, ..., 1: from one end of the gasket to the other."""
    n = 2 ** _levels(depth)
    return [i / n for i in range(n + 1)]


def binary_fractions(depth: float = OPEN_DEPTH) -> list[float]:
    """1/2, then 1/4 and 3/4, then the eighths, ... down to depth.

    Within a level the new points come in symmetric pairs from the outside in, as the
    authors' `get_binary_search_idx(8)`: 1/2, 1/4, 3/4, 1/8, 7/8, 3/8, 5/8.
    """
    out: list[float] = []
    for level in range(1, _levels(depth) + 1):
        n = 2**level
        lows = [Fraction(i, n) for i in range(1, n // 2 + 1, 2)]
        for low in lows:
            out.append(float(low))
            if low != Fraction(1, 2):
                out.append(float(1 - low))
    return out


def binary_plus_fractions(depth: float = OPEN_DEPTH) -> list[float]:
    """The middle, then both ends, then the binary points below the middle (1/4, 3/4, ...)."""
    rest = binary_fractions(depth)[1:]
    return [0.5, 0.0, 1.0, *rest]


# --- open channels --------------------------------------------------------------------------


def plan_open(strategy: Strategy, depth: float = OPEN_DEPTH) -> InsertionPlan:
    """The plan for a straight or curved channel.

    unidirectional: pick-place 0..1, reinforcing presses 0..1, one slide end to start.
    binary: pick-place in binary order, presses in the same order, slides middle -> each end.
    binary_plus: middle, both ends, then binary order; presses 0..1; slides middle -> each end.
    """
    uni = unidirectional_fractions(depth)
    if strategy == "unidirectional":
        places, presses = uni, uni
        slides = [(1.0, 0.0)]
    elif strategy == "binary":
        places = binary_fractions(depth)
        presses, slides = places, [(0.5, 1.0), (0.5, 0.0)]
    elif strategy == "binary_plus":
        places, presses = binary_plus_fractions(depth), uni
        slides = [(0.5, 1.0), (0.5, 0.0)]
    else:
        raise ValueError(f"unknown strategy {strategy!r}; expected one of {list(STRATEGIES)}")
    steps: list[Step] = [PickPlace(gasket_s=s, channel_s=s) for s in places]
    steps += [Press(channel_s=s) for s in presses]
    steps += [SlideStep(from_s=a, to_s=b) for a, b in slides]
    return InsertionPlan(strategy=strategy, steps=steps)


# --- the closed trapezoid -------------------------------------------------------------------


@dataclass(frozen=True)
class _Sides:
    """Side lengths in perimeter order, and where each side starts as a perimeter fraction."""

    lengths: tuple[float, ...]

    @property
    def starts(self) -> list[float]:
        total = sum(self.lengths)
        acc, out = 0.0, []
        for length in self.lengths:
            out.append(acc / total)
            acc += length
        return out

    def u(self, side: int, s: float) -> float:
        """Perimeter fraction of fraction s along side (unwrapped: the last side ends at 1)."""
        return self.starts[side] + s * self.lengths[side] / sum(self.lengths)

    def side_order(self) -> list[int]:
        """The longest side, then the others by how far round the perimeter they lie from it.

        For the trapezoid that is the paper's long, medium, medium, short (the "short" side
        of the authors' code is the top, opposite the long side, where the gasket ends meet).
        """
        n = len(self.lengths)
        long_side = max(range(n), key=lambda i: (round(self.lengths[i], 4), -i))
        return sorted(range(n), key=lambda i: (min((i - long_side) % n, (long_side - i) % n),
                                               (i - long_side) % n))


def _gasket_s_centred(sides: _Sides, side: int, s: float, anchor: float) -> float:
    """Gasket fraction at (side, s) when the gasket middle lies at perimeter fraction anchor."""
    g = sides.u(side, s) - anchor + 0.5
    return g - math.floor(g) if not math.isclose(g, 1.0) else 1.0


def plan_closed(
    strategy: Strategy,
    side_lengths: Sequence[float],
    depth: float = CLOSED_DEPTH,
    corner_guard: bool = False,
) -> InsertionPlan:
    """The plan for a closed channel of straight sides (the trapezoid), side by side.

    unidirectional: sides in perimeter order from corner 0 with the gasket's end 0 there;
    per side pick-place from its start to its end (the long side at depth/2 spacing, as the
    authors' 8 points), then presses at those points, then a slide end -> start.
    binary / binary_plus: the gasket middle goes to the middle of the longest side; sides
    longest first, then the medium ones, then the short one (where the two gasket ends meet);
    per side pick-place, presses, slides, as the authors' `trapezoid_channel.py`.
    corner_guard (ours, not the paper's): before moving round a corner press both sides of
    it, shift-place near corners of finished sides, and re-press the middle of each finished
    neighbouring side (the paper's trapezoid failure was unseating them there).
    """
    sides = _Sides(tuple(float(x) for x in side_lengths))
    n_sides = len(sides.lengths)
    if n_sides < 3:
        raise ValueError(f"a closed channel needs at least 3 sides, got {n_sides}")
    levels = _levels(depth)
    order = sides.side_order()
    long_side = order[0]
    steps: list[Step] = []
    done: list[int] = []
    if strategy == "unidirectional":
        order = list(range(long_side, n_sides)) + list(range(long_side))
    elif strategy not in ("binary", "binary_plus"):
        raise ValueError(f"unknown strategy {strategy!r}; expected one of {list(STRATEGIES)}")
    anchor = sides.u(long_side, 0.5)
    short_side = order[-1]
    for side in order:
        places, presses, slides = _side_steps(strategy, side, long_side, short_side, levels,
                                              first=not done)
        for s, end in places:
            if strategy == "unidirectional":
                g = sides.u(side, s) - sides.u(long_side, 0.0)
                g = g + 1.0 if g < 0 else g
            elif end is not None:
                g = float(end)
            else:
                g = _gasket_s_centred(sides, side, s, anchor)
            shift = corner_guard and _near_finished_corner(sides, side, s, done)
            steps.append(PickPlace(gasket_s=round(g, 6), channel_s=s, segment=side, shift=shift))
        if corner_guard:
            steps += _corner_presses(sides, side, done)
        steps += [Press(channel_s=s, segment=side) for s in presses]
        steps += [SlideStep(from_s=a, to_s=b, segment=side) for a, b in slides]
        done.append(side)
    return InsertionPlan(strategy=strategy, steps=steps)


def _side_steps(
    strategy: Strategy, side: int, long_side: int, short_side: int, levels: int, first: bool
) -> tuple[list[tuple[float, int | None]], list[float], list[tuple[float, float]]]:
    """(placements as (s, gasket end or None), presses, slides) for one side."""
    if strategy == "unidirectional":
        n = 2 ** (levels + 1) if side == long_side else 2**levels
        start = 0 if first else 1
        pts = [i / n for i in range(start, n + 1)]
        return [(s, None) for s in pts], pts, [(1.0, 0.0)]
    depth = 2.0**-levels
    if strategy == "binary":
        pts = binary_fractions(depth)
        if side == short_side:
            # the two gasket ends meet at the middle of the short side
            return [(0.5, 1), (0.5, 0)] + [(s, None) for s in pts[1:]], pts, [(0.5, 1.0),
                                                                             (0.5, 0.0)]
        return [(s, None) for s in pts], pts, [(0.5, 1.0), (0.5, 0.0)]
    # binary_plus, after the authors' hybrid trapezoid
    if side == long_side:
        pts = [0.5, *binary_fractions(depth)[1:], 0.0, 1.0]
        return [(s, None) for s in pts], sorted(pts), [(0.5, 1.0), (0.5, 0.0)]
    if side == short_side:
        quarter = binary_fractions(depth)[1:]
        places = [(s, None) for s in quarter] + [(0.5, 1), (0.5, 0)]
        return places, sorted([*quarter, 0.5]), [(0.5, 0.0), (0.5, 1.0)]
    # a medium side: its middle, then its corner that is not placed yet (the far one)
    far = 1.0 if side == (long_side + 1) % 4 else 0.0
    pts = [0.5, far]
    slide = (0.0, 1.0) if far == 1.0 else (1.0, 0.0)
    return [(s, None) for s in pts], sorted(pts), [slide]


CORNER_ZONE = 0.08  # m: a placement this close to a finished corner is shift-placed
CORNER_PRESS = 0.02  # m: corner presses land this far from the corner on each side


def _neighbours(side: int, n_sides: int) -> tuple[int, int]:
    """(the side that ends at this side's s=0 corner, the side that starts at its s=1)."""
    return (side - 1) % n_sides, (side + 1) % n_sides


def _near_finished_corner(sides: _Sides, side: int, s: float, done: Iterable[int]) -> bool:
    before, after = _neighbours(side, len(sides.lengths))
    done = set(done)
    length = sides.lengths[side]
    return (s * length <= CORNER_ZONE and before in done) or (
        (1 - s) * length <= CORNER_ZONE and after in done)


def _corner_presses(sides: _Sides, side: int, done: Sequence[int]) -> list[Step]:
    """Both sides of each corner this side shares with a finished side, then their middles."""
    before, after = _neighbours(side, len(sides.lengths))

    def near(of: int, end: float) -> float:
        frac = CORNER_PRESS / sides.lengths[of]
        return round(1.0 - frac if end == 1.0 else frac, 4)

    steps: list[Step] = []
    if before in done:
        steps += [Press(channel_s=near(before, 1.0), segment=before),
                  Press(channel_s=near(side, 0.0), segment=side)]
    if after in done and after != before:
        steps += [Press(channel_s=near(side, 1.0), segment=side),
                  Press(channel_s=near(after, 0.0), segment=after)]
    steps += [Press(channel_s=0.5, segment=n) for n in dict.fromkeys((before, after)) if n in done]
    return steps


# --- the entry point ------------------------------------------------------------------------


def make_plan(
    strategy: Strategy,
    channel: ChannelEstimate,
    depth: float | None = None,
    corner_guard: bool = False,
    gasket: GasketEstimate | None = None,
    step: float | None = None,
) -> InsertionPlan:
    """The plan for this strategy on the channel perception sees (and, for the zipper, the
    gasket: it chooses which gasket point to lay first)."""
    if strategy == "zipper":
        from bt_gasket.zipper import STEP, plan_zipper

        if gasket is None:
            raise ValueError("the zipper plans from the perceived gasket: run perceive first")
        return plan_zipper(ChannelPath.of(channel), gasket_path(gasket),
                           step=STEP if step is None else step)
    if not channel.closed:
        return plan_open(strategy, OPEN_DEPTH if depth is None else depth)
    path = ChannelPath.of(channel)
    return plan_closed(strategy, path.side_lengths(), CLOSED_DEPTH if depth is None else depth,
                       corner_guard=corner_guard)


def replan(
    plan: InsertionPlan, misplaced: Iterable[int], drop_current: bool = False,
    defer_current: bool = False,
) -> InsertionPlan:
    """The plan with the done placements at indices misplaced queued again before the rest.

    Global recovery calls this after re-perceiving: every earlier PickPlace whose point is
    no longer in the channel is placed (and pressed) again before the plan goes on. The failed
    current step is kept, dropped (drop_current), or, when it is a pick-place, deferred after
    the remaining pick-places of its side (defer_current): by then its neighbours have pulled
    the gasket closer. Finished steps stay in the plan (before the cursor), so a later re-plan
    still knows what was placed.
    """
    redo: list[Step] = []
    for i in sorted(set(misplaced)):
        step = plan.steps[i]
        if not isinstance(step, PickPlace) or i >= plan.cursor:
            raise ValueError(f"step {i} is not a finished pick-place of this plan")
        redo += [step.model_copy(), Press(channel_s=step.channel_s, segment=step.segment)]
    done = plan.steps[: plan.cursor]
    current = plan.current
    skip = current is not None and (drop_current or defer_current)
    rest = list(plan.steps[plan.cursor + (1 if skip else 0):])
    if defer_current and isinstance(current, PickPlace):
        later = [i for i, st in enumerate(rest)
                 if isinstance(st, PickPlace) and st.segment == current.segment]
        at = later[-1] + 1 if later else 0
        rest.insert(at, current.model_copy())
    # the sections' indices no longer hold once steps are inserted: one section from here
    return InsertionPlan(strategy=plan.strategy, steps=[*done, *redo, *rest],
                         cursor=plan.cursor, gasket_start=plan.gasket_start)


# --- geometry: where a fraction lies, and what the tool does there --------------------------


class Polyline:
    """An ordered polyline with arc-length lookups (closed: the start joins the end)."""

    def __init__(self, points: np.ndarray, closed: bool = False) -> None:
        pts = np.asarray(points, dtype=float)
        if closed and len(pts) > 2 and np.linalg.norm(pts[0] - pts[-1]) < 1e-9:
            pts = pts[:-1]
        self.vertices = pts
        self.closed = closed
        self.points = np.vstack([pts, pts[:1]]) if closed else pts
        seg = np.linalg.norm(np.diff(self.points, axis=0), axis=1)
        self.cum = np.concatenate([[0.0], np.cumsum(seg)])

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
        """(fraction u of the nearest point, distance to it) for a point xy."""
        a, b = self.points[:-1], self.points[1:]
        ab = b - a
        t = np.clip(np.einsum("ij,ij->i", np.asarray(xy) - a, ab)
                    / (np.einsum("ij,ij->i", ab, ab) + 1e-12), 0.0, 1.0)
        proj = a + ab * t[:, None]
        dist = np.linalg.norm(proj - np.asarray(xy), axis=1)
        i = int(np.argmin(dist))
        u = (self.cum[i] + t[i] * (self.cum[i + 1] - self.cum[i])) / max(self.length, 1e-12)
        return float(u), float(dist[i])

    def distance(self, xy: np.ndarray) -> float:
        return self.nearest(xy)[1]


class ChannelPath(Polyline):
    """A perceived channel's centreline, with the trapezoid's sides as perimeter spans."""

    def __init__(self, channel: ChannelEstimate) -> None:
        super().__init__(channel.centreline, closed=channel.closed)
        self.estimate = channel
        self._side_u = self._side_bounds(channel)

    @classmethod
    def of(cls, channel: ChannelEstimate) -> ChannelPath:
        return cls(channel)

    def _side_bounds(self, channel: ChannelEstimate) -> list[tuple[float, float]]:
        if not channel.closed:
            return [(0.0, 1.0)]
        if channel.corners is not None and len(channel.corners) >= 3:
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

    def side_path(self, from_s: float, to_s: float, segment: int | None,
                  spacing: float = 0.01) -> np.ndarray:
        """Points from from_s to to_s along segment, about spacing metres apart."""
        ua, ub = self.u(from_s, segment), self.u(to_s, segment)
        n = max(2, int(abs(ub - ua) * self.length / spacing) + 1)
        return np.array([self.point(u) for u in np.linspace(ua, ub, n)])


def gasket_path(gasket: GasketEstimate) -> Polyline:
    return Polyline(gasket.centreline, closed=False)


def wrap_angle(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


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


def covered(channel: ChannelPath, gasket: Polyline, u: float, tolerance: float,
            span: float = 0.0) -> bool:
    """Whether the gasket's centreline runs within tolerance of the channel at u.

    With span (m) the points span before and after u must be covered too, so a gasket that
    only crosses the channel there (at an angle, resting on the rims) does not count.
    """
    du = span / max(channel.length, 1e-9)
    us = [u] if du == 0 else [u - du, u, u + du]
    if not channel.closed:
        us = [min(max(x, 0.0), 1.0) for x in us]
    return all(gasket.distance(channel.point(x)) <= tolerance for x in us)


def misplaced_placements(plan: InsertionPlan, channel: ChannelPath, gasket: Polyline,
                         tolerance: float, span: float = 0.0) -> list[int]:
    """Indices of finished pick-places whose channel point the gasket no longer covers.

    A point placed twice counts once (its latest placement).
    """
    latest: dict[tuple[int | None, float], int] = {}
    for i, step in enumerate(plan.steps[: plan.cursor]):
        if isinstance(step, PickPlace):
            latest[(step.segment, round(step.channel_s, 6))] = i
    return sorted(i for (seg, s), i in latest.items()
                  if not covered(channel, gasket, channel.u(s, seg), tolerance, span))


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
