"""Shorter recovery tails on the open channels (issue 16), each on a scene built for it.

The slow curved trials of the seventh stop's held-out table spent their time repeating a fix
that failed the same way at the same place; one of them (curved 307) pressed a seated end
again and again because the vision check looked past the channel's end. The press after a
placement keeps the jaws off that end as well (a rope end lies under half of them at most).
"""

from __future__ import annotations

import numpy as np
import py_trees
import pytest
from py_trees.common import Status

from bt_gasket import blackboard as bb
from bt_gasket.backends.base import MoveTo
from bt_gasket.geometry.channels import channel_def
from bt_gasket.planning import ChannelPath
from bt_gasket.skills.press import Press
from bt_gasket.tree import load_tree_string

SPEC = channel_def("straight")


@pytest.fixture(autouse=True)
def clean_blackboard():
    py_trees.blackboard.Blackboard.storage.clear()
    yield
    py_trees.blackboard.Blackboard.storage.clear()


def put(key: str, value: object) -> None:
    py_trees.blackboard.Blackboard.set(key, value)


def channel() -> bb.ChannelEstimate:
    pts = SPEC.sample(201)
    return bb.ChannelEstimate(kind="straight", pose=bb.ChannelPose(x=0, y=0, yaw=0),
                              centreline=pts, length=SPEC.length, closed=False,
                              rim_height=SPEC.height, endpoints=pts[[0, -1]])


def gasket_from(start: float, dy: float = 0.0) -> bb.GasketEstimate:
    """A perceived gasket along the channel from `start` m in from its first end to its
    other end, dy m to the side."""
    pts = SPEC.sample(201)
    keep = pts[np.linalg.norm(pts - pts[0], axis=1) >= start] + np.array([0.0, dy])
    length = float(np.sum(np.linalg.norm(np.diff(keep, axis=0), axis=1)))
    return bb.GasketEstimate(centreline=keep, endpoints=keep[[0, -1]], length=length)


def check_at(channel_s: float) -> Status:
    est = channel()
    path = ChannelPath.of(est)
    put(bb.LAST_PRESS, bb.PressResult(channel_u=path.u(channel_s), segment=None,
                                      channel_s=channel_s, rim_height=est.rim_height,
                                      reached=True, contact_z=est.rim_height - 0.0005))
    root = load_tree_string("version: 1\nroot:\n  check_seated: {}\n", file="<test>")
    root.tick_once()
    return root.status


@pytest.mark.parametrize(("start", "dy", "seated"), [
    (0.011, 0.0, True),    # the rope's cut end 11 mm short of the end wall: seated
    (0.040, 0.0, False),   # 40 mm short: nothing under the checked point
    (0.011, 0.009, False),  # seated depth but 9 mm to the side: not in the channel
])
def test_a_press_near_the_channel_end_is_judged_on_the_channel_not_past_its_end(
        start: float, dy: float, seated: bool) -> None:
    """A press 16 mm in from the end (the press's end clearance) at seated depth: the
    vision check's span stops at end_margin from the end, so a rope a little short of the
    end wall passes, and one that is really not there still fails."""
    put(bb.CHANNEL, channel())
    put(bb.GASKET, gasket_from(start, dy))
    status = check_at(0.016 / SPEC.length)
    assert status == (Status.SUCCESS if seated else Status.FAILURE)
    failure = py_trees.blackboard.Blackboard.storage.get(bb.LAST_FAILURE)
    if not seated:
        assert failure is not None and failure.code == bb.FailureCode.MISALIGNED


def test_the_press_after_a_placement_at_the_end_keeps_the_jaws_off_the_end_wall() -> None:
    """A pick-place at s=0 lays the rope's end at the channel's end; the press that seats
    it comes down 16 mm in (the 24 mm jaws then lie over the rope, not past the end)."""
    est = channel()
    put(bb.CHANNEL, est)
    put(bb.PLAN, bb.InsertionPlan(strategy="binary", steps=[
        bb.PickPlace(gasket_s=0.0, channel_s=0.0)], cursor=0))
    put(bb.LAST_PLACE, bb.PlaceResult(segment=None, channel_s=0.0, channel_u=0.0))
    path = ChannelPath.of(est)
    move = next(m for m in Press().motions() if isinstance(m, MoveTo))
    xy = np.array([move.pose.x, move.pose.y])
    assert np.linalg.norm(xy - path.point(0.0)) == pytest.approx(0.016, abs=5e-4)
    # a placement that moved along the rope, away from the end, is still followed
    put(bb.LAST_PLACE, bb.PlaceResult(segment=None, channel_s=0.0, channel_u=0.05))
    move = next(m for m in Press().motions() if isinstance(m, MoveTo))
    assert np.allclose([move.pose.x, move.pose.y], path.point(0.05), atol=1e-6)

