"""Ways out of a wall (issue 16): a rope lying against the channel wall, on scenes built for it.

The geometry tests take the grasp module's public functions; the twin tests run the shipped
skills through the tree loader and the executive on a twin whose rope is laid against the
straight channel's wall, and judge by the twin's ground truth.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import py_trees
import pytest

from bt_gasket import blackboard as bb
from bt_gasket.backends.mujoco import MujocoBackend
from bt_gasket.backends.mujoco.params import TwinParams, with_overrides
from bt_gasket.executive import RunResult, run_tree
from bt_gasket.geometry.channels import channel_def
from bt_gasket.geometry.paths import Polyline, resample
from bt_gasket.planning.grasp import Gripper, PickBlocked, away_from_wall, find_pick
from bt_gasket.tree import load_tree_string

TREES = Path(__file__).resolve().parent.parent / "trees"
SPEC = channel_def("straight")
HALF = SPEC.body_width / 2
# The wall scenes were built and checked on the 41-vertex elastic rope (the default before
# issue 12; its vertex indices below name stretches of it), so they keep it.
PARAMS = with_overrides(TwinParams(), {"rope.vertices": 41, "rope.young": 1.0e6,
                                       "rope.yield_curvature": 0.0})
ROPE = PARAMS.rope
YAWS = tuple(math.radians(y) for y in (0, 30, -30, 55, -55))


def rope_at_angle(angle_deg: float, axis_gap: float) -> Polyline:
    """A straight rope at angle_deg to the channel's wall whose axis passes axis_gap (m) from
    the body's side at x = 0 (only that point is picked: the search may not move along)."""
    a = math.radians(angle_deg)
    t = np.linspace(-0.3, 0.3, 121)
    return Polyline(np.column_stack([t * math.cos(a), HALF + axis_gap + t * math.sin(a)]))


def test_a_rope_meeting_the_wall_at_an_angle_is_picked_with_the_jaws_turned() -> None:
    channel = Polyline(SPEC.sample(101))
    rope = rope_at_angle(35, 0.021)
    s = 0.5
    across = Gripper(max_pick_shift=0.0)
    with pytest.raises(PickBlocked, match="open jaws clear the channel wall"):
        find_pick(rope, channel, SPEC, s, False, 0.05, SPEC.height, across)
    pick = find_pick(rope, channel, SPEC, s, False, 0.05, SPEC.height,
                     Gripper(max_pick_shift=0.0, yaw_offsets=YAWS))
    assert pick.s == pytest.approx(s) and abs(pick.yaw_offset) > math.radians(20)
    assert "jaws turned" in pick.note
    # a narrower opening picks nearer the rope's axis (the offset only has to clear the wall)
    narrow = find_pick(rope, channel, SPEC, s, False, 0.05, SPEC.height,
                       Gripper(max_pick_shift=0.0, yaw_offsets=YAWS, jaw_opening=0.03))
    assert abs(narrow.offset) <= abs(pick.offset)


def test_a_rope_along_the_wall_has_no_pick_at_any_yaw_and_points_away() -> None:
    channel = Polyline(SPEC.sample(101))
    x = np.linspace(-0.3, 0.3, 61)
    rope = Polyline(np.column_stack([x, np.full_like(x, HALF + ROPE.radius + 0.001)]))
    with pytest.raises(PickBlocked):
        find_pick(rope, channel, SPEC, 0.5, False, 0.05, SPEC.height,
                  Gripper(yaw_offsets=YAWS, jaw_opening=0.03))
    _xy, away, gap = away_from_wall(rope, channel, SPEC, 0.5, False)
    assert away == pytest.approx([0.0, 1.0], abs=1e-6)
    assert gap == pytest.approx(0.001, abs=2e-4)


# --- on the twin ---------------------------------------------------------------------------

def along_the_wall() -> np.ndarray:
    x = np.linspace(-ROPE.length / 2, ROPE.length / 2, ROPE.vertices)
    return np.column_stack([x, np.full_like(x, HALF + ROPE.radius + 0.001)])


