"""`Frame.in_view` from both backends: refusals name the gripper only when it is in view.

The twin says so from its model (the tool's geoms projected into the camera), the robot from
its TCP and the camera model; perception then names the gripper as what hides the gasket,
and otherwise says "an object".
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from bt_gasket.backends.base import Home, MoveTo, Pose, Status
from bt_gasket.perception import perceive_scene


def _move(backend, pose: Pose | None) -> None:
    handle = backend.start(MoveTo(pose, speed=0.2) if pose else Home(speed=0.25))
    for _ in range(5000):
        if handle.poll()[0] != Status.RUNNING:
            break
        backend.advance(0.02)
    assert handle.poll()[0] == Status.SUCCESS


@pytest.mark.twin
def test_the_twin_says_when_its_gripper_is_in_view_and_refusals_follow() -> None:
    from bt_gasket.backends.mujoco import MujocoBackend

    with MujocoBackend("curved", seed=3, settle=False) as twin:
        home = twin.capture("overhead")
        assert home.in_view == ()  # home hangs outside the overhead view
        assert perceive_scene(home).errors == ()
        rope = twin.truth().vertices
        mid = rope[len(rope) // 2]
        _move(twin, Pose(float(mid[0]), float(mid[1]), 0.04, 0.3))
        over = twin.capture("overhead")
        assert over.in_view == ("gripper",)
        gasket_errors = [e for e in perceive_scene(over).errors if "gasket" in e]
        assert gasket_errors and "the gripper" in gasket_errors[0]
        # the same pixels from a capturer that knows of no tool: no guessed gripper
        blind = perceive_scene(dataclasses.replace(over, in_view=()))
        assert blind.errors and not any("gripper" in e for e in blind.errors)
        assert any("an object" in e for e in blind.errors)


class _StillCamera:
    """One image, again and again (a camera the test can hold still)."""

    def __init__(self, image: np.ndarray) -> None:
        self.image = image

    def open(self) -> None:
        """Nothing to open."""

    def read(self) -> np.ndarray:
        return self.image

    def close(self) -> None:
        """Nothing to release."""


def test_the_ur5_says_when_its_gripper_is_in_view_from_its_tcp() -> None:
    pytest.importorskip("rtde_control")
    from test_ur5_backend import animated_mocks

    from bt_gasket.backends.mujoco.cameras import default_cameras
    from bt_gasket.backends.ur5.backend import SimulatedClock, UR5Backend
    from bt_gasket.backends.ur5.config import RobotConfig
    from bt_gasket.geometry.camera import CameraModel

    spec = default_cameras()[0]  # the overhead camera: 0.971 m up, looking down
    K = np.array([[608.0, 0.0, 319.5], [0.0, 608.0, 239.5], [0.0, 0.0, 1.0]])
    cam_to_world = np.eye(4)
    cam_to_world[:3, :3] = np.diag([1.0, -1.0, -1.0])
    cam_to_world[:3, 3] = spec.pos
    model = CameraModel(K=K, width=640, height=480, cam_to_world=cam_to_world)
    config = RobotConfig(gripper={"kind": "none"})
    clock = SimulatedClock()
    ifaces = animated_mocks(config, clock)
    robot = UR5Backend(config, interfaces=lambda: ifaces, clock=clock,
                       camera=_StillCamera(np.zeros((480, 640, 3), np.uint8)),
                       camera_model=model)
    assert robot.capture().in_view == ()  # not connected: it does not know its TCP
    robot.connect()
    try:
        _move(robot, Pose(0.0, 0.0, 0.1))
        assert robot.capture().in_view == ("gripper",)
        _move(robot, None)  # home: hangs outside the overhead view
        assert robot.capture().in_view == ()
        _move(robot, Pose(0.45, 0.0, 0.05))  # at the table's edge, the jaws still show
        assert robot.capture().in_view == ("gripper",)
    finally:
        robot.close()
