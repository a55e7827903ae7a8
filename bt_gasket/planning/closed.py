"""Plans for a closed channel of any number of sides (the trapezoid, any polygon), side by side.

Each side is planned as a straight channel (`segment` is the side, `channel_s` the fraction
within it); gasket fractions follow the perimeter, so the gasket wraps the whole channel.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np

from bt_gasket.blackboard import InsertionPlan, PickPlace, Press, SlideStep, Step
from bt_gasket.geometry.channels import channel_def
from bt_gasket.geometry.paths import Polyline
from bt_gasket.planning.channel_path import ChannelPath
from bt_gasket.planning.orders import CLOSED_DEPTH, STRATEGIES, Strategy, binary_fractions, levels
from bt_gasket.planning.zipper import KEEP_OFF, STEP, TURN_PER_METRE, longest_side_middle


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
    """The plan for a closed channel of 3 or more sides (the trapezoid, any polygon), side by side.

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
    n_levels = levels(depth)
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
        places, presses, slides = _side_steps(strategy, side, long_side, short_side, n_levels,
                                              first=not done,
                                              start_placed=(side - 1) % n_sides in done)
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
    strategy: Strategy, side: int, long_side: int, short_side: int, levels: int, first: bool,
    start_placed: bool = False,
) -> tuple[list[tuple[float, int | None]], list[float], list[tuple[float, float]]]:
    """(placements as (s, gasket end or None), presses, slides) for one side.

    `start_placed`: the side ending at this side's s=0 corner is done, so that corner is
    already placed (binary_plus then places the far one, s=1; else s=0).
    """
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
        places: list[tuple[float, int | None]] = [(s, None) for s in quarter]
        places += [(0.5, 1), (0.5, 0)]
        return places, sorted([*quarter, 0.5]), [(0.5, 0.0), (0.5, 1.0)]
    # a medium side: its middle, then its corner that is not placed yet (the far one)
    far = 1.0 if start_placed else 0.0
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


FLANK = 0.02  # m: flank presses land this far either side of a corner (the corner study)
SEAM_CLEAR = 0.04  # m: the gasket's ends meet at least this far from a corner


def seam_window(side_lengths: Sequence[float], gasket_length: float,
                clear: float = SEAM_CLEAR) -> tuple[float, float]:
    """The gasket fractions that, laid on the middle of the longest side, put the gasket's
    ends on the side opposite (the last of `_Sides.side_order`), clear of its corners."""
    sides = _Sides(tuple(float(x) for x in side_lengths))
    order = sides.side_order()
    total = sum(sides.lengths)
    forward = ((sides.starts[order[-1]] - sides.u(order[0], 0.5)) % 1.0) * total
    lo, hi = forward + clear, forward + sides.lengths[order[-1]] - clear
    g_len = max(gasket_length, 1e-6)
    return max(1.0 - hi / g_len, 0.05), min(1.0 - lo / g_len, 0.95)


def plan_corners(side_lengths: Sequence[float], gasket_length: float | None = None,
                 anchor_g: float | None = None, step: float = STEP, flank: float = FLANK,
                 end_margin: float = 0.03,
                 gasket_start: tuple[float, float] | None = None) -> InsertionPlan:
    """The corner-aware plan (ours): zip outward from the longest side's middle, and seat
    both flanks of every corner before the corner itself.

    Gasket fraction `anchor_g` (in the plan's orientation; unset: the one that puts the ends
    at the middle of the opposite side) is laid first on the middle of the longest side. Two
    arms then walk outward to the gasket's ends, which meet on the opposite side, the shorter
    arm first. Along a side a point is laid every `step` metres, slid in from the seated part
    and pressed (as the anchored zipper). A slide never passes a corner, nor does the tool
    turn at one: each arm stops `flank` metres before a corner, lays the next side's flank
    `flank` metres past it (placed and pressed), presses the first flank again, then lays the
    corner itself with the tool over it and presses before the tool lifts (a PickPlace at
    s = 0 of the side that starts there: a tree runs it with `place_press`), and goes on
    from the flank past it. Corners come from the sides, so any closed polygon works.
    """
    sides = _Sides(tuple(float(x) for x in side_lengths))
    n_sides = len(sides.lengths)
    if n_sides < 3:
        raise ValueError(f"a closed channel needs at least 3 sides, got {n_sides}")
    if flank <= 0 or step <= 2 * flank:
        raise ValueError(f"need 0 < flank ({flank} m) and step ({step} m) > 2 flank")
    total = sum(sides.lengths)
    g_len = total if gasket_length is None else float(gasket_length)
    order = sides.side_order()
    p_anchor = sides.u(order[0], 0.5)
    if anchor_g is None:  # the ends at the middle of the opposite side
        seam = ((sides.u(order[-1], 0.5) - p_anchor) % 1.0) * total
        anchor_g = 1.0 - seam / g_len
    g_a = float(anchor_g)

    def where(x: float) -> tuple[int, float]:
        p = (p_anchor + x / total) % 1.0
        starts = sides.starts
        side = max(i for i in range(n_sides) if starts[i] <= p + 1e-12)
        return side, min(max((p - starts[side]) * total / sides.lengths[side], 0.0), 1.0)

    def place(x: float, seat: bool = True) -> PickPlace:
        side, s = where(x)
        return PickPlace(gasket_s=round(min(max(g_a + x / g_len, 0.0), 1.0), 6),
                         channel_s=round(s, 6), segment=side, seat=seat)

    def press(x: float) -> Press:
        side, s = where(x)
        return Press(channel_s=round(s, 6), segment=side)

    def slide(x0: float, x1: float) -> SlideStep:
        side, _ = where(x0 if abs(x1 - x0) < 1e-9 else x0 + 0.5 * (x1 - x0))
        return SlideStep(from_s=round(where(x0)[1], 6), to_s=round(where(x1)[1], 6),
                         segment=side)

    # corner k (where side k starts), as arc metres ahead of the anchor
    ahead = [((sides.starts[k] - p_anchor) % 1.0) * total for k in range(n_sides)]
    margin = min(end_margin / max(g_len, 1e-6), 0.2)
    ends = sorted([(1.0 - margin - g_a) * g_len, -(g_a - margin) * g_len], key=abs)
    steps: list[Step] = [place(0.0)]
    sections = [0]
    for end_x in ends:
        sections.append(len(steps))
        d = 1.0 if end_x > 0 else -1.0
        corner_x = [a if d > 0 else a - total for a in ahead]  # corner k, along this arm
        corners = sorted((c for c in corner_x if 0 < d * c < d * end_x - flank), key=abs)
        x = 0.0
        for stop in [*corners, None]:
            target = end_x if stop is None else stop - d * flank
            while d * (target - x) > 1e-6:
                nxt = x + d * step
                if d * (nxt - target) > 0 or d * (target - nxt) < flank:
                    nxt = target  # no stub of a stretch before the flank or the end
                steps += [place(nxt, seat=False), slide(x, nxt)]
                if not (stop is not None and abs(nxt - target) < 1e-9):
                    steps.append(press(nxt))  # a flank is pressed once its corner's other is laid
                x = nxt
            if stop is None:
                seam = end_x + d * margin * g_len
                steps.append(slide(x, seam))  # the gasket's last centimetres, up to its end
                break
            k = corner_x.index(stop)
            past = stop + d * flank
            steps += [place(past), press(x),
                      PickPlace(gasket_s=round(min(max(g_a + stop / g_len, 0.0), 1.0), 6),
                                channel_s=0.0, segment=k)]
            x = past
    return InsertionPlan(strategy="corners", steps=steps, sections=sections,
                         gasket_start=gasket_start)


