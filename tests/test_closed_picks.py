"""Picks of a rope that a seated stretch levers into the air beside the channel: where the
grasp geometry takes such a rope to stand, and the height it picks it at."""

from __future__ import annotations

import numpy as np
from test_planning import _estimate

from bt_gasket.geometry.channels import channel_def
from bt_gasket.geometry.paths import Polyline
from bt_gasket.planning import ChannelPath
from bt_gasket.planning.grasp import RAISED_REACH, Gripper, may_stand_raised, pick_height

GRIP = Gripper()
STRAIGHT = channel_def("straight")  # along +x at y = 0.1, body 68 mm wide


def _channel() -> ChannelPath:
    return ChannelPath.of(_estimate("straight"))


def _leaving_the_channel() -> Polyline:
    """30 cm along the centreline (seated), then straight out across the wall for 20 cm."""
    along = np.column_stack([np.linspace(0.2, 0.5, 61), np.full(61, 0.1)])
    out = np.column_stack([np.full(40, 0.5), np.linspace(0.105, 0.3, 40)])
    return Polyline(np.vstack([along, out]))


def test_a_rope_leaving_a_seated_stretch_may_stand_in_the_air_beside_the_body() -> None:
    channel, rope = _channel(), _leaving_the_channel()
    fraction_at = {round(float(y), 3): rope.nearest(np.array([0.5, y]))[0] for y in (0.2, 0.28)}
    # 100 mm from the centreline, 66 mm beside the body: the stretch on it is 66 mm back
    assert may_stand_raised(rope, channel, STRAIGHT, fraction_at[0.2])
    # 180 mm out the body is 146 mm back along the rope, past the reach
    assert may_stand_raised(rope, channel, STRAIGHT, fraction_at[0.28]) is False
    assert RAISED_REACH < 0.146


def test_a_rope_beside_the_channel_all_along_lies_on_the_table() -> None:
    xs = np.linspace(0.2, 0.8, 121)
    beside = Polyline(np.column_stack([xs, np.full_like(xs, 0.1 + 0.06)]))  # 26 mm off the body
    assert not may_stand_raised(beside, _channel(), STRAIGHT, 0.5)


def test_a_raised_pick_closes_the_jaws_at_the_rim_only_beside_the_body() -> None:
    rim = STRAIGHT.height
    assert pick_height(0.06, STRAIGHT, rim, GRIP, raised=True) == (
        rim + GRIP.raised_grasp_dz, "raised beside the channel")
    assert pick_height(0.06, STRAIGHT, rim, GRIP) == (GRIP.grasp_z, "on the table")
    # on the body a rope's height is known: raised changes nothing there
    assert pick_height(0.003, STRAIGHT, rim, GRIP, raised=True) == (
        rim + GRIP.mouth_grasp_dz, "in the mouth")
    assert pick_height(0.02, STRAIGHT, rim, GRIP, raised=True) == (
        rim + GRIP.grasp_z, "on the channel")