def along_the_wall_then_away() -> np.ndarray:
    """Against the wall over the middle 220 mm, then leaving it at 31 degrees."""
    x = np.linspace(-0.30, 0.30, 400)
    y = HALF + ROPE.radius + 0.001 + 0.6 * np.maximum(np.abs(x) - 0.11, 0.0)
    return resample(np.column_stack([x, y]), ROPE.vertices, length=ROPE.length)


def run(twin: MujocoBackend, *children: str) -> tuple[RunResult, bb.Failure | None]:
    body = "".join(f"\n      - {c}" for c in children)
    root = load_tree_string(f"version: 1\ninclude: [common.yaml]\nroot:\n  sequence:\n"
                            f"    children:{body}\n", base=str(TREES))
    result = run_tree(root, twin, time_limit=120.0)
    return result, py_trees.blackboard.Blackboard.storage.get(bb.LAST_FAILURE)


def wall_gap(twin: MujocoBackend, lo: int, hi: int) -> float:
    """Least distance, m, from the rope's surface (vertices lo..hi) to the body's side."""
    y = twin.truth().vertices[lo:hi, 1]
    return float(np.min(y)) - HALF - ROPE.radius


AT = "{gasket_s: 0.5, channel_s: 0.5}"


@pytest.mark.twin
def test_roll_off_wall_drags_the_rope_off_so_the_pick_can_be_made() -> None:
    with MujocoBackend("straight", 0, channel_pose=(0.0, 0.0, 0.0), params=PARAMS,
                       gasket_xy=along_the_wall()) as twin:
        result, failure = run(twin, "look_all: {}", f"pick_place: {AT}")
        assert result.status == "FAILURE" and failure is not None
        assert failure.code == bb.FailureCode.WALL_BLOCKED, failure
        assert wall_gap(twin, 15, 26) < 0.003
        result, failure = run(twin, "look_all: {}", f"roll_off_wall: {AT}")
        assert result.status == "SUCCESS", (result.reason, failure)
        assert wall_gap(twin, 15, 26) > 0.015  # room for a pad (8 mm) and the margin
        result, failure = run(twin, "look_all: {}", f"pick_place: {AT}")
        assert result.status == "SUCCESS", (result.reason, failure)


@pytest.mark.twin
def test_relay_picks_further_along_and_the_point_is_then_placed() -> None:
    with MujocoBackend("straight", 0, channel_pose=(0.0, 0.0, 0.0), params=PARAMS,
                       gasket_xy=along_the_wall_then_away()) as twin:
        result, failure = run(twin, "look_all: {}", f"pick_place: {AT}")
        assert failure is not None and failure.code == bb.FailureCode.WALL_BLOCKED, failure
        result, failure = run(twin, "look_all: {}", f"relay: {AT}", "look: {}",
                              f"pick_place: {AT}", "press: {channel_s: 0.5}")
        assert result.status == "SUCCESS", (result.reason, failure)
        middle = twin.truth().vertices[18:23, :2]
        assert np.max(np.abs(middle[:, 1])) < 0.006  # in the groove, at the centreline


@pytest.mark.twin
def test_the_shipped_pick_subtree_takes_a_way_out_of_the_wall() -> None:
    with MujocoBackend("straight", 0, channel_pose=(0.0, 0.0, 0.0), params=PARAMS,
                       gasket_xy=along_the_wall()) as twin:
        root = load_tree_string(
            "version: 1\ninclude: [common.yaml]\nroot:\n  sequence:\n    children:\n"
            "      - look_all: {}\n      - plan: {strategy: binary}\n      - pick: {}\n",
            base=str(TREES))
        result = run_tree(root, twin, time_limit=120.0)
        assert result.status == "SUCCESS", result.reason
        said = {n.name: n.feedback_message for n in root.iterate()}
        # along the wall no yaw or opening clears it: the rope is rolled off, then picked
        assert "PickBlocked" in said["pick at another yaw"], said
        assert "PickBlocked" in said["pick narrower"], said
        assert said["roll_off_wall"] == "dragged the rope 40 mm off the wall", said
        assert said["relay"] == "", said  # the last way out was not needed