def corner_anchor(channel: ChannelPath, gasket: Polyline,
                  samples: int = 161) -> tuple[float, tuple[float, float]]:
    """(the gasket fraction to lay first, in the plan's orientation; where that orientation's
    fraction 0 end lies): the anchored zipper's least turn and carry onto the longest side's
    middle, among the points that put the ends on the opposite side (`seam_window`).

    The paper's choice (the gasket's middle, whatever its heading) springs off the mouth on
    the twin; a point that barely turns holds. No admissible point: the window's middle.
    """
    lengths = channel.side_lengths()
    lo, hi = seam_window(lengths, gasket.length)
    u = longest_side_middle(channel)
    tc, pc = channel.tangent(u), channel.point(u)
    spec = channel_def(channel.estimate.kind)
    best: tuple[float, float, bool] | None = None
    for g in np.linspace(0.05, 0.95, samples):
        xy = gasket.point(float(g))
        lateral = channel.distance(xy)
        if spec.inner_width / 2 < lateral < spec.body_width / 2 + KEEP_OFF:
            continue  # on the walls or against them: the jaws would land on the body
        dot = float(np.dot(gasket.tangent(float(g)), tc))
        plan_g = 1.0 - float(g) if dot < 0 else float(g)
        if not lo <= plan_g <= hi:
            continue
        cost = (math.degrees(math.acos(min(1.0, abs(dot))))
                + TURN_PER_METRE * float(np.linalg.norm(xy - pc)))
        if best is None or cost < best[0]:
            best = (cost, plan_g, dot < 0)
    plan_g, reversed_ = (best[1], best[2]) if best is not None else ((lo + hi) / 2, False)
    start = gasket.point(1.0 if reversed_ else 0.0)
    return plan_g, (float(start[0]), float(start[1]))


def is_corner_step(step: object) -> bool:
    """Whether a plan step lies on a corner of a closed channel (s = 0 or 1 of a side)."""
    s = getattr(step, "channel_s", None)
    return getattr(step, "segment", None) is not None and s in (0.0, 1.0)


@dataclass(frozen=True)
class CornerPart:
    """One of the three points that make a corner seated: a flank, or the corner itself."""

    name: str  # "corner", "flank before", "flank after"
    segment: int
    channel_s: float


def corner_parts(side_lengths: Sequence[float], segment: int, corner_s: float,
                 flank: float = FLANK) -> list[CornerPart]:
    """The flank before the corner, the flank after it, then the corner (perimeter order).

    The corner is where side `segment` starts (corner_s 0) or ends (corner_s 1).
    """
    n = len(side_lengths)
    if corner_s not in (0.0, 1.0):
        raise ValueError(f"a corner lies at s = 0 or 1 of a side, got {corner_s}")
    if not 0 <= segment < n:
        raise ValueError(f"segment {segment} does not exist; the channel has {n} sides")
    before, after = (((segment - 1) % n, segment) if corner_s == 0.0
                     else (segment, (segment + 1) % n))

    def frac(side: int) -> float:
        return min(flank / side_lengths[side], 0.25)

    return [CornerPart("flank before", before, round(1.0 - frac(before), 6)),
            CornerPart("flank after", after, round(frac(after), 6)),
            CornerPart("corner", after, 0.0)]
