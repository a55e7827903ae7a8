"""Corner skills on the twin, through the tree loader: place_press at a corner of a gasket
laid in the trapezoid, the corner check with its bounded recovery, and the closed tree's first
seconds on the trapezoid and the filleted rectangle through `bt-gasket run`.

The 41-vertex elastic rope (the twin's default before issue 12) for speed: each test is a few
seconds to half a minute of twin time. The whole trees on the fine rope are measured in
docs/results.md, not here.
"""

from __future__ import annotations

import dataclasses
import re
from pathlib import Path

import numpy as np
import py_trees
import pytest

from bt_gasket import blackboard as bb
from bt_gasket.backends.mujoco import MujocoBackend
from bt_gasket.backends.mujoco.params import TwinParams, with_overrides
from bt_gasket.backends.mujoco.sampling import along_channel
from bt_gasket.cli import main
from bt_gasket.executive import run_tree
from bt_gasket.geometry.channels import INCH, Pose2D, channel_def
from bt_gasket.tree import load_tree_string

pytestmark = pytest.mark.twin
POSE = Pose2D(0.0, -0.05, 0.1)  # in view of the camera
ROPE = 0.55  # m: shorter than the 673 mm perimeter, so perception sees both ends
# The scene was built and checked on the 41-vertex elastic rope (the default before issue 12)
# between stiff walls (the default before the fifth stop; laid_scene sets them).
COARSE = {"rope.vertices": 41, "rope.young": 1.0e6, "rope.yield_curvature": 0.0}
CORNER1 = 10 * INCH  # m along the perimeter from corner 0: the long side ends there


def laid_scene() -> MujocoBackend:
    """The trapezoid with a 55 cm gasket laid on its mouth, its middle at corner 1."""
    ch = channel_def("trapezoid")
    start = (CORNER1 - ROPE / 2) / ch.length % 1.0
    xy = along_channel(ch, POSE, 41, ROPE, start_s=start)
    return MujocoBackend("trapezoid", 0, channel_pose=POSE, gasket_xy=xy,
                         gasket_z=ch.height + 0.0014,
                         params=_stiff_walls(with_overrides(TwinParams(),
                                                            {"rope.length": ROPE, **COARSE})),
                         freeze=False)


def _stiff_walls(params: TwinParams) -> TwinParams:
    return dataclasses.replace(params, solver=dataclasses.replace(
        params.solver, wall_solimp=params.solver.solimp))


def run(body: str, twin: MujocoBackend, limit: float = 60.0):
    root = load_tree_string(f"version: 1\nroot:\n{body}", file="<test>")
    result = run_tree(root, twin, time_limit=limit)
    board = py_trees.blackboard.Client(name="test")
    for key in (bb.LAST_PRESS, bb.LAST_PLACE, bb.LAST_FAILURE, bb.SEATED, bb.CHANNEL):
        board.register_key(key, access=py_trees.common.Access.READ)
    return result, board


def test_place_press_lays_the_corner_and_presses_it_before_lifting() -> None:
    twin = laid_scene()
    try:
        result, board = run("""
  sequence:
    children:
      - home: {}
      - perceive: {min_visible: 0.7}
      - place_press: {gasket_s: 0.5, channel_s: 0.0, segment: 1}
      - home: {}
      - perceive: {what: gasket, min_visible: 0.7}
      - check_seated: {}
""", twin)
        tcp = twin.tcp_pose()
    finally:
        twin.close()
    place, press = board.get(bb.LAST_PLACE), board.get(bb.LAST_PRESS)
    # the press ran where the release laid the rope (the corner) and reached its force on
    # the rope, not on the rim
    assert place.segment == press.segment == 1 and place.channel_s == press.channel_s == 0.0
    assert press.channel_u == pytest.approx(place.channel_u)
    assert press.reached and press.peak_force >= 40.0
    assert tcp.z > 0.1  # homed after
    seated = board.get(bb.SEATED)
    if result.status == "SUCCESS":
        assert seated.seated and abs(press.contact_z - press.rim_height) < 0.003
    else:
        # the 41-vertex rope's chords cut the corner, so it stays on the mouth there (the
        # corner study's 0 for this rope); check_seated says so by depth, in one line
        failure = board.get(bb.LAST_FAILURE)
        assert failure.skill == "check_seated" and failure.code in (
            bb.FailureCode.NOT_SEATED, bb.FailureCode.MISALIGNED, bb.FailureCode.OFF_CENTRE)
        assert 0.003 < press.contact_z - press.rim_height < 0.015
        assert seated.by_depth is False and "\n" not in failure.reason


def test_a_corner_that_is_out_is_found_and_re_pressed_a_bounded_number_of_times() -> None:
    # the sampled scene: the gasket lies on the table, so corner 1 and its flanks are out
    twin = MujocoBackend("trapezoid", 3, freeze=False)
    try:
        result, board = run("""
  sequence:
    children:
      - home: {}
      - perceive: {min_visible: 0.7}
      - recovery:
          number_of_retries: 2
          children:
            - sequence:
                children: [{perceive: {what: gasket}}, {check_corner: {segment: 1, corner_s: 0.0}}]
            - reseat_corner: {segment: 1, corner_s: 0.0}
""", twin)
    finally:
        twin.close()
    assert result.status == "FAILURE"
    failure = board.get(bb.LAST_FAILURE)
    # the recovery pressed the first part out (the flank before the corner) and found no rope
    # there; the reason names the part, why, and what the press met
    assert failure.skill == "reseat_corner"
    assert failure.reason.startswith("re-pressing the flank before (flank before out of the "
                                     "channel (")
    assert failure.code in (bb.FailureCode.NO_GASKET, bb.FailureCode.PRESS_FAILED)
    assert result.counters.get("recoveries", 0) <= 2
    ch = board.get(bb.CHANNEL)
    assert ch.closed and ch.kind == "trapezoid"
    assert np.isfinite(board.get(bb.LAST_PRESS).channel_u)


@pytest.mark.parametrize(("channel", "name", "sides"), [
    ("trapezoid", "trapezoid", 4),
    (str(Path(__file__).resolve().parent.parent / "examples" / "rounded_rectangle.yaml"),
     "rounded_rectangle", 4)])
def test_the_closed_tree_plans_the_corners_and_starts_from_the_longest_side(
        channel: str, name: str, sides: int, capsys: pytest.CaptureFixture[str]) -> None:
    code = main(["run", "closed_corners", "--channel", channel, "--seed", "5", "--no-live",
                 "--time-limit", "30"])
    out = capsys.readouterr().out
    assert code != 0 and "time limit of 30 s" in out, out[-2000:]
    steps = int(re.search(rf"corners on {name}: (\d+) steps", out).group(1))
    assert steps >= 6 * sides  # each corner: a flank laid, a flank pressed, the corner
    assert re.search(r"pick_place -- (approach|move|grasp|carry)", out)
