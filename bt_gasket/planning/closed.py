"""Plans for a closed channel of any number of sides (the trapezoid, any polygon), side by side.

Each side is planned as a straight channel (`segment` is the side, `channel_s` the fraction
within it); gasket fractions follow the perimeter, so the gasket wraps the whole channel.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

from bt_gasket.blackboard import InsertionPlan, PickPlace, Press, SlideStep, Step
from bt_gasket.planning.orders import CLOSED_DEPTH, STRATEGIES, Strategy, binary_fractions, levels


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


def plan_corners(side_lengths: Sequence[float], depth: float = CLOSED_DEPTH,
                 flank: float = FLANK) -> InsertionPlan:
    """The corner-aware plan (ours): seat both flanks of every corner before the corner.

    Sides come longest first, then outward round the perimeter (`_Sides.side_order`), and the
    gasket's two ends meet at the middle of the last side. A side is laid from its middle
    (the first side) or from a seated corner outward: first its flank `flank` metres past the
    corner, then the finished neighbour's flank is pressed again, then the corner itself is
    laid with the tool over it and pressed before the tool lifts (a PickPlace at s = 0 or 1:
    the tree runs it with `place_press`). Slides stay between a side's flanks: a slide
    through a corner, or a turn in place at one, unseats it (and stops the arm on the twin).
    """
    sides = _Sides(tuple(float(x) for x in side_lengths))
    n_sides = len(sides.lengths)
    if n_sides < 3:
        raise ValueError(f"a closed channel needs at least 3 sides, got {n_sides}")
    if flank <= 0:
        raise ValueError(f"flank must be positive, got {flank}")
    interior = sorted(s for s in binary_fractions(depth) if 0 < s < 1)
    order = sides.side_order()
    last = order[-1]
    anchor = sides.u(last, 0.5) - 0.5  # the gasket's ends meet at the last side's middle

    def place(side: int, s: float) -> PickPlace:
        return PickPlace(gasket_s=round(_gasket_s_centred(sides, side, s, anchor), 6),
                         channel_s=s, segment=side)

    def flank_s(side: int, corner: float) -> float:
        f = min(flank / sides.lengths[side], 0.25)
        return round(f if corner == 0.0 else 1.0 - f, 6)

    steps: list[Step] = []
    sections: list[int] = []
    done: set[int] = set()
    for side in order:
        sections.append(len(steps))
        before, after = _neighbours(side, n_sides)
        seated = [c for c, nb in ((0.0, before), (1.0, after)) if nb in done]
        for corner in seated:
            nb = before if corner == 0.0 else after
            steps += [place(side, flank_s(side, corner)),
                      Press(channel_s=flank_s(nb, 1.0 - corner), segment=nb),
                      place(side, corner)]
        length = sides.lengths[side]
        # a point this near a flank laid here is left to the slide (the legs keep their middle)
        pts = [s for s in interior
               if all(abs(s - flank_s(side, c)) * length >= 2 * flank for c in seated)]
        if side == last:
            pts = [s for s in pts if s != 0.5]
            steps += [place(side, s) for s in pts]
            steps += [PickPlace(gasket_s=1.0, channel_s=0.5, segment=side),
                      PickPlace(gasket_s=0.0, channel_s=0.5, segment=side)]
        else:
            # outward from the seated corner (or from the middle on the first side)
            pts = (sorted(pts, reverse=seated == [1.0]) if seated
                   else sorted(pts, key=lambda s: (abs(s - 0.5), s)))
            steps += [place(side, s) for s in pts]
        lo, hi = flank_s(side, 0.0), flank_s(side, 1.0)
        if not seated:
            steps += [SlideStep(from_s=0.5, to_s=hi, segment=side),
                      SlideStep(from_s=0.5, to_s=lo, segment=side)]
        elif len(seated) == 2:
            steps += [SlideStep(from_s=lo, to_s=0.5, segment=side),
                      SlideStep(from_s=hi, to_s=0.5, segment=side)]
        else:
            a, b = (lo, hi) if seated == [0.0] else (hi, lo)
            steps.append(SlideStep(from_s=a, to_s=b, segment=side))
        done.add(side)
    # the last side closes the loop: its far corner meets the first side's (done) too, so
    # both corners of the last side were laid above; nothing is left open
    return InsertionPlan(strategy="corners", steps=steps, sections=sections)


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
