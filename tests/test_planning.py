"""The strategies' exact orders (paper section 3, the authors' code), re-planning, the
estimate's path and the pick-place's grasp geometry."""

from __future__ import annotations

import math

import numpy as np
import pytest

from bt_gasket.blackboard import (
    ChannelEstimate,
    ChannelPose,
    GasketEstimate,
    PickPlace,
    Press,
)
from bt_gasket.geometry.channels import INCH, channel_def
from bt_gasket.planning import (
    ChannelPath,
    Polyline,
    binary_fractions,
    binary_plus_fractions,
    gasket_flipped,
    gasket_fraction_at,
    make_plan,
    misplaced_placements,
    open_order,
    plan_closed,
    plan_open,
    replan,
    unidirectional_fractions,
)
from bt_gasket.planning.grasp import (
    Gripper,
    PickBlocked,
    clear_pick,
    jaw_clearance,
    pick_height,
    pick_place_yaws,
)

E = 1 / 8
TRAPEZOID = (10 * INCH, 4.5 * INCH, 7.5 * INCH, 4.5 * INCH)  # long, medium, short, medium


def ops(plan):
    out = []
    for st in plan.steps:
        if isinstance(st, PickPlace):
            out.append(("pp", st.segment, st.channel_s))
        elif isinstance(st, Press):
            out.append(("press", st.segment, st.channel_s))
        else:
            out.append(("slide", st.segment, st.from_s, st.to_s))
    return out


def test_binary_order_is_the_authors_get_binary_search_idx_8() -> None:
    assert binary_fractions(1 / 8) == [1 / 2, 1 / 4, 3 / 4, 1 / 8, 7 / 8, 3 / 8, 5 / 8]
    assert binary_fractions(1 / 4) == [1 / 2, 1 / 4, 3 / 4]
    sixteenths = binary_fractions(1 / 16)[7:]
    assert sixteenths == [k / 16 for k in (1, 15, 3, 13, 5, 11, 7, 9)]


def test_binary_plus_and_unidirectional_fractions() -> None:
    assert binary_plus_fractions() == [1 / 2, 0, 1, 1 / 4, 3 / 4, 1 / 8, 7 / 8, 3 / 8, 5 / 8]
    assert unidirectional_fractions() == [i / 8 for i in range(9)]


def test_open_unidirectional_plan() -> None:
    uni = [i * E for i in range(9)]
    assert ops(plan_open("unidirectional")) == (
        [("pp", None, s) for s in uni] + [("press", None, s) for s in uni]
        + [("slide", None, 1.0, 0.0)])


def test_open_binary_plan_presses_in_placement_order_then_binary_slide() -> None:
    order = [1 / 2, 1 / 4, 3 / 4, 1 / 8, 7 / 8, 3 / 8, 5 / 8]
    assert ops(plan_open("binary")) == (
        [("pp", None, s) for s in order] + [("press", None, s) for s in order]
        + [("slide", None, 0.5, 1.0), ("slide", None, 0.5, 0.0)])


def test_open_binary_plus_plan_presses_unidirectionally() -> None:
    plan = plan_open("binary_plus")
    order = [1 / 2, 0, 1, 1 / 4, 3 / 4, 1 / 8, 7 / 8, 3 / 8, 5 / 8]
    assert ops(plan) == (
        [("pp", None, s) for s in order] + [("press", None, i * E) for i in range(9)]
        + [("slide", None, 0.5, 1.0), ("slide", None, 0.5, 0.0)])
    assert all(st.gasket_s == st.channel_s for st in plan.steps if isinstance(st, PickPlace))


def test_trapezoid_binary_goes_long_medium_medium_short_with_ends_meeting_on_short() -> None:
    plan = plan_closed("binary", TRAPEZOID)
    places = [st for st in plan.steps if isinstance(st, PickPlace)]
    assert [st.segment for st in places] == [0] * 3 + [1] * 3 + [3] * 3 + [2] * 4
    assert [st.channel_s for st in places[:3]] == [0.5, 0.25, 0.75]
    # the gasket middle goes to the long side's middle ...
    assert places[0].gasket_s == 0.5
    # ... and both of its ends to the short side's middle
    assert [(st.channel_s, st.gasket_s) for st in places[9:11]] == [(0.5, 1.0), (0.5, 0.0)]
    # per side: placements, presses in the same order, then slides from the middle
    assert ops(plan)[3:8] == [("press", 0, 0.5), ("press", 0, 0.25), ("press", 0, 0.75),
                              ("slide", 0, 0.5, 1.0), ("slide", 0, 0.5, 0.0)]


