"""A dry run with the twin in the loop: the robot's commands are logged, the twin shows the scene.

`--dry-run --twin` starts every motion twice: on the pretend UR5 (which checks it against the
safety envelope and writes the exact ur_rtde commands to the stream) and on the MuJoCo twin
(which moves the rope). Frames and measurements (contact height, forces, grasp width) come
from the twin, so closed-loop trees that verify each step against a fresh image run to their
end, and the stream is the full command sequence a real run of that scene would send.
A static folder of images (--images) cannot show progress, so a verifying tree stops there.

It lives above both backend packages because it joins them: it may use the robot's and the
twin's backends (the twin only through the Backend protocol), and neither package imports it.
bt_gasket.backends.factory builds it for `--dry-run --twin`.
"""

from __future__ import annotations

from py_trees.common import Status

from bt_gasket.backends.base import Backend, Frame, Motion, MotionHandle, Pose, ToolSpec
from bt_gasket.backends.ur5.backend import UR5Backend
from bt_gasket.evaluation.truth import judge


class ShadowHandle:
    """Done when both are done; FAILURE as soon as either fails, naming which."""

    def __init__(self, robot: MotionHandle, twin: MotionHandle) -> None:
        self.robot = robot
        self.twin = twin
        self.info: dict[str, float] = {}

    def poll(self) -> tuple[Status, str]:
        robot_status, robot_feedback = self.robot.poll()
        twin_status, twin_feedback = self.twin.poll()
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

    def advance(self, dt: float) -> None:
        self.robot.advance(dt)
        self.twin.advance(dt)

    def capture(self, camera: str = "overhead") -> Frame:
        return self.twin.capture(camera)

    def start(self, motion: Motion) -> ShadowHandle:
        robot = self.robot.start(motion)  # the envelope refuses before either moves
        return ShadowHandle(robot, self.twin.start(motion))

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
