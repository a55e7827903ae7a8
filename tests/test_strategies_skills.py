"""The plan-cursor, condition and verification skills, ticked through trees from the loader.

These skills read and write only the blackboard, so no backend is needed; the motion skills
are exercised on the twin in test_strategies_twin.py.
"""

from __future__ import annotations

import numpy as np
import py_trees
import pytest
from py_trees.common import Status

from bt_gasket import blackboard as bb
from bt_gasket.backends.fake import FakeBackend
from bt_gasket.geometry.channels import channel_def
from bt_gasket.planning import plan_open
from bt_gasket.tree import load_tree_string


@pytest.fixture(autouse=True)
def clean_blackboard():
    py_trees.blackboard.Blackboard.storage.clear()
    yield
    py_trees.blackboard.Blackboard.storage.clear()


def put(key: str, value: object) -> None:
    py_trees.blackboard.Blackboard.set(key, value)


def get(key: str) -> object:
    return py_trees.blackboard.Blackboard.get(key)


def tree(body: str):
    return load_tree_string(f"version: 1\nroot:\n{body}", file="<test>")


def tick_until_done(root, limit: int = 1000) -> int:
    for n in range(1, limit + 1):
        root.tick_once()
        if root.status != Status.RUNNING:
            return n
    raise AssertionError(f"still RUNNING after {limit} ticks")


def straight_estimate(dy: float = 0.0) -> tuple[bb.ChannelEstimate, bb.GasketEstimate]:
    spec = channel_def("straight")
    pts = spec.sample(101)
    channel = bb.ChannelEstimate(kind="straight", pose=bb.ChannelPose(x=0, y=0, yaw=0),
                                 centreline=pts, length=spec.length, closed=False,
                                 rim_height=spec.height, endpoints=pts[[0, -1]])
    g = pts + np.array([0.0, dy])
    return channel, bb.GasketEstimate(centreline=g, endpoints=g[[0, -1]], length=spec.length)


def test_plan_then_next_step_walks_the_whole_plan() -> None:
    channel, _ = straight_estimate()
    put(bb.CHANNEL, channel)
    root = tree("""
  sequence:
    children:
      - plan: {strategy: binary}
      - selector:
          children:
            - repeat:
                num_success: -1
                child:
                  sequence:
                    children:
                      - inverter: {child: {plan_done: {}}}
                      - next_step: {}
            - plan_done: {}
""")
    tick_until_done(root)
    plan = get(bb.PLAN)
    assert root.status == Status.SUCCESS
    assert plan.done and plan.cursor == len(plan_open("binary").steps) == 16


def test_plan_without_a_channel_fails_with_the_reason() -> None:
    root = tree("  plan: {strategy: unidirectional}\n")
    tick_until_done(root)
    assert root.status == Status.FAILURE
    failure = get(bb.LAST_FAILURE)
    assert failure.code == "no_channel" and "perceive" in failure.reason


@pytest.mark.parametrize(("skill", "known", "missing"), [
    ("press", (), bb.CHANNEL), ("slide", (), bb.CHANNEL), ("nudge", (), bb.CHANNEL),
    ("pick_place", (), bb.CHANNEL), ("nudge", (bb.CHANNEL,), bb.GASKET),
    ("pick_place", (bb.CHANNEL,), bb.GASKET),
])
def test_a_motion_skill_before_perception_fails_naming_what_is_missing(
        skill: str, known: tuple[str, ...], missing: str) -> None:
    channel, _ = straight_estimate()
    for key in known:
        put(key, channel)
    root = tree(f"  {skill}: {{}}\n")
    backend = FakeBackend()
    root.setup(backend=backend)
    tick_until_done(root)
    failure = get(bb.LAST_FAILURE)
    assert root.status == Status.FAILURE and backend.started == []
    assert failure.reason.endswith(f"ValueError: no {missing}: run perceive first")


@pytest.mark.parametrize(("op", "cursor", "expected"), [
    ("pick_place", 0, Status.SUCCESS), ("press", 0, Status.FAILURE),
    ("press", 7, Status.SUCCESS), ("slide", 14, Status.SUCCESS), ("slide", 16, Status.FAILURE),
])
def test_step_is_dispatches_on_the_current_step(op: str, cursor: int, expected) -> None:
    put(bb.PLAN, plan_open("binary").model_copy(update={"cursor": cursor}))
    root = tree(f"  step_is: {{op: {op}}}\n")
    tick_until_done(root)
    assert root.status == expected