def test_trapezoid_gasket_fractions_follow_the_perimeter() -> None:
    perimeter = sum(TRAPEZOID)
    plan = plan_closed("binary", TRAPEZOID)
    corner1 = next(st for st in plan.steps if isinstance(st, PickPlace) and st.segment == 1
                   and st.channel_s == 0.25)
    # from the long side's middle, half the long side plus a quarter of the medium side
    expected = 0.5 + (TRAPEZOID[0] / 2 + TRAPEZOID[1] / 4) / perimeter
    assert corner1.gasket_s == pytest.approx(expected, abs=1e-6)


def test_trapezoid_unidirectional_goes_round_from_corner_0() -> None:
    plan = plan_closed("unidirectional", TRAPEZOID)
    places = [st for st in plan.steps if isinstance(st, PickPlace)]
    assert [st.segment for st in places] == [0] * 9 + [1] * 4 + [2] * 4 + [3] * 4
    assert places[0].gasket_s == 0.0 and places[-1].gasket_s == 1.0
    assert [st.gasket_s for st in places] == sorted(st.gasket_s for st in places)
    side0 = ops(plan)[9:19]
    assert side0 == [("press", 0, i * E) for i in range(9)] + [("slide", 0, 1.0, 0.0)]


def test_trapezoid_binary_plus_after_the_authors_hybrid() -> None:
    got = ops(plan_closed("binary_plus", TRAPEZOID))
    long_side = [("pp", 0, s) for s in (0.5, 0.25, 0.75, 0.0, 1.0)]
    long_side += [("press", 0, s) for s in (0.0, 0.25, 0.5, 0.75, 1.0)]
    long_side += [("slide", 0, 0.5, 1.0), ("slide", 0, 0.5, 0.0)]
    medium = [("pp", 1, 0.5), ("pp", 1, 1.0), ("press", 1, 0.5), ("press", 1, 1.0),
              ("slide", 1, 0.0, 1.0)]
    other_medium = [("pp", 3, 0.5), ("pp", 3, 0.0), ("press", 3, 0.0), ("press", 3, 0.5),
                    ("slide", 3, 1.0, 0.0)]
    short = [("pp", 2, 0.25), ("pp", 2, 0.75), ("pp", 2, 0.5), ("pp", 2, 0.5)]
    short += [("press", 2, s) for s in (0.25, 0.5, 0.75)]
    short += [("slide", 2, 0.5, 0.0), ("slide", 2, 0.5, 1.0)]
    assert got == long_side + medium + other_medium + short


def test_corner_guard_presses_both_sides_of_a_corner_and_shift_places_near_it() -> None:
    plan = plan_closed("binary", TRAPEZOID, corner_guard=True)
    got = ops(plan)
    first_medium = got.index(("pp", 1, 0.5))
    after = got[first_medium + 3: first_medium + 6]
    near_long_end = round(1 - 0.02 / TRAPEZOID[0], 4)
    near_medium_start = round(0.02 / TRAPEZOID[1], 4)
    assert after == [("press", 0, near_long_end), ("press", 1, near_medium_start),
                     ("press", 0, 0.5)]
    shifted = [(st.segment, st.channel_s) for st in plan.steps
               if isinstance(st, PickPlace) and st.shift]
    assert (1, 0.25) in shifted and (0, 0.25) not in shifted
    assert not any(st.shift for st in plan_closed("binary", TRAPEZOID).steps
                   if isinstance(st, PickPlace))


@pytest.mark.parametrize("depth", [0.3, 0.0, 1.5])
def test_depth_must_be_a_power_of_one_half(depth: float) -> None:
    with pytest.raises(ValueError, match="power of 1/2"):
        plan_open("binary", depth)


def test_unknown_strategy_names_the_allowed_ones() -> None:
    with pytest.raises(ValueError, match="binary_plus"):
        plan_open("spiral")  # type: ignore[arg-type]


def _estimate(kind: str) -> ChannelEstimate:
    spec = channel_def(kind)
    pts = spec.vertices + np.array([0.5, 0.1])
    corners = pts[list(spec.corners)] if spec.closed else None
    return ChannelEstimate(kind=kind, pose=ChannelPose(x=0.5, y=0.1, yaw=0.0), centreline=pts,
                           length=spec.length, closed=spec.closed, rim_height=spec.height,
                           corners=corners,
                           endpoints=None if spec.closed else pts[[0, -1]])


