"""The twin's slide against the robot's: a seated rope stays seated, and the compliant z axis
moves no faster than the UR's force mode lets it (the UR5 backend's slide.z_speed_limit).

Driven through the Backend protocol; the tool's height is read from tcp_pose() every poll.
"""

from __future__ import annotations

import numpy as np
import pytest

from bt_gasket.backends.base import MoveTo, Pose, Release, Slide, Status
from bt_gasket.backends.mujoco import MujocoBackend
from bt_gasket.backends.mujoco.params import TwinParams
from bt_gasket.backends.mujoco.rope import lay_along_groove
from bt_gasket.backends.ur5.config import SlideSettings
from bt_gasket.bench.scripted import across, run_motion, slide_along
from bt_gasket.evaluation import truth as metrics
from bt_gasket.evaluation.truth import judge
from bt_gasket.geometry import Pose2D, channel_def
from bt_gasket.geometry.workspace import HOME

pytestmark = pytest.mark.twin

CHANNEL = channel_def("straight")
POSE = Pose2D(-0.02, 0.14, 0.02)
PERIOD = 0.02


def seated_twin() -> MujocoBackend:
    """The default rope laid along the groove of the straight channel and seated."""
    rope = TwinParams().rope
    xy = lay_along_groove(CHANNEL, POSE, rope.vertices, rope.length)
    seated = CHANNEL.floor_z + rope.radius
    twin = MujocoBackend("straight", 0, channel_pose=POSE, gasket_xy=xy, gasket_z=seated,
                         settle=False)
    twin.physics.place(np.column_stack([xy, np.full(len(xy), seated)]), HOME,
                       TwinParams().gripper.open_width / 2)
    twin.physics.settle()
    return twin


def eighths_inserted(twin: MujocoBackend) -> np.ndarray:
    truth = twin.truth()
    inserted = metrics.inserted_mask(truth.vertices, CHANNEL, POSE, TwinParams().rope.radius)
    return np.array([part.mean() for part in np.array_split(inserted, 8)])


def test_a_twenty_newton_slide_over_a_seated_rope_keeps_it_seated() -> None:
    twin = seated_twin()
    try:
        assert judge(twin)["insertion"] >= 0.99
        slide = slide_along(twin, CHANNEL, POSE, 0.5, 0.98, force_n=20.0, speed=0.1)
        assert slide.status == Status.SUCCESS, slide.feedback
        assert judge(twin)["insertion"] >= 0.97
        assert eighths_inserted(twin).min() >= 0.9  # no stretch dragged out
    finally:
        twin.close()


def test_a_slide_that_loses_its_surface_sinks_no_faster_than_force_mode_allows() -> None:
    """At 70 N over the channel's top face the gain alone would ask 5e-4 * 70 = 0.035 m/s of
    descent once the jaws run off the channel's end; the robot's compliant axis is capped."""
    xy = np.column_stack([np.linspace(-0.3365, 0.3365, 121), np.full(121, -0.22)])
    pose = Pose2D(0.0, 0.12, 0.0)
    twin = MujocoBackend("straight", 0, channel_pose=pose, gasket_xy=xy)
    try:
        start = CHANNEL.point_at(0.9, pose)
        end = CHANNEL.point_at(1.0, pose) + np.array([0.04, 0.0])
        yaw = across(CHANNEL.tangent_at(0.9, pose))
        run_motion(twin, MoveTo(Pose(start[0], start[1], CHANNEL.height + 0.03, yaw)))
        run_motion(twin, Release(width=0.0))
        run_motion(twin, MoveTo(Pose(start[0], start[1], CHANNEL.height + 0.01, yaw)))
        handle = twin.start(Slide.along(np.linspace(start, end, 20), 70.0, 0.1))
        heights = [twin.tcp_pose().z]
        status, feedback = handle.poll()
        while status == Status.RUNNING and len(heights) < 1000:
            twin.advance(PERIOD)
            heights.append(twin.tcp_pose().z)
            status, feedback = handle.poll()
        assert status == Status.SUCCESS, feedback
        # it did run off the edge and sink (else the cap is not what this measures)
        assert handle.info["contact_z"] - min(heights) >= 0.005
        speed = -np.diff(heights) / PERIOD
        assert speed.max() <= SlideSettings().z_speed_limit * 1.05
        assert handle.info["max_z_speed"] <= SlideSettings().z_speed_limit + 1e-9
    finally:
        twin.close()
