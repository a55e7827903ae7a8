"""The anchored zipper (ours, not the paper's): a plan for the closed trapezoid that seats the
gasket outward from one well-placed point, sliding each new stretch in from the seated part.

Why (docs/strategies.md, "The anchored zipper"): on the twin a released rope holds in the
mouth only where the pick-place barely had to turn it, and a slide seats a stretch reliably
when one end of it is already in. The paper's orders lay the gasket's middle on the long
side whatever its heading, so the first placement springs off the 10.7 mm walls and nothing
is ever seated. The zipper instead

1. lays first the gasket point that needs the least turn and carry to reach the middle of
   the longest side (a closed gasket may start anywhere: its two ends meet where they fall);
2. walks outward, shorter arm first, laying a point every `step` metres (and just past each
   corner before going on); each is slid in from the seated part, then pressed and verified
   (`seat=False` on its pick-place: the slide, not a press, seats it first);
3. ends with a slide from the anchor to each end of its side, the stretch seated first.

The plan has sections (anchor, each arm, the reinforcing slides): a tree may give up on the
rest of an arm when a point will not seat, and go on with the next.

Pure functions like the rest of planning; the gasket's fractions are chosen from perception, so the
plan records which gasket end is fraction 0 (`InsertionPlan.gasket_start`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from bt_gasket.blackboard import InsertionPlan, PickPlace, Press, SlideStep, Step
from bt_gasket.geometry.channels import channel_def
from bt_gasket.geometry.paths import Polyline
from bt_gasket.planning.channel_path import ChannelPath

__all__ = [
    "CORNER_PAST",
    "END_KEEP",
    "KEEP_OFF",
    "MIN_STRETCH",
    "SIDE_SLIDE_CLEAR",
    "STEP",
    "TURN_PER_METRE",
    "Anchor",
    "arm_points",
    "choose_anchor",
    "longest_side_middle",
    "plan_zipper",
]

STEP = 0.10  # m between laid points: a 10 cm stretch slides in behind a seated end
CORNER_PAST = 0.025  # m: the point laid just past a corner, before going on along the side
MIN_STRETCH = 0.03  # m: a stretch shorter than this before an end is merged into it
END_KEEP = 0.1  # the anchor stays this fraction of the gasket away from either end
TURN_PER_METRE = 100.0  # anchor cost: 1 degree of turn weighs as much as 10 mm of carry
KEEP_OFF = 0.04  # m beyond the body's edge: nearer, the open jaws (24 + 8 mm) land on it
SIDE_SLIDE_CLEAR = 0.016  # m: the reinforcing slides stop this short of the side's corners


@dataclass(frozen=True)
class Anchor:
    """The first placement: gasket fraction g (perceived order) onto channel fraction u."""

    gasket_s: float
    channel_u: float
    reversed: bool  # the gasket's s runs against the channel's u there
    turn_deg: float
    distance: float


def choose_anchor(channel: ChannelPath, gasket: Polyline, channel_u: float,
                  keep_off: float = KEEP_OFF, samples: int = 121) -> Anchor:
    """The gasket point to lay first at channel_u: least turn, then least carry, among the
    points the open jaws can reach (not lying against the channel body)."""
    tc = channel.tangent(channel_u)
    pc = channel.point(channel_u)
    spec = channel_def(channel.estimate.kind)
    best: tuple[float, Anchor] | None = None
    fractions = np.linspace(END_KEEP, 1.0 - END_KEEP, samples)
    laterals = channel.distances(np.array([gasket.point(float(g)) for g in fractions]))
    for g, lateral in zip(fractions, laterals, strict=True):
        if spec.inner_width / 2 < lateral < spec.body_width / 2 + keep_off:
            continue  # on the walls or against them: the jaws would land on the body
        t = gasket.tangent(float(g))
        dot = float(np.dot(t, tc))
        turn = math.degrees(math.acos(min(1.0, abs(dot))))
        dist = float(np.linalg.norm(gasket.point(float(g)) - pc))
        cost = turn + TURN_PER_METRE * dist
        if best is None or cost < best[0]:
            best = (cost, Anchor(float(g), channel_u, dot < 0, turn, dist))
    if best is None:
        raise ValueError("no gasket point clear of the channel walls to lay first: the whole "
                         "gasket lies against the channel")
    return best[1]


def longest_side_middle(channel: ChannelPath) -> float:
    lengths = channel.side_lengths()
    side = max(range(len(lengths)), key=lambda i: (round(lengths[i], 4), -i))
    return channel.u(0.5, side)


class _Frame:
    """Arc positions x (m from the anchor, signed) against channel and plan gasket fractions."""

    def __init__(self, channel: ChannelPath, gasket_length: float, anchor_u: float,
                 anchor_g: float) -> None:
        self.channel = channel
        self.c_len = channel.length
        self.g_len = gasket_length
        self.anchor_u = anchor_u
        self.anchor_g = anchor_g
        self.base = channel.u(0.0, None)  # corner 0

    def g(self, x: float) -> float:
        return self.anchor_g + x / self.g_len

    def x_of_g(self, g: float) -> float:
        return (g - self.anchor_g) * self.g_len

    def perimeter(self, x: float) -> float:
        """Fraction of the channel from corner 0, in [0, 1)."""
        return (self.anchor_u + x / self.c_len - self.base) % 1.0

    def side_point(self, x: float) -> tuple[int, float]:
        """(side, fraction along it) of arc position x."""
        p = self.perimeter(x)
        lengths = self.channel.side_lengths()
        acc = 0.0
        for side, length in enumerate(lengths):
            share = length / self.c_len
            if p < acc + share or side == len(lengths) - 1:
                return side, min(max((p - acc) / share, 0.0), 1.0)
            acc += share
        raise AssertionError("unreachable")

    def corners_between(self, x0: float, x1: float) -> list[float]:
        """Arc positions of the corners strictly between x0 and x1, in walking order."""
        lengths = self.channel.side_lengths()
        starts = np.concatenate([[0.0], np.cumsum(lengths)[:-1]]) / self.c_len  # from corner 0
        lo, hi = sorted((x0, x1))
        out = []
        p0 = (self.anchor_u - self.base) % 1.0
        for c in starts:
            rel = ((c - p0 + 0.5) % 1.0 - 0.5) * self.c_len  # nearest copy to the anchor
            for k in (-1, 0, 1):
                xc = rel + k * self.c_len
                if lo < xc < hi:
                    out.append(xc)
        return sorted(out, reverse=bool(x1 < x0))


def _slides(frame: _Frame, x0: float, x1: float) -> list[SlideStep]:
    """Slides from x0 to x1 along the perimeter, split where they pass corner 0."""
    p0, p1 = frame.perimeter(x0), frame.perimeter(x1)
    forward = x1 > x0
    if forward and p1 < p0:
        return [SlideStep(from_s=round(p0, 6), to_s=1.0), SlideStep(from_s=0.0, to_s=round(p1, 6))]
    if not forward and p1 > p0:
        return [SlideStep(from_s=round(p0, 6), to_s=0.0), SlideStep(from_s=1.0, to_s=round(p1, 6))]
    return [SlideStep(from_s=round(p0, 6), to_s=round(p1, 6))]


def _place(frame: _Frame, x: float, seat: bool = True) -> PickPlace:
    side, s = frame.side_point(x)
    return PickPlace(gasket_s=round(min(max(frame.g(x), 0.0), 1.0), 6), channel_s=round(s, 6),
                     segment=side, seat=seat)


def _press(frame: _Frame, x: float) -> Press:
    side, s = frame.side_point(x)
    return Press(channel_s=round(s, 6), segment=side)


def arm_points(frame: _Frame, end_x: float, step: float = STEP,
               corner_past: float = CORNER_PAST) -> list[float]:
    """Arc positions laid from the anchor (x = 0) out to end_x: every step metres, and just
    past each corner first."""
    direction = 1.0 if end_x > 0 else -1.0
    out: list[float] = []
    x = 0.0
    while direction * (end_x - x) > 1e-6:
        nxt = x + direction * step
        if direction * (nxt - end_x) > 0:
            nxt = end_x
        corners = frame.corners_between(x + direction * 0.01, nxt)
        if corners:
            past = corners[0] + direction * corner_past
            if direction * (past - x) > 0.01 and direction * (end_x - past) >= 0:
                nxt = past
        if 0 < direction * (end_x - nxt) < MIN_STRETCH and not frame.corners_between(nxt, end_x):
            nxt = end_x  # no stub of a stretch before the end
        out.append(nxt)
        x = nxt
    return out


def plan_zipper(channel: ChannelPath, gasket: Polyline, step: float = STEP,
                corner_past: float = CORNER_PAST, end_margin: float = 0.03) -> InsertionPlan:
    """The anchored zipper for a closed channel (see the module docstring)."""
    if not channel.closed:
        raise ValueError("the zipper plans closed channels; open ones have fixed ends "
                         "(use unidirectional, binary or binary_plus)")
    if step <= corner_past:
        raise ValueError(f"step ({step} m) must be longer than corner_past ({corner_past} m)")
    anchor = choose_anchor(channel, gasket, longest_side_middle(channel))
    g_anchor = 1.0 - anchor.gasket_s if anchor.reversed else anchor.gasket_s
    start = gasket.point(1.0 if anchor.reversed else 0.0)
    frame = _Frame(channel, gasket.length, anchor.channel_u, g_anchor)
    margin = min(end_margin / max(gasket.length, 1e-6), 0.2)
    ends = [frame.x_of_g(1.0 - margin), frame.x_of_g(margin)]
    ends.sort(key=abs)  # the shorter arm first: its light end holds once the anchor does
    steps: list[Step] = [_place(frame, 0.0)]
    sections = [0]
    for end_x in ends:
        sections.append(len(steps))
        x = 0.0
        for nxt in arm_points(frame, end_x, step, corner_past):
            # lay it, slide it in from the seated part, then press and verify it
            steps.append(_place(frame, nxt, seat=False))
            steps += _slides(frame, x, nxt)
            steps.append(_press(frame, nxt))
            x = nxt
    # reinforce the anchor's side, the stretch seated first, without crossing a corner
    sections.append(len(steps))
    side, s_anchor = frame.side_point(0.0)
    length = channel.side_lengths()[side]
    room = {1.0: (1.0 - s_anchor) * length - SIDE_SLIDE_CLEAR,  # to the side's end, and start
            -1.0: s_anchor * length - SIDE_SLIDE_CLEAR}
    for end_x in ends:
        reach = min(max(room[math.copysign(1.0, end_x)], 0.0), abs(end_x))
        steps += _slides(frame, 0.0, math.copysign(reach, end_x))
    return InsertionPlan(strategy="zipper", steps=steps, sections=sections,
                         gasket_start=(float(start[0]), float(start[1])))
