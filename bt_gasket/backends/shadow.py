"""A dry run with the twin in the loop: the robot's commands are logged, the twin shows the scene.

`--dry-run --twin` starts every motion twice: on the pretend UR5 (which checks it against the
safety envelope and writes the exact ur_rtde commands to the stream) and on the MuJoCo twin
(which moves the rope). Frames and measurements (contact height, forces, grasp width) come
from the twin, so closed-loop trees that verify each step against a fresh image run to their
end, and the stream is the full command sequence a real run of that scene would send.
A static folder of images (--images) cannot show progress, so a verifying tree stops there.
The pretend robot feels the twin's world, not its own pretend surface: its force sensor reads
the twin's tool force and force mode rests where the twin's tool is (`TwinContact`), and a
press ends on the robot's side when the twin's press has met its force (the robot sends the
servoStop a real press sends on contact), so the twin decides contact on both sides.

It lives above both backend packages because it joins them: it may use the robot's and the
twin's backends (the twin only through the Backend protocol), and neither package imports it.
bt_gasket.backends.factory builds it for `--dry-run --twin`.
"""

from __future__ import annotations

import numpy as np
from py_trees.common import Status

from bt_gasket.backends.base import (
    Backend,
    Frame,
    Motion,
    MotionHandle,
    Pose,
    PressUntil,
    ToolSpec,
)
from bt_gasket.backends.ur5.backend import UR5Backend
from bt_gasket.evaluation.truth import judge


class TwinContact:
    """The pretend robot's contact model with the twin in the loop: the twin's force and z."""

    def __init__(self, twin: Backend, base_z: float) -> None:
        self.twin = twin
        self.base_z = base_z  # the world's z in the base frame

    def force(self, pose: np.ndarray) -> float:
        return float(self.twin.tcp_force())

    def rest_z(self, force_n: float) -> float:
        return self.base_z + float(self.twin.tcp_pose().z)


class ShadowHandle:
    """Done when both are done; FAILURE as soon as either fails, naming which."""

    def __init__(self, robot: MotionHandle, twin: MotionHandle, contact: bool = False) -> None:
        self.robot = robot
        self.twin = twin
        self.contact = contact  # the twin decides when this motion has met its contact
        self.info: dict[str, float] = {}

    def poll(self) -> tuple[Status, str]:
        twin_status, twin_feedback = self.twin.poll()
        if self.contact and twin_status == Status.SUCCESS:
            end = getattr(self.robot, "end_on_contact", None)
            if end is not None:
                end()
        robot_status, robot_feedback = self.robot.poll()
        if robot_status == Status.FAILURE:
            self.twin.cancel()
            return Status.FAILURE, f"robot: {robot_feedback}"
        if twin_status == Status.FAILURE:
            self.robot.cancel()
            self.info = dict(self.twin.info)
            return Status.FAILURE, f"twin: {twin_feedback}"
        if robot_status == twin_status == Status.SUCCESS:
            self.info = dict(self.twin.info)
            return Status.SUCCESS, twin_feedback
        return Status.RUNNING, twin_feedback if twin_status == Status.RUNNING else robot_feedback

    def cancel(self) -> None:
        self.robot.cancel()
        self.twin.cancel()


class TwinShadowBackend:
    """The pretend UR5 for commands and safety, the twin for the world."""

    name = "ur5"

    def __init__(self, robot: UR5Backend, twin: Backend) -> None:
        self.robot = robot
        self.twin = twin
        self.clock = twin.clock
        self.tool: ToolSpec = robot.tool  # the robot's caps and jaws are the ones that count
        robot.feel(TwinContact(twin, robot.frames.z_to_base(0.0)))

    def advance(self, dt: float) -> None:
        self.robot.advance(dt)
        self.twin.advance(dt)

    def capture(self, camera: str = "overhead") -> Frame:
        return self.twin.capture(camera)

    def start(self, motion: Motion) -> ShadowHandle:
        robot = self.robot.start(motion)  # the envelope refuses before either moves
        return ShadowHandle(robot, self.twin.start(motion), isinstance(motion, PressUntil))

    def stop(self) -> None:
        self.robot.stop()
        self.twin.stop()

    def tcp_pose(self) -> Pose:
        return self.twin.tcp_pose()

    def tcp_force(self) -> float:
        return self.twin.tcp_force()

    def summary(self) -> dict[str, object]:
        return {**self.robot.summary(), "twin": judge(self.twin)}

    def close(self) -> None:
        try:
            self.robot.close()
        finally:
            self.twin.close()
