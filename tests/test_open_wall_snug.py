"""A rope snug along the wall its whole length (issue 16): the curved channel's inner side.

Held-out curved seeds 412 and 413 ended there: every point of the rope against the wall, no
yaw, opening or margin finds a pick, the rolls barely move a rope bent along an arc and the
re-lay needs a pick too. The scene is built for it on the default twin (the fine rope); the
shipped skills run through the tree loader and the executive, judged by the twin's truth.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import py_trees
import pytest

from bt_gasket import blackboard as bb
from bt_gasket.backends.mujoco import MujocoBackend
from bt_gasket.backends.mujoco.params import TwinParams
from bt_gasket.executive import RunResult, run_tree
from bt_gasket.geometry.channels import channel_def
from bt_gasket.geometry.paths import Polyline, resample
from bt_gasket.tree import load_tree_string

TREES = Path(__file__).resolve().parent.parent / "trees"
SPEC = channel_def("curved")
CENTRE = Polyline(SPEC.sample(201))
ROPE = TwinParams().rope
TIGHT = "wall_margin: 0.0015, rope_clearance: 0.001, yaw_offsets: [0, 30, -30, 55, -55]"
AT = "gasket_s: 0.5, channel_s: 0.5"


def snug_along_the_inner_wall() -> np.ndarray:
    """The rope 1 mm off the curved body's inner (concave) side all along it; the rope is
    longer than that arc, so its ends run straight on a little past the channel's ends."""
    fractions = np.linspace(0.0, 1.0, 201)
    points = np.array([CENTRE.point(float(f)) for f in fractions])
    tangents = np.array([CENTRE.tangent(float(f)) for f in fractions])
    normals = np.column_stack([-tangents[:, 1], tangents[:, 0]])
    chord_mid = (points[0] + points[-1]) / 2
    inward = 1.0 if float(np.dot(chord_mid - points[100], normals[100])) > 0 else -1.0
    line = points + inward * (SPEC.body_width / 2 + ROPE.radius + 0.001) * normals
    extra = (ROPE.length - Polyline(line).length) / 2
    assert extra > 0  # the rope's ends pass the channel's ends
    line = np.vstack([line[0] - extra * tangents[0], line, line[-1] + extra * tangents[-1]])
    return resample(line, ROPE.vertices)


def run(twin: MujocoBackend, *children: str) -> tuple[RunResult, bb.Failure | None, dict]:
    body = "".join(f"\n      - {c}" for c in children)
    root = load_tree_string(f"version: 1\ninclude: [common.yaml]\nroot:\n  sequence:\n"
                            f"    children:{body}\n", base=str(TREES))
    result = run_tree(root, twin, time_limit=120.0)
    said = {n.name: n.feedback_message for n in root.iterate()}
    return result, py_trees.blackboard.Blackboard.storage.get(bb.LAST_FAILURE), said


