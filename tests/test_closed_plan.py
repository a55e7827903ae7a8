"""The corner-aware plan for closed channels, through make_plan on a perceived channel and the
tree loader: flanks before every corner, slides between flanks, any closed polygon."""

from __future__ import annotations

from pathlib import Path

import pytest

from bt_gasket.blackboard import InsertionPlan, PickPlace, Press, SlideStep
from bt_gasket.geometry.channels import Pose2D, channel_def
from bt_gasket.perception.channel import channel_estimate
from bt_gasket.planning import ChannelPath, make_plan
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
        if isinstance(st, PickPlace | Press) and st.segment == seg:
            if abs(path.u(st.channel_s, seg) - u) * path.length < 0.002:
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
        assert any(isinstance(p, Press) and p.segment == other
                   and abs(p.channel_s - there) < 1e-6 for p in plan.steps[i - 3:i])


@pytest.mark.parametrize("kind", CHANNELS)
def test_slides_stay_between_the_flanks_and_the_ends_meet_on_the_last_side(kind: str) -> None:
    plan = make_plan("corners", perceived(kind))
    lengths = ChannelPath.of(perceived(kind)).side_lengths()
    slides = [st for st in plan.steps if isinstance(st, SlideStep)]
    assert slides and all(st.segment is not None for st in slides)
    for st in slides:
        f = 0.02 / lengths[st.segment]
        assert f - 1e-6 <= min(st.from_s, st.to_s) and max(st.from_s, st.to_s) <= 1 - f + 1e-6
    ends = [st for st in plan.steps if isinstance(st, PickPlace) and st.gasket_s in (0.0, 1.0)]
    assert [(st.gasket_s, st.channel_s) for st in ends] == [(1.0, 0.5), (0.0, 0.5)]
    assert ends[0].segment == ends[1].segment == plan.steps[plan.sections[-1]].segment
    # gasket fractions grow along the perimeter from one end to the other
    placed = sorted((ChannelPath.of(perceived(kind)).u(st.channel_s, st.segment) - ChannelPath.of(
        perceived(kind)).u(0.5, ends[0].segment)) % 1.0 for st in plan.steps
        if isinstance(st, PickPlace) and st.gasket_s not in (0.0, 1.0))
    assert placed == sorted(placed) and len(placed) >= len(lengths) * 2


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
