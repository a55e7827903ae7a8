"""Targets inside the workspace box (issue 16): a rope pushed past the box's edge, on scenes
built for it.

The overhead camera sees about 30 mm past the box's far edge (y 0.35 m), so a rope pushed
there is perceived but cannot be picked where it lies. The geometry tests take the grasp
module's and the box's public functions; the twin test runs the shipped pick-place through the
tree loader and the executive, on a twin whose backend refuses any target outside the box.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import py_trees
import pytest

from bt_gasket import blackboard as bb
from bt_gasket.backends.mujoco import MujocoBackend
from bt_gasket.executive import run_tree
from bt_gasket.geometry.channels import channel_def
from bt_gasket.geometry.frames import Pose2D
from bt_gasket.geometry.paths import Polyline, resample
from bt_gasket.geometry.workspace import WORKSPACE
from bt_gasket.planning.grasp import Gripper, PickOutOfBox, find_pick
from bt_gasket.tree import load_tree_string

TREES = Path(__file__).resolve().parent.parent / "trees"
SPEC = channel_def("straight")
CHANNEL_Y = 0.20  # the channel along x, its far side 34 mm nearer than the rope's middle
PAST = 0.365  # m: the rope's ends lie here, 15 mm past the box's edge, in the camera's view


def rope_past_the_edge(length: float = SPEC.length, end: float = 0.06) -> np.ndarray:
    """A rope whose last `end` metres at both ends lie along y = PAST, past the box's far
    edge; between them it comes down to y 0.28 (both ends alike, as perception may order
    the gasket either way round)."""
    dx, dy = 0.10, PAST - 0.28
    flat = length - 2 * end - 2 * float(np.hypot(dx, dy))
    x0 = -(2 * end + 2 * dx + flat) / 2
    xs = [x0, x0 + end, x0 + end + dx, x0 + end + dx + flat, x0 + 2 * end + 2 * dx + flat]
    ys = [PAST, PAST, 0.28, 0.28, PAST]
    pts = np.column_stack([xs, ys])
    pts = np.vstack([pts[:4], [xs[3] + dx, PAST], pts[4:]])
    return resample(pts, 121, length=length)


def test_a_pick_past_the_box_edge_moves_along_the_gasket_to_the_nearest_point_inside() -> None:
    channel = Polyline(SPEC.sample(101, Pose2D(0.0, CHANNEL_Y, 0.0)))
    rope = Polyline(rope_past_the_edge())
    g = 0.048 / rope.length  # 48 mm from the end: 12 mm short of where the rope leaves y 0.365
    margin = 0.03 / rope.length
    # without the box the pick stays where the rope lies, past the edge
    blind = find_pick(rope, channel, SPEC, g, False, margin, SPEC.height, Gripper())
    assert blind.s == pytest.approx(g) and rope.point(blind.s)[1] > WORKSPACE.ymax
    pick = find_pick(rope, channel, SPEC, g, False, margin, SPEC.height, Gripper(), WORKSPACE)
    xy = rope.point(pick.s) + pick.offset * np.array([0.0, 1.0])
    assert xy[1] <= WORKSPACE.ymax - Gripper().edge_margin + 1e-9
    # the nearest point inside: the rope leaves the edge about 17 mm after it turns down
    assert 0.012 < (pick.s - g) * rope.length < 0.045, pick
    assert "inside the workspace box" in pick.note, pick.note


def test_a_rope_past_the_edge_all_along_the_search_is_out_of_the_box_not_walled() -> None:
    channel = Polyline(SPEC.sample(101, Pose2D(0.0, CHANNEL_Y, 0.0)))
    x = np.linspace(-0.3, 0.3, 61)
    rope = Polyline(np.column_stack([x, np.full_like(x, PAST)]))
    with pytest.raises(PickOutOfBox, match=r"inside the workspace box: the gasket lies at "
                       r"\(-?0\.\d{4}, 0\.3650\) m"):
        find_pick(rope, channel, SPEC, 0.5, False, 0.05, SPEC.height, Gripper(), WORKSPACE)


def test_an_offset_target_past_the_edge_is_pulled_back_along_its_own_direction() -> None:
    start, target = np.array([0.10, 0.33]), np.array([0.13, 0.37])
    inside = WORKSPACE.pulled_in(start, target, margin=0.002)
    assert inside is not None
    assert inside[1] == pytest.approx(WORKSPACE.ymax - 0.002)
    # on the segment from start to target, only the millimetres past the edge lost
    d, e = target - start, inside - start
    assert abs(d[0] * e[1] - d[1] * e[0]) < 1e-12 and 0 < e @ d < d @ d
    assert WORKSPACE.pulled_in(start, np.array([0.12, 0.34])) == pytest.approx([0.12, 0.34])
    assert WORKSPACE.pulled_in(np.array([0.1, 0.36]), target) is None


@pytest.mark.twin
def test_the_pick_place_picks_inside_the_box_where_the_rope_runs_past_its_edge() -> None:
    with MujocoBackend("straight", 0, channel_pose=(0.0, CHANNEL_Y, 0.0),
                       gasket_xy=rope_past_the_edge()) as twin:
        ends = twin.truth().vertices[[0, -1], 1]
        assert np.all(ends > WORKSPACE.ymax + 0.01), ends  # the scene: both ends past the edge
        root = load_tree_string(
            # a look that accepts the gasket partly out of view (look_all would first bring it
            # into view: the scene is a rope the robot must pick past the box's edge)
            "version: 1\ninclude: [common.yaml]\nroot:\n  sequence:\n    children:\n"
            "      - home: {}\n      - perceive: {min_visible: 0.6}\n"
            "      - pick_place: {gasket_s: 0.07, channel_s: 0.07}\n",
            base=str(TREES))
        result = run_tree(root, twin, time_limit=120.0)
        failure = py_trees.blackboard.Blackboard.storage.get(bb.LAST_FAILURE)
        assert result.status == "SUCCESS", (result.reason, failure)
        placed = py_trees.blackboard.Blackboard.storage[bb.LAST_PLACE]
        # the pick moved along the gasket into the box, and the place point with it
        assert placed.channel_u > 0.07 + 0.003 / SPEC.length, placed
        # the rope was carried: a stretch of it now lies over the channel near that point
        channel = Polyline(SPEC.sample(201, Pose2D(0.0, CHANNEL_Y, 0.0)))
        target = channel.point(placed.channel_u)
        v = twin.truth().vertices[:, :2]
        assert float(np.min(np.linalg.norm(v - target, axis=1))) < 0.01


@pytest.mark.twin
def test_a_channel_point_past_the_box_edge_fails_out_of_reach_before_any_motion() -> None:
    """A channel along y whose far end lies 17 mm past the box's edge (in the camera's view):
    the pick-place onto that end fails with out_of_reach and sends nothing; onto the other
    end, it is made."""
    yaw = np.pi / 2
    centre_y = WORKSPACE.ymax + 0.0165 - SPEC.length / 2
    y = np.linspace(-0.31, 0.34, 121)
    rope = resample(np.column_stack([-0.16 + 0.02 * (y - y[0]), y]), 121, length=SPEC.length)
    with MujocoBackend("straight", 0, channel_pose=(0.0, centre_y, yaw), gasket_xy=rope) as twin:
        ends = SPEC.sample(2, Pose2D(0.0, centre_y, yaw))
        assert max(ends[:, 1]) > WORKSPACE.ymax + 0.01  # the scene: one end past the edge
        outcomes = {}
        for c in (0.02, 0.98):  # perception orders the channel either way round
            root = load_tree_string(
                "version: 1\ninclude: [common.yaml]\nroot:\n  sequence:\n    children:\n"
                f"      - look_all: {{}}\n      - pick_place: {{gasket_s: 0.5, channel_s: {c}}}\n",
                base=str(TREES))
            result = run_tree(root, twin, time_limit=120.0)
            failure = py_trees.blackboard.Blackboard.storage.get(bb.LAST_FAILURE)
            outcomes[c] = (result.status, failure)
        failed = [f for status, f in outcomes.values() if status == "FAILURE"]
        assert len(failed) == 1, outcomes
        failure = failed[0]
        assert failure is not None and failure.code == bb.FailureCode.OUT_OF_REACH, failure
        # refused by the plan's geometry, not by the robot's box check
        assert failure.reason.startswith("target: PlaceOutOfBox"), failure.reason
        assert "SafetyLimitError" not in failure.reason