def test_channel_is_and_failure_is_are_conditions_not_faults() -> None:
    channel, _ = straight_estimate()
    put(bb.CHANNEL, channel)
    root = tree("  channel_is: {kind: trapezoid}\n")
    tick_until_done(root)
    assert root.status == Status.FAILURE
    assert not py_trees.blackboard.Blackboard.exists(bb.LAST_FAILURE)
    put(bb.LAST_FAILURE, bb.Failure(skill="check_seated", reason="x", code="off_centre"))
    root = tree("  failure_is: {code: [misaligned, off_centre]}\n")
    tick_until_done(root)
    assert root.status == Status.SUCCESS


def check(contact_dz: float | None, gasket_dy: float) -> bb.Failure | bb.SeatCheck:
    channel, gasket = straight_estimate(gasket_dy)
    put(bb.CHANNEL, channel)
    put(bb.GASKET, gasket)
    rim = channel.rim_height
    put(bb.LAST_PRESS, bb.PressResult(channel_u=0.5, channel_s=0.5, rim_height=rim, reached=True,
                                contact_z=None if contact_dz is None else rim + contact_dz))
    root = tree("  check_seated: {}\n")
    tick_until_done(root)
    if root.status == Status.SUCCESS:
        return get(bb.SEATED)
    return get(bb.LAST_FAILURE)


@pytest.mark.parametrize(("dz", "dy", "code"), [
    (0.0004, 0.001, None),            # at the rim, gasket centred: seated
    (0.008, 0.0, "not_seated"),       # stopped on the mouth, centred: press again
    (0.011, 0.004, "off_centre"),     # stopped high and 4 mm aside: on a lip
    (-0.002, 0.0, "no_gasket"),       # the closed jaws met the rim: nothing under them
    (0.0, 0.02, "misaligned"),        # vision: the gasket is 2 cm away
    (None, 0.0, "press_failed"),      # the press never reached its force
])
def test_check_seated_names_the_fault(dz: float | None, dy: float, code: str | None) -> None:
    verdict = check(dz, dy)
    if code is None:
        assert isinstance(verdict, bb.SeatCheck) and verdict.seated
        assert verdict.by_depth and verdict.by_vision
    else:
        assert isinstance(verdict, bb.Failure) and verdict.code == code
        assert "s=0.500" in verdict.reason


def test_check_seated_rejects_a_gasket_crossing_the_channel() -> None:
    channel, _ = straight_estimate()
    put(bb.CHANNEL, channel)
    mid = channel.centreline[50]
    angle = np.radians(30)
    line = mid + np.outer(np.linspace(-0.3, 0.3, 61), [np.cos(angle), np.sin(angle)])
    put(bb.GASKET, bb.GasketEstimate(centreline=line, endpoints=line[[0, -1]], length=0.6))
    put(bb.LAST_PRESS, bb.PressResult(channel_u=0.5, channel_s=0.5, rim_height=channel.rim_height,
                                contact_z=channel.rim_height, reached=True))
    root = tree("  check_seated: {}\n")
    tick_until_done(root)
    failure = get(bb.LAST_FAILURE)
    assert root.status == Status.FAILURE and failure.code == "misaligned"
    assert "at an angle" in failure.reason


def test_replan_requeues_what_came_out_and_is_bounded() -> None:
    channel, gasket = straight_estimate()
    put(bb.CHANNEL, channel)
    # the gasket lies in the channel except around s = 1/4, which sprang 3 cm out
    bulged = gasket.centreline.copy()
    bulged[20:31, 1] += 0.03
    put(bb.GASKET, gasket.model_copy(update={"centreline": bulged}))
    put(bb.PLAN, plan_open("binary").model_copy(update={"cursor": 4}))
    root = tree("  replan: {max_replans: 1}\n")
    tick_until_done(root)
    plan = get(bb.PLAN)
    assert root.status == Status.SUCCESS
    redo = plan.steps[4:6]
    assert [(st.op, st.channel_s) for st in redo] == [("pick_place", 0.25), ("press", 0.25)]
    # the failed current step (7/8) is deferred after the other placements (3/8, 5/8)
    assert [(st.op, st.channel_s) for st in plan.steps[6:10]] == [
        ("pick_place", 0.375), ("pick_place", 0.625), ("pick_place", 0.875), ("press", 0.5)]
    before = get(bb.PLAN)
    root.tick_once()  # the budget of one re-plan is spent: the failing step is only dropped
    after = get(bb.PLAN)
    assert root.status == Status.SUCCESS
    assert after.steps[after.cursor:] == before.steps[before.cursor + 1:]
    put(bb.PLAN, after.model_copy(update={"cursor": len(after.steps)}))
    root.tick_once()  # nothing left to drop
    assert root.status == Status.FAILURE
    assert get(bb.LAST_FAILURE).code == "replans_exhausted"


