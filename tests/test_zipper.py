"""The anchored zipper (ours): its anchor choice, exact order on the trapezoid, sections, the
gasket orientation it records, and the tree through `bt-gasket run` on the twin."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
from test_planning import _estimate, ops

from bt_gasket.blackboard import InsertionPlan, PickPlace, Press, SlideStep
from bt_gasket.cli import main
from bt_gasket.geometry.channels import INCH
from bt_gasket.planning import ChannelPath, Polyline, gasket_flipped, make_plan
from bt_gasket.planning.zipper import choose_anchor, longest_side_middle, plan_zipper

ROOT = Path(__file__).resolve().parent.parent
LONG, MEDIUM, SHORT = 10 * INCH, 4.5 * INCH, 7.5 * INCH


@pytest.fixture
def trapezoid() -> ChannelPath:
    return ChannelPath.of(_estimate("trapezoid"))


def straight_gasket(channel: ChannelPath, x0: float, offset: float = 0.08,
                    reverse: bool = False) -> Polyline:
    """A 673 mm gasket lying parallel to the long side, offset below it, from x0 along +x."""
    y = channel.point(longest_side_middle(channel))[1] - offset
    pts = np.column_stack([np.linspace(x0, x0 + 0.673, 60), np.full(60, y)])
    return Polyline(pts[::-1] if reverse else pts)


def rounded(plan: InsertionPlan) -> list[tuple]:
    return [tuple(round(v, 4) if isinstance(v, float) else v for v in o) for o in ops(plan)]


def test_the_anchor_is_the_gasket_point_needing_least_turn_and_carry(trapezoid) -> None:
    u = longest_side_middle(trapezoid)
    assert trapezoid.point(u)[0] == pytest.approx(0.5)  # the long side's middle
    forward = choose_anchor(trapezoid, straight_gasket(trapezoid, 0.3), u)
    assert forward.gasket_s == pytest.approx(0.2 / 0.673, abs=0.01)  # the point below it
    assert forward.turn_deg == pytest.approx(0.0, abs=0.1)
    assert forward.distance == pytest.approx(0.08, abs=1e-3)
    assert not forward.reversed
    backward = choose_anchor(trapezoid, straight_gasket(trapezoid, 0.3, reverse=True), u)
    assert backward.reversed and backward.gasket_s == pytest.approx(1 - forward.gasket_s)


def test_a_gasket_crossing_the_channel_is_anchored_where_it_turns_least(trapezoid) -> None:
    # an L: a leg along the long side and a leg square to it; the aligned leg wins although
    # the square one passes closer to the middle of the long side
    u = longest_side_middle(trapezoid)
    mid = trapezoid.point(u)
    along = np.column_stack([np.linspace(0.2, 0.45, 30), np.full(30, mid[1] - 0.12)])
    square = np.column_stack([np.full(30, 0.45), np.linspace(mid[1] - 0.12, mid[1] - 0.54, 30)])
    anchor = choose_anchor(trapezoid, Polyline(np.vstack([along, square[1:]])), u)
    assert anchor.turn_deg < 5.0
    assert anchor.gasket_s < 0.37  # on the first, aligned leg


def test_points_against_the_walls_are_never_the_anchor(trapezoid) -> None:
    u = longest_side_middle(trapezoid)
    # 13 mm from the body's edge along the long side: the anchor is taken beyond its corners
    hugging = straight_gasket(trapezoid, 0.3, offset=0.03)
    anchor = choose_anchor(trapezoid, hugging, u)
    assert trapezoid.distance(hugging.point(anchor.gasket_s)) >= 1.35 * INCH / 2 + 0.04
    along_the_side = Polyline(hugging.vertices[hugging.vertices[:, 0] < 0.6])
    with pytest.raises(ValueError, match="clear of the channel walls"):
        choose_anchor(trapezoid, along_the_side, u)


def test_zipper_order_on_the_trapezoid(trapezoid) -> None:
    plan = plan_zipper(trapezoid, straight_gasket(trapezoid, 0.3))
    c0 = 0.0 + 0.0  # perimeter fractions from corner 0, counter-clockwise
    mid = LONG / 2 / (LONG + 2 * MEDIUM + SHORT)
    assert rounded(plan) == [
        ("pp", 0, 0.5),                                        # the anchor
        # the shorter arm, towards corner 0: every 10 cm, then its end 45 mm past corner 0
        ("pp", 0, 0.1063), ("slide", None, round(mid, 4), 0.0401), ("press", 0, 0.1063),
        ("pp", 3, 0.6072), ("slide", None, 0.0401, c0), ("slide", None, 1.0, 0.9333),
        ("press", 3, 0.6072),
        # the longer arm, just past each corner before going on
        ("pp", 0, 0.8937), ("slide", None, round(mid, 4), 0.3372), ("press", 0, 0.8937),
        ("pp", 1, 0.2187), ("slide", None, 0.3372, 0.4145), ("press", 1, 0.2187),
        ("pp", 2, 0.1312), ("slide", None, 0.4145, 0.5843), ("press", 2, 0.1312),
        ("pp", 2, 0.6562), ("slide", None, 0.5843, 0.7329), ("press", 2, 0.6562),
        ("pp", 3, 0.0814), ("slide", None, 0.7329, 0.844), ("press", 3, 0.0814),
        # reinforcing slides along the anchor's side, 16 mm short of its corners
        ("slide", None, round(mid, 4), 0.0238), ("slide", None, round(mid, 4), 0.3536),
    ]
    assert plan.strategy == "zipper"
    assert plan.sections == [0, 1, 8, 23]
    lays = [st for st in plan.steps if isinstance(st, PickPlace)]
    assert [st.seat for st in lays] == [True] + [False] * 7  # slides seat all but the anchor
    # gasket fractions follow the channel's arc length from the anchor, ends 30 mm short
    assert [st.gasket_s for st in lays] == pytest.approx(
        [0.3, 0.151412, 0.044577, 0.448588, 0.525854, 0.695691, 0.844279, 0.955423], abs=1e-5)
    assert plan.gasket_start == pytest.approx((0.3, trapezoid.point(0.0)[1] - 0.08), abs=1e-6)


def test_every_stretch_is_slid_from_the_point_before_it(trapezoid) -> None:
    plan = plan_zipper(trapezoid, straight_gasket(trapezoid, 0.12), step=0.08)
    steps = plan.steps
    for i, st in enumerate(steps):
        if isinstance(st, PickPlace) and not st.seat:
            slides = []
            j = i + 1
            while isinstance(steps[j], SlideStep):
                slides.append(steps[j])
                j += 1
            press = steps[j]
            assert isinstance(press, Press) and (press.segment, press.channel_s) == (
                st.segment, st.channel_s)
            end = trapezoid.u(slides[-1].to_s, None)
            assert np.linalg.norm(trapezoid.point(end) - trapezoid.point(
                trapezoid.u(st.channel_s, st.segment))) < 1e-4
            length = sum(abs(s.to_s - s.from_s) for s in slides) * trapezoid.length
            assert 0.0 < length <= 0.08 + 1e-6


def test_a_reversed_perception_is_flipped_by_the_recorded_start(trapezoid) -> None:
    seen = straight_gasket(trapezoid, 0.3)
    plan = plan_zipper(trapezoid, seen)
    # the pairs' distances alone would keep either orientation; the recorded end decides
    assert not gasket_flipped(plan, trapezoid, seen)
    assert gasket_flipped(plan, trapezoid, straight_gasket(trapezoid, 0.3, reverse=True))
    # once a point is placed, what was placed decides, as for the paper's plans
    placed = plan.model_copy(update={"cursor": 1})
    assert not gasket_flipped(placed, trapezoid, seen)


def test_next_section_skips_the_rest_of_an_arm(trapezoid) -> None:
    plan = plan_zipper(trapezoid, straight_gasket(trapezoid, 0.3))
    assert plan.model_copy(update={"cursor": 3}).next_section() == 8
    assert plan.model_copy(update={"cursor": 8}).next_section() == 23
    assert plan.model_copy(update={"cursor": 24}).next_section() == len(plan.steps)
    assert InsertionPlan(strategy="x", steps=[]).next_section() == 0


def test_the_zipper_refuses_open_channels_and_a_missing_gasket() -> None:
    with pytest.raises(ValueError, match="closed channels"):
        make_plan("zipper", _estimate("straight"), gasket=_gasket_for("straight"))
    with pytest.raises(ValueError, match="perceived gasket"):
        make_plan("zipper", _estimate("trapezoid"))


def _gasket_for(kind: str):
    from bt_gasket.blackboard import GasketEstimate

    pts = _estimate(kind).centreline + np.array([0.0, -0.1])
    return GasketEstimate(centreline=pts, endpoints=pts[[0, -1]], length=0.673)


def test_zipper_tree_on_an_open_channel_fails_with_the_reason(capsys) -> None:
    code = main(["run", str(ROOT / "trees" / "zipper.yaml"), "--channel", "straight",
                 "--seed", "0", "--no-live", "--time-limit", "60"])
    out = capsys.readouterr().out
    assert code == 1
    assert "the zipper plans closed channels" in out
    assert "Traceback" not in out


@pytest.mark.twin
@pytest.mark.xfail(strict=False, reason=(
    "issue 12's inextensible rope edges (the edge solimp in backends/mujoco/rope.py): with "
    "that one attribute reverted the fourth stop's merge scores the pre-merge 0.39/0.21 "
    "exactly. The 6 missed grasps were the free end levered 2-5 cm into the air past the "
    "seated corner (now picked raised after one miss); what remains is physical: the "
    "rope no longer stretches, so the lay onto side 1 lifts the seated long side out of "
    "the groove (insertion 0.21 -> 0) and the slides round the corners drag it off the "
    "mouth (docs/results.md, closed channels, fifth stop)"))
def test_zipper_tree_seats_the_long_side_of_the_trapezoid(capsys) -> None:
    # on the 41-vertex elastic rope (the default before issue 12), where the zipper was tuned:
    # on today's fine rope its first placement does not hold on the mouth (issue 13's notes)
    code = main(["run", str(ROOT / "trees" / "zipper.yaml"), "--channel", "trapezoid",
                 "--seed", "7", "--no-live", "--twin-param", "rope.vertices=41",
                 "--twin-param", "rope.young=1e6", "--twin-param", "rope.yield_curvature=0"])
    out = capsys.readouterr().out
    got = {k: float(v) for k, v in re.findall(r"^\s+(alignment|insertion): ([0-9.]+)$", out,
                                              flags=re.M)}
    assert code == 1, out[-2000:]  # the corners do not hold on the twin (docs/strategies.md)
    assert re.search(r"zipper on trapezoid: \d+ steps", out)
    assert re.search(r"seated at s=0\.500 side 0", out)  # the anchor
    assert "gave up on" in out  # an arm stopped at a corner instead of dragging the rest out
    # the paper's trees score 0 here; the zipper seats most of the long side
    assert got["alignment"] >= 0.25 and got["insertion"] >= 0.15, got


def test_step_flags_on_a_step_without_them_are_refused_at_load(tmp_path, capsys) -> None:
    tree = tmp_path / "bad.yaml"
    tree.write_text("version: 1\nroot:\n  step_is: {op: press, seat: false}\n")
    assert main(["validate", str(tree)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.endswith("bad.yaml:3:12: step_is: params: Value error, shift and seat apply "
                        "to op pick_place only"), err
    assert len(err.splitlines()) == 1


@pytest.mark.twin
def test_the_mouth_cannot_hold_the_trapezoid_corners_only_the_groove_can(capsys) -> None:
    import importlib.util

    spec = importlib.util.spec_from_file_location(
        "trapezoid_experiments", ROOT / "examples" / "trapezoid_experiments.py")
    module = importlib.util.module_from_spec(spec)
    assert spec.loader is not None
    spec.loader.exec_module(module)
    assert module.main(["mouth"]) == 0
    out = capsys.readouterr().out
    assert re.search(r"laid seated +: alignment 1\.00, insertion 1\.00", out), out
    # falls off: with the exact groove (no tooth at the corners) most of it leaves the mouth
    # (0.28 stays aligned since issue 12 made the rope's edges inextensible; a few per cent
    # before), none of it goes in
    mouth = re.search(r"laid on the mouth: alignment (\d\.\d\d), insertion 0\.00", out)
    assert mouth is not None and float(mouth.group(1)) < 0.5, out
