"""The gasket beside the robot: the twin's mount is solid, and a rope end against it is seen.

A rope dragged against the UR5's base used to slide under its (visual) mount, where every
look found its end "hidden under an object" (Binary+ straight seed 302 of the seventh stop
gave up after 6 re-plans). Scenes are built for it through the backend: a rope dropped across
the mount's edge, and a rope lying with its end against the mount.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from bt_gasket.backends.mujoco import MujocoBackend
from bt_gasket.backends.mujoco.params import TwinParams
from bt_gasket.geometry.workspace import MOUNT_HEIGHT, MOUNT_RADIUS, REACHABLE
from bt_gasket.perception import perceive_scene

pytestmark = pytest.mark.twin

ROPE = TwinParams().rope
BASE = np.asarray(REACHABLE.base_xy)
CHANNEL_POSE = (0.15, 0.15, 0.3)  # clear of every rope below


def radial_rope(start: float, angle: float) -> np.ndarray:
    """A straight rope pointing away from the base axis, its near end `start` m from it."""
    direction = np.array([math.sin(angle), math.cos(angle)])
    s = np.linspace(start, start + ROPE.length, ROPE.vertices)
    return BASE + s[:, None] * direction


def test_a_rope_dropped_across_the_mount_rests_on_it_not_under_it() -> None:
    xy = radial_rope(0.05, 0.3)  # its first vertices over the mount plate
    with MujocoBackend("straight", 0, arm="ur5", channel_pose=CHANNEL_POSE, gasket_xy=xy,
                       gasket_z=0.04) as twin:
        v = twin.truth().vertices
    over = np.linalg.norm(v[:, :2] - BASE, axis=1) < MOUNT_RADIUS
    assert over.any()  # the scene is the one meant: part of the rope over the mount
    # on the plate's top face (the rope's radius above it), never down on the table beneath
    assert v[over, 2].min() > MOUNT_HEIGHT + 0.5 * ROPE.radius


@pytest.mark.parametrize("angle", [0.0, -0.15, -0.3])
def test_a_rope_end_against_the_mount_is_perceived_where_it_ends(angle: float) -> None:
    xy = radial_rope(MOUNT_RADIUS + ROPE.radius + 0.002, angle)
    with MujocoBackend("straight", 0, arm="ur5", channel_pose=CHANNEL_POSE,
                       gasket_xy=xy) as twin:
        frame, truth = twin.capture("overhead"), twin.truth()
    near = np.linalg.norm(truth.vertices[:, :2] - BASE, axis=1).min()
    assert near < MOUNT_RADIUS + ROPE.radius + 0.01  # it still lies against the mount
    result = perceive_scene(frame)
    assert result.errors == ()
    ends = truth.vertices[[0, -1], :2]
    seen = result.gasket.estimate.endpoints
    gap = min(np.linalg.norm(seen - ends, axis=1).max(),
              np.linalg.norm(seen[::-1] - ends, axis=1).max())
    assert gap < 0.006


def first_look(backend: MujocoBackend) -> Any:
    """Run the shipped look_all subtree once; return the blackboard after it, asserting that
    its first look (channel and the whole gasket) succeeded, with no fall-back to a partial
    or a kept estimate (the selector and its first look share the name `perceive`)."""
    import py_trees

    from bt_gasket.backends.base import Status
    from bt_gasket.executive import run_tree
    from bt_gasket.tree import load_tree_string

    root = load_tree_string("version: 1\ninclude: [common.yaml]\nroot:\n  look_all: {}\n",
                            file="<test>", base="trees")
    result = run_tree(root, backend, time_limit=60)
    assert result.status == "SUCCESS", result.reason
    assert [n.status for n in root.iterate() if n.name == "perceive"] == [Status.SUCCESS] * 2
    return py_trees.blackboard.Blackboard


def test_the_tree_looks_from_home_and_perceives_a_rope_lying_against_the_mount() -> None:
    from bt_gasket import blackboard as bb

    backend = MujocoBackend("straight", 0, arm="ur5", channel_pose=CHANNEL_POSE,
                            gasket_xy=radial_rope(MOUNT_RADIUS + ROPE.radius + 0.002, -0.15))
    try:
        est = first_look(backend).get(bb.GASKET)
        truth = backend.truth().vertices[:, :2]
        gaps = np.linalg.norm(est.centreline[:, None, :] - truth[None, :, :], axis=2).min(axis=1)
        assert float(gaps.max()) < 0.01
        assert est.length == pytest.approx(ROPE.length, rel=0.05)
    finally:
        backend.close()


def test_a_channel_placed_against_the_mount_is_perceived_at_the_first_look() -> None:
    """The straight channel's long side 3 cm from the plate (the pose of held-out straight seed
    418 of the eighth stop): its dark body met the mount's in the image, one region running
    out of the image's bottom edge, refused as "the channel runs out of the image"."""
    from bt_gasket import blackboard as bb

    pose = (0.0499, -0.2882, 0.0468)
    backend = MujocoBackend("straight", 418, arm="ur5", channel_pose=pose)
    try:
        est = first_look(backend).get(bb.CHANNEL)
        assert est.kind == "straight"
        assert math.hypot(est.pose.x - pose[0], est.pose.y - pose[1]) < 0.003
        assert abs(est.pose.yaw - pose[2]) < math.radians(1.0)
    finally:
        backend.close()
