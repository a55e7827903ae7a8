"""The corner-aware plan for closed channels, through make_plan on a perceived channel and the
tree loader: flanks before every corner, slides between flanks, any closed polygon."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from bt_gasket.blackboard import GasketEstimate, InsertionPlan, PickPlace, Press, SlideStep
from bt_gasket.geometry.channels import Pose2D, channel_def
from bt_gasket.perception.channel import channel_estimate
from bt_gasket.planning import ChannelPath, make_plan
from bt_gasket.planning.closed import seam_window
from bt_gasket.tree import load_tree

ROOT = Path(__file__).resolve().parent.parent
CHANNELS = ["trapezoid", str(ROOT / "examples" / "pentagon.svg"),
            str(ROOT / "examples" / "rounded_rectangle.yaml")]


def perceived(kind: str):  # the estimate perception makes of the channel at a pose
    return channel_estimate(channel_def(kind), Pose2D(0.45, 0.05, 0.3), 0.95)


def near(plan: InsertionPlan, seg: int, s: float, upto: int, path: ChannelPath) -> bool:
    """Whether a step before index upto placed, pressed or slid over (seg, s)."""
    u = path.u(s, seg)
    for st in plan.steps[:upto]:
        if (isinstance(st, PickPlace | Press) and st.segment == seg
                and abs(path.u(st.channel_s, seg) - u) * path.length < 0.002):
            return True
        if isinstance(st, SlideStep) and st.segment == seg:
            lo, hi = sorted((st.from_s, st.to_s))
            if lo - 1e-6 <= s <= hi + 1e-6:
                return True
    return False


@pytest.mark.parametrize("kind", CHANNELS)
def test_every_corner_is_laid_once_after_both_its_flanks(kind: str) -> None:
    est = perceived(kind)
    path = ChannelPath.of(est)
    lengths = path.side_lengths()
    n = len(lengths)
    assert n == len(channel_def(kind).corners)
    plan = make_plan("corners", est)
    corners = [(i, st) for i, st in enumerate(plan.steps)
               if isinstance(st, PickPlace) and st.channel_s in (0.0, 1.0)]
    # each of the n corners exactly once (corner k starts side k)
    starts = sorted(st.segment if st.channel_s == 0.0 else (st.segment + 1) % n
                    for _, st in corners)
    assert starts == list(range(n))
    for i, st in corners:
        side = st.segment
        other = (side - 1) % n if st.channel_s == 0.0 else (side + 1) % n
        f_here, f_other = 0.02 / lengths[side], 0.02 / lengths[other]
        here = f_here if st.channel_s == 0.0 else 1 - f_here
        there = 1 - f_other if st.channel_s == 0.0 else f_other
        # both flanks 20 mm either side were laid (or slid in) and pressed before the corner
        assert near(plan, side, here, i, path), (kind, i)
        assert near(plan, other, there, i, path), (kind, i)
        # right before the corner: one flank laid (placed and pressed), the other pressed again
        laid, pressed = plan.steps[i - 2], plan.steps[i - 1]
        flanks = {(side, round(here, 6)), (other, round(there, 6))}
        assert isinstance(laid, PickPlace) and laid.seat and isinstance(pressed, Press)
        assert {(laid.segment, laid.channel_s), (pressed.segment, pressed.channel_s)} == flanks


@pytest.mark.parametrize("kind", CHANNELS)
def test_slides_stay_between_the_flanks_and_the_gasket_runs_on_round(kind: str) -> None:
    est = perceived(kind)
    path = ChannelPath.of(est)
    lengths = path.side_lengths()
    plan = make_plan("corners", est)
    slides = [st for st in plan.steps if isinstance(st, SlideStep)]
    assert slides and all(st.segment is not None for st in slides)
    for st in slides:  # never through a corner, never onto one
        f = 0.02 / lengths[st.segment]
        assert f - 1e-6 <= min(st.from_s, st.to_s) and max(st.from_s, st.to_s) <= 1 - f + 1e-6
    # gasket fractions grow with the perimeter from the gasket's end round to its other end
    first = plan.steps[0]
    assert isinstance(first, PickPlace) and first.channel_s == 0.5
    assert lengths[first.segment] == max(lengths)
    base = path.u(first.channel_s, first.segment) - first.gasket_s
    placed = sorted(((path.u(st.channel_s, st.segment) - base) % 1.0, st.gasket_s)
                    for st in plan.steps if isinstance(st, PickPlace))
    assert [g for _, g in placed] == sorted(g for _, g in placed)
    assert placed[0][1] < 0.1 and placed[-1][1] > 0.9
    # the two ends meet on the side opposite the first one, clear of its corners
    ends = [slides[-1]]
    seam_side = ends[0].segment
    assert seam_side != first.segment
    assert 0.04 / lengths[seam_side] < ends[0].to_s < 1 - 0.04 / lengths[seam_side]


def test_the_first_point_is_the_one_that_barely_turns_onto_the_longest_side() -> None:
    est = perceived("trapezoid")
    path = ChannelPath.of(est)
    first_u = path.u(0.5, 0)
    t = path.tangent(first_u)
    # a gasket lying straight on the table, 15 cm outside the long side and parallel to it,
    # laid out from its fraction 0 against the channel's direction
    start = path.point(first_u) - 0.15 * np.array([-t[1], t[0]]) + 0.3 * t  # outside
    pts = np.array([start - d * t for d in np.linspace(0.0, 0.673, 200)])
    gasket = GasketEstimate(centreline=pts, endpoints=pts[[0, -1]], length=0.673)
    plan = make_plan("corners", est, gasket=gasket)
    assert plan.gasket_start == pytest.approx(tuple(pts[-1]))  # the plan runs it the other way
    lo, hi = seam_window(path.side_lengths(), 0.673)
    g_a = plan.steps[0].gasket_s
    assert lo <= g_a <= hi
    # every admissible point has the same (zero) turn: the nearest to the place point wins
    nearest = 1.0 - (0.3 / 0.673)
    assert g_a == pytest.approx(min(max(nearest, lo), hi), abs=0.01)


def test_the_corners_plan_refuses_an_open_channel_in_one_line() -> None:
    with pytest.raises(ValueError, match="closed channels"):
        make_plan("corners", perceived("straight"))


def _plans(node) -> list[dict]:
    found = []
    for b in node.iterate():
        params = getattr(b, "params", None)
        if type(b).__name__ == "Plan" and params is not None:
            found.append(params.model_dump())
    return found


def test_closed_trees_choose_the_corners_plan_and_the_open_loop_ones_do_not() -> None:
    for name in ("closed_corners.yaml", "binary_plus.yaml"):
        plans = _plans(load_tree(ROOT / "trees" / name))
        assert any(p["strategy"] == "corners" for p in plans), name
        assert any(p["strategy"] == "binary_plus" for p in plans), name  # open channels
    assert all(p["strategy"] != "corners"
               for p in _plans(load_tree(ROOT / "trees" / "binary_plus_open_loop.yaml")))