def test_check_assembled_reports_the_share_of_the_channel_filled() -> None:
    channel, gasket = straight_estimate()
    put(bb.CHANNEL, channel)
    put(bb.GASKET, gasket)
    root = tree("  check_assembled: {}\n")
    tick_until_done(root)
    assert root.status == Status.SUCCESS and "100%" in root.feedback_message
    half = gasket.centreline.copy()
    half[50:, 1] += 0.05  # the second half lies 5 cm beside the channel
    put(bb.GASKET, gasket.model_copy(update={"centreline": half}))
    root = tree("  check_assembled: {}\n")
    tick_until_done(root)
    failure = get(bb.LAST_FAILURE)
    assert root.status == Status.FAILURE and failure.code == "not_assembled"
    share = int(failure.reason.split("along ")[1].split("%")[0])
    assert 45 <= share <= 55, failure.reason


def trapezoid_estimate() -> bb.ChannelEstimate:
    spec = channel_def("trapezoid")
    pts = spec.sample(400)
    corners = spec.point_at(np.array(spec.corner_fractions()))
    return bb.ChannelEstimate(kind="trapezoid", pose=bb.ChannelPose(x=0, y=0, yaw=0),
                              centreline=pts, length=spec.length, closed=True,
                              rim_height=spec.height, corners=corners)


def test_open_jaws_straddling_a_narrow_channel_body_do_not_count_as_clear() -> None:
    """The trapezoid body (34 mm) fits between the open pads (48 mm): both pads miss the
    body, yet closing them would grip its walls, so the pick is not clear."""
    from bt_gasket.planning import ChannelPath
    from bt_gasket.skills.pick_place import PickPlace

    est = trapezoid_estimate()
    channel = ChannelPath.of(est)
    half = channel_def("trapezoid").body_width / 2
    centre = channel.point(0.1)
    along = channel.tangent(0.1)
    across = np.array([-along[1], along[0]])
    skill = PickPlace()
    assert skill.jaw_clearance(channel, half, centre, across, along) < 0
    beside = centre + across * 0.06  # the whole gripper beside the body: clear
    assert skill.jaw_clearance(channel, half, beside, across, along) > 0


def test_press_seats_the_point_where_the_pick_place_laid_the_gasket() -> None:
    """A pick moved along the rope moves the place point; the press must follow it."""
    from bt_gasket.backends.base import MoveTo
    from bt_gasket.planning import ChannelPath
    from bt_gasket.skills.press import Press

    channel, _ = straight_estimate()
    put(bb.CHANNEL, channel)
    put(bb.PLAN, bb.InsertionPlan(strategy="binary", steps=[
        bb.PickPlace(gasket_s=0.5, channel_s=0.5)], cursor=0))
    path = ChannelPath.of(channel)

    def press_xy() -> np.ndarray:
        move = next(m for m in Press().motions() if isinstance(m, MoveTo))  # above the point
        return np.array([move.pose.x, move.pose.y])

    assert np.allclose(press_xy(), path.point(0.5), atol=1e-6)
    put(bb.LAST_PLACE, bb.PlaceResult(segment=None, channel_s=0.5, channel_u=0.56))
    assert np.allclose(press_xy(), path.point(0.56), atol=1e-6)
    # another step's placement: not this one's
    put(bb.LAST_PLACE, bb.PlaceResult(segment=None, channel_s=0.25, channel_u=0.3))
    assert np.allclose(press_xy(), path.point(0.5), atol=1e-6)


@pytest.mark.parametrize(("dy", "by_depth", "code"), [
    (0.001, True, None),              # seated depth, rope under the jaws: seated
    (0.03, False, "misaligned"),      # seated depth, rope 30 mm away: the jaws met a rim
])
def test_a_press_stopped_at_seated_depth_far_from_the_rope_met_a_rim(
        dy: float, by_depth: bool, code: str | None) -> None:
    """Depth cannot tell a seated rope from a rim (near a corner): vision decides."""
    verdict = check(0.0, dy)
    seat = get(bb.SEATED)
    assert isinstance(seat, bb.SeatCheck) and seat.by_depth is by_depth
    if code is None:
        assert isinstance(verdict, bb.SeatCheck) and verdict.seated
    else:
        assert isinstance(verdict, bb.Failure) and verdict.code == code
        assert "met a rim" in verdict.reason
