"""A Release lets go of the rope unless the rope is wedged across the opened pads.

Scenes built through the backend protocol: grip a rope lying on the table, carry it onto the
channel, Release, lift the tool 30 mm, and see whether the rope rose with it.
The pads are 24 mm long along the rope and the rope is 13 mm across, so a rope lying straight
across the jaws at angle t needs a gap of 13 mm / cos t + 24 mm tan t to pass between them:
a 20 mm opening (place_press's release_width) leaves it room to turn only about 15 degrees.
A rope gripped 45 degrees off square and released at 20 mm stays bent against the two pads'
opposite ends and rides up with them; released at 30 mm or at the 48 mm pick opening it is
left behind.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from bt_gasket.backends.base import Grasp, MoveTo, Pose, Release, Status
from bt_gasket.backends.mujoco import MujocoBackend
from bt_gasket.backends.mujoco.params import TwinParams
from bt_gasket.bench.scripted import run_motion

pytestmark = pytest.mark.twin

ROPE = TwinParams().rope
CHANNEL_POSE = (0.0, -0.20, 0.0)
PICK_Y, PLACE_Y = -0.30, -0.20  # the rope lies 100 mm from the channel
LIFT = 0.03


def release_and_lift(width: float | None, skew_deg: float
                     ) -> tuple[float, float, float, tuple[float, str]]:
    """(jaw gap after the Release, rise of the rope's top, tool rise) over the 30 mm lift, and
    (gap, feedback) of a Release(width=0) after it: closing the jaws for a press.

    The jaws grip the rope `skew_deg` off square across it, so the gripped stretch lies
    straight along the pads while the rope beyond them runs at that angle."""
    xy = np.column_stack([np.linspace(-ROPE.length / 2, ROPE.length / 2, ROPE.vertices),
                          np.full(ROPE.vertices, PICK_Y)])
    with MujocoBackend("straight", 0, channel_pose=CHANNEL_POSE, gasket_xy=xy) as twin:
        yaw = math.pi / 2 + math.radians(skew_deg)  # jaws close along (cos yaw, sin yaw)
        grip_z = ROPE.radius - 0.0035  # the tips 3.5 mm below the rope's axis
        place_z = twin.channel.height + 0.001  # rim + 1 mm, as a place releases
        for motion in (MoveTo(Pose(0.0, PICK_Y, 0.04, yaw), 0.1),
                       MoveTo(Pose(0.0, PICK_Y, grip_z, yaw), 0.05), Grasp(),
                       MoveTo(Pose(0.0, PICK_Y, 0.035, yaw), 0.05),
                       MoveTo(Pose(0.0, PLACE_Y, 0.035, yaw), 0.05),
                       MoveTo(Pose(0.0, PLACE_Y, place_z, yaw), 0.05)):
            result = run_motion(twin, motion)
            assert result.status == Status.SUCCESS, result.feedback
        released = run_motion(twin, Release(width=width))
        assert released.status == Status.SUCCESS, released.feedback

        # The rope's highest point: a rope left behind keeps it (or drops it, springing off
        # the wall top); a rope carried up by the pads raises it with the tool.
        before, tool_before = float(twin.truth().vertices[:, 2].max()), twin.tcp_pose().z
        lifted = run_motion(twin, MoveTo(Pose(0.0, PLACE_Y, place_z + LIFT, yaw), 0.05))
        assert lifted.status == Status.SUCCESS, lifted.feedback
        rope_rise = float(twin.truth().vertices[:, 2].max()) - before
        tool_rise = twin.tcp_pose().z - tool_before
        closed = run_motion(twin, Release(width=0.0))
        assert closed.status == Status.SUCCESS, closed.feedback
        return (released.info["width"], rope_rise, tool_rise,
                (closed.info["width"], closed.feedback))


@pytest.mark.parametrize("width, skew_deg", [(None, 45.0), (0.03, 45.0), (0.02, 0.0)])
def test_a_release_lets_go_of_a_rope_the_pads_clear(width: float | None,
                                                    skew_deg: float) -> None:
    gap, rope_rise, tool_rise, (closed, feedback) = release_and_lift(width, skew_deg)
    asked = TwinParams().gripper.open_width if width is None else width
    assert gap == pytest.approx(asked, abs=1e-3)  # the jaws opened to the asked width
    assert tool_rise == pytest.approx(LIFT, abs=1e-3)
    assert rope_rise < 0.003  # the rope stays down (where laid, or sprung off), the tool goes up
    assert closed < 1e-3 and feedback.startswith("jaws open to")  # nothing left between them


def test_a_narrow_release_leaves_a_rope_crossing_the_jaws_wedged_between_the_pads() -> None:
    # 45 degrees across 20 mm: the rope stays bent against the pads' opposite ends, and their
    # friction (rubber, mu 1.0) carries it up, as it would between a real gripper's pads.
    gap, rope_rise, tool_rise, (closed, feedback) = release_and_lift(0.02, 45.0)
    assert gap == pytest.approx(0.02, abs=1e-3)
    assert rope_rise > 0.5 * tool_rise
    # Closing the jaws for a press then grips the rope again, and says the jaws stopped short.
    assert 0.008 < closed < 0.0135
    assert feedback.startswith("jaws stopped at") and "0.0 mm asked" in feedback