def test_make_plan_reads_the_trapezoid_sides_from_the_perceived_corners() -> None:
    plan = make_plan("binary", _estimate("trapezoid"))
    assert ops(plan) == ops(plan_closed("binary", TRAPEZOID))
    assert ops(make_plan("binary", _estimate("curved"))) == ops(plan_open("binary"))
    path = ChannelPath.of(_estimate("trapezoid"))
    assert path.side_lengths() == pytest.approx(list(TRAPEZOID), abs=1e-6)


def _gasket_beside(channel: ChannelEstimate, dy: float, reverse: bool) -> GasketEstimate:
    pts = channel.centreline + np.array([0.0, dy])
    pts = pts[::-1] if reverse else pts
    return GasketEstimate(centreline=pts, endpoints=pts[[0, -1]], length=float(
        np.linalg.norm(np.diff(pts, axis=0), axis=1).sum()))


def test_gasket_orientation_is_recovered_from_what_is_placed() -> None:
    ch = _estimate("straight")
    path = ChannelPath.of(ch)
    plan = plan_open("binary_plus")
    forward = Polyline(_gasket_beside(ch, 0.1, reverse=False).centreline)
    backward = Polyline(_gasket_beside(ch, 0.1, reverse=True).centreline)
    assert not gasket_flipped(plan, path, forward)
    assert gasket_flipped(plan, path, backward)


def test_replan_requeues_placements_the_gasket_left_and_keeps_history() -> None:
    ch = _estimate("straight")
    path = ChannelPath.of(ch)
    plan = plan_open("binary").model_copy(update={"cursor": 3})  # 1/2, 1/4, 3/4 placed
    # the gasket lies in the channel except near s = 1/4, where it bulged 3 cm out
    dense = np.array([path.point(u) for u in np.linspace(0, 1, 201)])
    dense[40:61, 1] += 0.03
    gasket = Polyline(dense)
    out = misplaced_placements(plan, path, gasket, tolerance=0.006)
    assert out == [1]
    new = replan(plan, out)
    assert new.cursor == 3 and new.steps[:3] == plan.steps[:3]
    assert ops(new)[3:5] == [("pp", None, 0.25), ("press", None, 0.25)]
    assert ops(new)[5:] == ops(plan)[3:]
    dropped = replan(plan, [], drop_current=True)
    assert ops(dropped)[3:] == ops(plan)[4:]
    with pytest.raises(ValueError, match="not a finished pick-place"):
        replan(plan, [5])


def test_gasket_fraction_at_a_press_point_follows_the_plan_mapping() -> None:
    ch = _estimate("trapezoid")
    path = ChannelPath.of(ch)
    plan = make_plan("binary_plus", ch)
    long_mid = path.u(0.5, 0)
    assert gasket_fraction_at(plan, path, long_mid, path.length) == pytest.approx(0.5)
    near = path.u(0.6, 0)
    assert gasket_fraction_at(plan, path, near, path.length) == pytest.approx(
        0.5 + 0.1 * TRAPEZOID[0] / sum(TRAPEZOID), abs=1e-6)


def test_slide_paths_follow_the_side() -> None:
    path = ChannelPath.of(_estimate("trapezoid"))
    pts = path.side_path(0.5, 1.0, 0)
    assert len(pts) > 10
    assert np.allclose(pts[:, 1], pts[0, 1])  # the long side is straight along x
    assert np.linalg.norm(pts[-1] - pts[0]) == pytest.approx(TRAPEZOID[0] / 2, abs=1e-6)


# --- the estimate's path: built once, sides from perception's corner indices --------------


def test_channel_path_is_built_once_per_estimate_and_dropped_on_change() -> None:
    est = _estimate("trapezoid")
    path = ChannelPath.of(est)
    assert ChannelPath.of(est) is path
    est.score = 0.9  # any field assignment may change the geometry: build afresh
    assert ChannelPath.of(est) is not path
    copy = est.model_copy()
    assert ChannelPath.of(copy) is not ChannelPath.of(est)
    assert ChannelPath.of(copy).estimate is copy


def test_corner_indices_give_the_sides_bit_for_bit_without_projection() -> None:
    from bt_gasket.geometry import Pose2D
    from bt_gasket.perception.channel import channel_estimate

    est = channel_estimate(channel_def("trapezoid"), Pose2D(0.05, -0.02, 0.4), 0.95)
    assert est.corner_index is not None and len(est.corner_index) == 4
    assert np.array_equal(est.centreline[est.corner_index], est.corners)
    projected = est.model_copy(update={"corner_index": None})
    assert ChannelPath.of(est).side_lengths() == ChannelPath.of(projected).side_lengths()
    assert ChannelPath.of(est).side_lengths() == pytest.approx(list(TRAPEZOID), abs=2e-3)


# --- grasp geometry (planning/grasp.py) --------------------------------------------------

