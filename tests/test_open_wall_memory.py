"""A wall escape that learns within the run (issue 16): near a place where rolls left a pick
wall-blocked, the re-lay goes before them; anywhere else the rolls are still tried first.

The twin test runs the shipped `pick` subtree (and its `wall_escape`) twice at one point in
one run on a rope laid along the curved channel's outer wall, where a roll barely moves it,
then asks the condition at the plan's next point; the
condition tests tick `tried_in_vain` / `note_in_vain` from the tree loader on a blackboard
set up for them.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import py_trees
import pytest

from bt_gasket import blackboard as bb
from bt_gasket.backends.mujoco import MujocoBackend
from bt_gasket.backends.mujoco.params import TwinParams, with_overrides
from bt_gasket.errors import TreeError
from bt_gasket.executive import run_tree
from bt_gasket.geometry.channels import channel_def
from bt_gasket.geometry.paths import Polyline, resample
from bt_gasket.tree import load_tree_string

TREES = Path(__file__).resolve().parent.parent / "trees"
# the wall scenes of tests/test_open_wall.py: the 41-vertex elastic rope
PARAMS = with_overrides(TwinParams(), {"rope.vertices": 41, "rope.young": 1.0e6,
                                       "rope.yield_curvature": 0.0})
ROPE = PARAMS.rope


def along_the_curved_wall() -> np.ndarray:
    """Against the outer side of the curved channel's body all along it (1 mm off it)."""
    spec = channel_def("curved")
    centre = Polyline(spec.sample(201))
    f = np.linspace(0.0, 1.0, 201)
    pts = np.array([centre.point(float(x)) for x in f])
    tangents = np.array([centre.tangent(float(x)) for x in f])
    normals = np.column_stack([tangents[:, 1], -tangents[:, 0]])
    outward = 1.0 if np.mean(normals[:, 1]) > 0 else -1.0  # away from the arc's centre
    line = pts + outward * (spec.body_width / 2 + ROPE.radius + 0.001) * normals
    return resample(line, ROPE.vertices, length=ROPE.length)


def said(node: py_trees.behaviour.Behaviour) -> dict[str, str]:
    return {n.name: n.feedback_message for n in node.iterate()}


@pytest.mark.twin
def test_where_rolls_failed_the_relay_goes_first_and_far_away_the_rolls_still_do() -> None:
    tree = ("version: 1\ninclude: [common.yaml]\nroot:\n  sequence:\n    children:\n"
            "      - look_all: {}\n      - plan: {strategy: binary}\n"
            "      - failure_is_success: {name: first, child: {pick: {}}}\n"
            "      - failure_is_success: {name: again here, child: {pick: {}}}\n"
            "      - next_step: {}\n"
            "      - inverter: {name: far away, child: {tried_in_vain: {what: roll}}}\n")
    root = load_tree_string(tree, base=str(TREES))
    with MujocoBackend("curved", 0, channel_pose=(0.0, 0.0, 0.0), params=PARAMS,
                       gasket_xy=along_the_curved_wall()) as twin:
        result = run_tree(root, twin, time_limit=400.0)
    assert result.status == "SUCCESS", result.reason
    first, here, far = (next(n for n in root.iterate() if n.name == name)
                        for name in ("first", "again here", "far away"))
    # the plan's first point (s 1/2) is blocked by the wall: the rolls run first, the pick
    # after them is still blocked, and the run notes it
    one = said(first)
    assert "PickBlocked" in one["pick tight to the wall"], one
    assert one["tried_in_vain"].startswith("roll not yet failed near"), one
    assert one["re-lay first"] == "", one
    assert one["roll_off_wall"].startswith("dragged the rope"), one
    assert "PickBlocked" in one["pick after rolling"], one
    assert one["note_in_vain"].startswith("roll in vain at s"), one
    # the same point again: the re-lay goes first (here it cannot pick either, so the rolls,
    # the only move left that changes the rope, still follow)
    two = said(here)
    assert "PickBlocked" in two["pick tight to the wall"], two
    assert two["tried_in_vain"].startswith("roll failed 0 mm from here"), two
    assert two["re-lay first"] != "", two
    assert two["roll_off_wall"].startswith("dragged the rope"), two
    # the next point (s 1/4, a quarter of the channel away) is not where the rolls failed,
    # so there the rolls keep their place before the re-lay (at s 1/4 this rope is then
    # picked tight to the wall, before either is needed)
    assert far.status == py_trees.common.Status.SUCCESS
    assert far.children[0].feedback_message.startswith("roll not yet failed near"), far


# --- the condition and the note on their own -------------------------------------------------

def board(kind: str, channel_s: float, code: bb.FailureCode) -> None:
    """A blackboard with a perceived channel of kind at its definition's pose, a one-press
    plan at channel_s and a latest failure of code."""
    spec = channel_def(kind)
    centre = spec.sample(201)
    length = float(np.sum(np.linalg.norm(np.diff(centre, axis=0), axis=1)))
    channel = bb.ChannelEstimate(kind=kind, pose=bb.ChannelPose(x=0.0, y=0.0, yaw=0.0),
                                 centreline=centre, length=length, closed=False,
                                 rim_height=spec.height, endpoints=centre[[0, -1]])
    plan = bb.InsertionPlan(strategy="binary", steps=[bb.Press(channel_s=channel_s)])
    py_trees.blackboard.Blackboard.clear()
    client = py_trees.blackboard.Client(name="test")
    for key, value in ((bb.CHANNEL, channel), (bb.PLAN, plan),
                       (bb.LAST_FAILURE, bb.Failure(skill="pick", reason="x", code=code))):
        client.register_key(key, access=py_trees.common.Access.WRITE)
        client.set(key, value)


def tick(text: str) -> py_trees.common.Status:
    root = load_tree_string(f"version: 1\nroot:\n  {text}\n")
    root.tick_once()
    return root.status


def test_a_note_counts_only_for_its_way_out_and_its_codes_and_within_its_distance() -> None:
    s = py_trees.common.Status
    length = channel_def("straight").length
    board("straight", 0.5, bb.FailureCode.GRASP_MISSED)
    assert tick("note_in_vain: {what: roll}") == s.FAILURE  # always: the way out failed
    assert tick("tried_in_vain: {what: roll}") == s.FAILURE  # a missed grasp is not in vain
    board("straight", 0.5, bb.FailureCode.WALL_BLOCKED)
    assert tick("note_in_vain: {what: roll}") == s.FAILURE
    assert tick("tried_in_vain: {what: roll}") == s.SUCCESS
    assert tick("tried_in_vain: {what: relay}") == s.FAILURE
    # 3 cm along the channel is the same place at within 0.04, not at 0.02
    plan = py_trees.blackboard.Blackboard.storage[bb.PLAN]
    plan.steps = [bb.Press(channel_s=0.5 + 0.03 / length)]
    assert tick("tried_in_vain: {what: roll, within: 0.04}") == s.SUCCESS
    assert tick("tried_in_vain: {what: roll, within: 0.02}") == s.FAILURE


def test_a_mistyped_code_is_a_load_error_naming_the_nearest() -> None:
    with pytest.raises(TreeError, match="did you mean wall_blocked"):
        load_tree_string("version: 1\nroot:\n  note_in_vain: {what: roll, code: wall_blokced}\n")