def middle_gap(twin: MujocoBackend) -> float:
    """Least distance, m, from the surface of the rope's middle fifth to the body's side."""
    v = twin.truth().vertices[:, :2]
    n = len(v)
    middle = v[2 * n // 5: 3 * n // 5]
    return float(np.min(CENTRE.distances(middle))) - SPEC.body_width / 2 - ROPE.radius


@pytest.mark.twin
def test_a_rope_snug_along_the_inner_wall_is_slid_out_by_its_end_and_then_picked() -> None:
    with MujocoBackend("curved", 0, channel_pose=(0.0, 0.0, 0.0),
                       gasket_xy=snug_along_the_inner_wall()) as twin:
        assert middle_gap(twin) < 0.002
        # the gentler ways out find no pick: tight margins, every yaw, nowhere along
        result, failure, _ = run(twin, "look_all: {}",
                                 f"place_press: {{{AT}, low_carry: false, {TIGHT}}}")
        assert failure is not None and failure.code == bb.FailureCode.WALL_BLOCKED, failure
        result, failure, said = run(twin, "look_all: {}", f"drag_along: {{{AT}}}")
        assert result.status == "SUCCESS", (result.reason, failure)
        assert said["drag_along"].startswith("slid the rope 150 mm along the channel"), said
        # taut, the rope has taken the chord: its middle fifth 9 mm and more off the wall
        # (before: under 2 mm), room for the tight pick within its 80 mm search
        assert middle_gap(twin) > 0.007
        start = twin.truth().vertices[0, :2]
        assert CENTRE.nearest(start)[0] == pytest.approx(0.0)  # the pulled end: past the end
        result, failure, said = run(twin, "look_all: {}",
                                    f"place_press: {{{AT}, low_carry: false, {TIGHT}}}")
        assert result.status == "SUCCESS", (result.reason, failure)
        assert said["place_press"].startswith("placed and pressed"), said


@pytest.mark.twin
def test_the_shipped_pick_subtree_slides_a_snug_rope_out_when_the_others_fail() -> None:
    """The whole wall_escape chain on the scene: every earlier way out fails there, the slide
    is the one that makes the pick (on main's tree, without it, the pick subtree fails)."""
    with MujocoBackend("curved", 0, channel_pose=(0.0, 0.0, 0.0),
                       gasket_xy=snug_along_the_inner_wall()) as twin:
        result, failure, said = run(twin, "look_all: {}", "plan: {strategy: binary}",
                                    "pick: {}")
        assert result.status == "SUCCESS", (result.reason, failure)
        for way in ("pick at another yaw", "pick narrower", "pick tight to the wall"):
            assert "PickBlocked" in said[way], said
        assert "PickBlocked" in said["pick after rolling"], said
        assert said["drag_along"].startswith("slid the rope"), said
        assert said["pick after sliding"].startswith("placed and pressed"), said
        seated = twin.truth().vertices[:, :2]  # binary's first step: the middle, pressed in
        n = len(seated)
        assert float(np.min(CENTRE.distances(seated[n // 2 - 2: n // 2 + 3]))) < 0.006


AT_END = "gasket_s: 0.045, channel_s: 0.0"  # 30 mm from the rope's end, at the channel's end


def lateral(twin: MujocoBackend, first: int, last: int) -> np.ndarray:
    """Distances, m, of the rope's vertices first..last-1 from the channel's centre line."""
    return CENTRE.distances(twin.truth().vertices[first:last, :2])


@pytest.mark.twin
def test_a_snug_rope_wanted_at_its_very_end_is_slid_just_past_the_channel_end_and_seated() -> None:
    """The wanted point lies between the jaws and the pulled end: the slide pushes it, so it
    stops just past the channel's end (a full 150 mm slide laid it on the mouth, 9-20 mm off
    the centre line, held-out curved 413's tail)."""
    with MujocoBackend("curved", 0, channel_pose=(0.0, 0.0, 0.0),
                       gasket_xy=snug_along_the_inner_wall()) as twin:
        result, failure, _ = run(twin, "look_all: {}",
                                 f"place_press: {{{AT_END}, low_carry: false, {TIGHT}}}")
        assert failure is not None and failure.code == bb.FailureCode.WALL_BLOCKED, failure
        result, failure, said = run(twin, "look_all: {}", f"drag_along: {{{AT_END}}}")
        assert result.status == "SUCCESS", (result.reason, failure)
        slid_mm = float(said["drag_along"].split()[3])
        assert 35 <= slid_mm <= 50, said  # to 30 mm past the channel's end, not 150 mm
        result, failure, said = run(twin, "look_all: {}",
                                    f"place_press: {{{AT_END}, low_carry: false, {TIGHT}}}")
        assert result.status == "SUCCESS", (result.reason, failure)
        assert said["place_press"].startswith("placed and pressed"), said
        n = len(twin.truth().vertices)  # the wanted stretch (s 0.04-0.07) lies in the channel
        first = round(0.04 * (n - 1))
        assert float(np.max(lateral(twin, first, first + 3))) < 0.003


@pytest.mark.twin
def test_the_pick_subtree_does_not_slide_again_where_a_slide_was_in_vain() -> None:
    """The run's memory bounds the slides: where one already left the pick wall-blocked, the
    slide is skipped and the pick subtree fails with the wall's reason (no time-limit tail)."""
    with MujocoBackend("curved", 0, channel_pose=(0.0, 0.0, 0.0),
                       gasket_xy=snug_along_the_inner_wall()) as twin:
        result, failure, said = run(
            twin, "look_all: {}", "plan: {strategy: binary}",
            f"failure_is_success: {{child: {{place_press: {{low_carry: false, {TIGHT}}}}}}}",
            "failure_is_success: {child: {note_in_vain: {name: note, what: drag}}}",
            "pick: {}")
        assert result.status == "FAILURE", result.reason
        assert failure is not None and failure.code == bb.FailureCode.WALL_BLOCKED, failure
        assert said["slid in vain here"].startswith("drag failed 0 mm from here"), said
        assert said["note"].startswith("drag in vain at s"), said
        assert not said.get("drag_along"), said  # never ticked