GRIP = Gripper()
STRAIGHT = channel_def("straight")
BODY_HALF = STRAIGHT.body_width / 2  # 34.04 mm


def _straight_path() -> ChannelPath:
    return ChannelPath.of(_estimate("straight"))  # along +x at y = 0.1


def _rope_at(dy: float) -> Polyline:
    xs = np.linspace(0.2, 0.8, 301)
    return Polyline(np.column_stack([xs, np.full_like(xs, 0.1 + dy)]))


def test_pick_height_follows_where_the_rope_lies() -> None:
    rim = STRAIGHT.height
    assert pick_height(0.003, STRAIGHT, rim, GRIP) == (rim + GRIP.mouth_grasp_dz, "in the mouth")
    assert pick_height(0.02, STRAIGHT, rim, GRIP) == (rim + GRIP.grasp_z, "on the channel")
    # 25 mm: the rope's edge would hang over the wall (34.04 - 6.35 - 4 = 23.7 mm)
    assert pick_height(0.025, STRAIGHT, rim, GRIP) == (GRIP.grasp_z, "on the table")


def test_jaw_clearance_of_open_pads_beside_and_over_the_channel() -> None:
    channel = _straight_path()
    across, along = np.array([0.0, 1.0]), np.array([1.0, 0.0])
    # 100 mm beside: the inner pad edge (24 mm from the centre) is 76 mm out, its far
    # corner of the gap 76 mm too; the outer pad face nearest the body is at 100 - 32 mm
    beside = jaw_clearance(channel, BODY_HALF, np.array([0.5, 0.2]), across, along, GRIP)
    assert beside == pytest.approx(0.1 - 0.032 - BODY_HALF, abs=1e-12)
    # centred over the channel: the pads straddle it and the gap lies on it
    over = jaw_clearance(channel, BODY_HALF, np.array([0.5, 0.1]), across, along, GRIP)
    assert over == pytest.approx(-BODY_HALF, abs=1e-12)


def test_clear_pick_moves_across_the_rope_until_the_pads_clear_the_wall() -> None:
    channel, rim = _straight_path(), STRAIGHT.height
    # 80 mm beside: clear as it is (pads 48 mm out, 14 mm off the body)
    assert clear_pick(_rope_at(0.08), channel, STRAIGHT, 0.5, False, 0.05, rim, GRIP) == (
        0.5, 0.0, "")
    # 70 mm: 3.96 mm off the body is under the 4 mm margin; the first offset away from the
    # channel (a third of 24 - 6.35 - 2 mm) clears it
    s, offset, note = clear_pick(_rope_at(0.07), channel, STRAIGHT, 0.5, False, 0.05, rim, GRIP)
    max_off = GRIP.jaw_opening / 2 - GRIP.rope_radius - 0.002
    assert (s, offset) == (0.5, pytest.approx(max_off / 3, abs=1e-12))
    assert note == ", 0 mm along and +5 mm across to clear the wall"
    # on the channel's top face: picked from above the rim as it is
    assert clear_pick(_rope_at(0.01), channel, STRAIGHT, 0.5, False, 0.05, rim, GRIP) == (
        0.5, 0.0, "")
    # 45 mm beside all along: no offset clears the wall, and moving along does not help
    with pytest.raises(PickBlocked, match=r"no pick within 80 mm of s=0\.500"):
        clear_pick(_rope_at(0.045), channel, STRAIGHT, 0.5, False, 0.05, rim, GRIP)


def test_pick_place_yaws_close_across_the_rope_and_turn_with_it() -> None:
    # rope along +x, channel along +y: jaws across the rope (yaw 90 deg), a quarter turn on
    assert pick_place_yaws(np.array([1.0, 0.0]), np.array([0.0, 1.0])) == pytest.approx(
        (math.pi / 2, math.pi))
    # rope along -x onto a channel along +x: the yaw wraps, the turn is half a turn back
    pick, place = pick_place_yaws(np.array([-1.0, 0.0]), np.array([1.0, 0.0]))
    assert pick == pytest.approx(-math.pi / 2)
    assert place == pytest.approx(-3 * math.pi / 2)


def test_open_order_is_the_one_source_of_the_plans_and_the_bench() -> None:
    for strategy in ("unidirectional", "binary", "binary_plus"):
        order = open_order(strategy)
        assert ops(plan_open(strategy)) == (
            [("pp", None, s) for s in order.places] + [("press", None, s) for s in order.presses]
            + [("slide", None, a, b) for a, b in order.slides])
    with pytest.raises(ValueError, match="unknown strategy 'spiral'"):
        open_order("spiral")
