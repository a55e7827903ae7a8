"""The strategies' orders of arc-length fractions: the one source for plans and the twin's bench.

Orders follow the paper (section "3 Insertion Algorithms") and the authors' UR5 code;
docs/strategies.md lists them and where they differ (unidirectional also places the far end,
which the authors' loop stopped short of).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from fractions import Fraction
from typing import Literal

Strategy = Literal["unidirectional", "binary", "binary_plus", "zipper", "corners"]
# the paper's three; "zipper" (ours, closed channels, planning/zipper.py) also needs the gasket;
# "corners" (ours, closed channels, planning/closed.py) seats each corner's flanks first
STRATEGIES: tuple[Strategy, ...] = ("unidirectional", "binary", "binary_plus")
OPEN_DEPTH = 1 / 8  # the paper's termination limit for the straight and curved channels
CLOSED_DEPTH = 1 / 4  # ... and for each side of the trapezoid


def levels(depth: float) -> int:
    """How many halvings reach depth (1/8 -> 3); a clear error for anything but a power of 1/2."""
    n = round(math.log2(1 / depth)) if depth > 0 else 0
    if n < 1 or not math.isclose(2.0**-n, depth, rel_tol=1e-9):
        raise ValueError(f"depth must be 1/2, 1/4, 1/8, ... (a power of 1/2), got {depth}")
    return n


def unidirectional_fractions(depth: float = OPEN_DEPTH) -> list[float]:
    """0, depth, 2 depth, ..., 1: from one end of the gasket to the other."""
    n = 2 ** levels(depth)
    return [i / n for i in range(n + 1)]


def binary_fractions(depth: float = OPEN_DEPTH) -> list[float]:
    """1/2, then 1/4 and 3/4, then the eighths, ... down to depth.

    Within a level the new points come in symmetric pairs from the outside in, as the
    authors' `get_binary_search_idx(8)`: 1/2, 1/4, 3/4, 1/8, 7/8, 3/8, 5/8.
    """
    out: list[float] = []
    for level in range(1, levels(depth) + 1):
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


@dataclass(frozen=True)
class OpenOrder:
    """One strategy on an open channel: placements, reinforcing presses, slides (from, to)."""

    places: tuple[float, ...]
    presses: tuple[float, ...]
    slides: tuple[tuple[float, float], ...]


def open_order(strategy: str, depth: float = OPEN_DEPTH) -> OpenOrder:
    """unidirectional: places 0..1, presses 0..1, one slide end to start.
    binary: places in binary order, presses in the same order, slides middle -> each end.
    binary_plus: middle, both ends, then binary order; presses 0..1; slides middle -> each end.
    """
    uni = tuple(unidirectional_fractions(depth))
    from_middle = ((0.5, 1.0), (0.5, 0.0))
    if strategy == "unidirectional":
        return OpenOrder(uni, uni, ((1.0, 0.0),))
    if strategy == "binary":
        places = tuple(binary_fractions(depth))
        return OpenOrder(places, places, from_middle)
    if strategy == "binary_plus":
        return OpenOrder(tuple(binary_plus_fractions(depth)), uni, from_middle)
    raise ValueError(f"unknown strategy {strategy!r}; expected one of {list(STRATEGIES)}")
