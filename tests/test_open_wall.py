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


def test_a_rope_a_pad_and_a_half_off_the_wall_is_picked_only_with_the_tight_margins() -> None:
    channel = Polyline(SPEC.sample(101))
    x = np.linspace(-0.3, 0.3, 61)
    gap = 0.011  # rope surface to the body's side: a pad (8 mm) and 3 mm
    rope = Polyline(np.column_stack([x, np.full_like(x, HALF + ROPE.radius + gap)]))
    with pytest.raises(PickBlocked):
        find_pick(rope, channel, SPEC, 0.5, False, 0.05, SPEC.height, Gripper(yaw_offsets=YAWS))
    tight = Gripper(yaw_offsets=YAWS, wall_margin=0.0015, rope_clearance=0.001)
    pick = find_pick(rope, channel, SPEC, 0.5, False, 0.05, SPEC.height, tight)
    assert pick.s == pytest.approx(0.5)
    # the wall-side pad lies between the rope and the wall, clear of both
    inner_face = HALF + ROPE.radius + gap + pick.offset - tight.jaw_opening / 2
    axis = HALF + ROPE.radius + gap
    assert inner_face <= axis - tight.rope_radius - tight.rope_clearance + 1e-9
    assert inner_face - tight.pad_thickness >= HALF + 0.0015 - 1e-9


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


TIGHT = "wall_margin: 0.0015, rope_clearance: 0.001, yaw_offsets: [0, 30, -30, 55, -55]"


@pytest.mark.twin
def test_roll_off_wall_drags_the_rope_off_so_the_pick_can_be_made() -> None:
    with MujocoBackend("straight", 0, channel_pose=(0.0, 0.0, 0.0), params=PARAMS,
                       gasket_xy=along_the_wall()) as twin:
        result, failure = run(twin, "look_all: {}", f"pick_place: {AT}")
        assert result.status == "FAILURE" and failure is not None
        assert failure.code == bb.FailureCode.WALL_BLOCKED, failure
        before = wall_gap(twin, 15, 26)
        assert before < 0.003
        result, failure = run(twin, "look_all: {}", "pick_place: {gasket_s: 0.5, channel_s: "
                              f"0.5, {TIGHT}}}")
        assert failure is not None and failure.code == bb.FailureCode.WALL_BLOCKED, failure
        gaps = []
        for _ in range(2):  # as the wall_escape subtree does: roll, look, roll again
            result, failure = run(twin, "look_all: {}", f"roll_off_wall: {AT}")
            assert result.status == "SUCCESS", (result.reason, failure)
            gaps.append(wall_gap(twin, 15, 26))
        assert gaps[0] > before + 0.004 and gaps[1] > gaps[0] + 0.002, gaps
        assert gaps[1] > 0.0105  # room for a pad (8 mm) and the tight margins
        # the rope has come to rest: the pick planned on a fresh look finds it there
        result, failure = run(twin, "look_all: {}", "place_press: {gasket_s: 0.5, "
                              f"channel_s: 0.5, low_carry: false, {TIGHT}}}")
        assert result.status == "SUCCESS", (result.reason, failure)
        middle = twin.truth().vertices[18:23, :2]
        assert np.max(np.abs(middle[:, 1])) < 0.006  # in the groove, at the centreline


def along_the_curved_wall(spec_kind: str = "curved") -> np.ndarray:
    """Against the outer side of the curved channel's body (19 mm tall) all along it."""
    spec = channel_def(spec_kind)
    centre = Polyline(spec.sample(201))
    pts, normals = [], []
    for f in np.linspace(0.0, 1.0, 201):
        t = centre.tangent(float(f))
        normals.append(np.array([t[1], -t[0]]))
        pts.append(centre.point(float(f)))
    pts_a, n_a = np.array(pts), np.array(normals)
    outward = 1.0 if np.mean(n_a[:, 1]) > 0 else -1.0  # away from the arc's centre
    line = pts_a + outward * (spec.body_width / 2 + ROPE.radius + 0.001) * n_a
    return resample(line, ROPE.vertices, length=ROPE.length)


@pytest.mark.twin
def test_roll_off_a_tall_wall_keeps_the_pads_off_the_channel_top() -> None:
    """A rope along the curved channel's 19 mm body: pads centred on the rope's axis would land
    on the body's top edge (the 120 N protective stop of the fifth stop's curved dead ends);
    the roll keeps them off it, feels for the rope and moves it away from the wall."""
    spec = channel_def("curved")
    with MujocoBackend("curved", 0, channel_pose=(0.0, 0.0, 0.0), params=PARAMS,
                       gasket_xy=along_the_curved_wall()) as twin:
        centre = Polyline(spec.sample(201))

        def gap() -> float:
            v = twin.truth().vertices[16:25, :2]
            return float(np.min(centre.distances(v))) - spec.body_width / 2 - ROPE.radius

        before = gap()
        result, failure = run(twin, "look_all: {}", f"pick_place: {AT}")
        assert failure is not None and failure.code == bb.FailureCode.WALL_BLOCKED, failure
        result, failure = run(twin, "look_all: {}", f"roll_off_wall: {AT}")
        assert result.status == "SUCCESS", (result.reason, failure)
        # a rope along an arc barely rolls (on the twin about 1.5 mm a roll): the stop is gone,
        # the move is small (docs/recovery.md)
        assert gap() > before + 0.001, (before, gap())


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
        # along the wall no yaw, opening or tight margin clears it: the rope is rolled off
        # twice, then picked and pressed in
        for way in ("pick at another yaw", "pick narrower", "pick tight to the wall"):
            assert "PickBlocked" in said[way], said
        assert said["roll_off_wall"].startswith("dragged the rope 40 mm off the wall"), said
        assert said["pick after rolling"].startswith("placed and pressed"), said
        assert said["relay"] == "", said  # the last way out was not needed
