"""The Servo motion (a stream of pose targets, what a policy commands) on the twin and on the
UR5 through autospec mocks of ur_rtde and the dry run: speed-capped tracking, jaw commands,
and the shared envelope's refusals before anything moves."""

from __future__ import annotations

import math

import numpy as np
import pytest

from bt_gasket.backends import MujocoConfig, make_backend
from bt_gasket.backends.base import Backend, Pose, Servo, Status
from bt_gasket.backends.ur5.backend import SimulatedClock, UR5Backend
from bt_gasket.backends.ur5.config import RobotConfig
from bt_gasket.backends.ur5.dryrun import DryRunRobot
from bt_gasket.backends.ur5.frames import CellFrames
from bt_gasket.backends.ur5.rtde_link import RtdeInterfaces
from bt_gasket.backends.ur5.stream import motion_from_dict, motion_to_dict
from bt_gasket.bench.scripted import run_motion
from bt_gasket.errors import SafetyLimitError


def line_of_targets(start: Pose, dx: float, n: int, z: float | None = None) -> tuple[Pose, ...]:
    z = start.z if z is None else z
    return tuple(Pose(start.x + dx * (i + 1) / n, start.y, z, start.yaw) for i in range(n))


@pytest.mark.twin
def test_twin_servo_tracks_targets_within_its_speed_cap_and_sets_the_jaws() -> None:
    twin: Backend = make_backend(MujocoConfig(channel="straight", seed=2))
    try:
        start = twin.tcp_pose()
        poses = line_of_targets(start, 0.04, 4)
        # 4 cm in 0.4 s needs 0.1 m/s: at 0.05 m/s the tool is half way when the stream ends.
        slow = run_motion(twin, Servo(poses, period=0.1, speed=0.05))
        assert slow.status == Status.SUCCESS, slow.feedback
        moved = twin.tcp_pose().x - start.x
        assert 0.015 < moved <= 0.05 * slow.sim_time + 1e-3
        here = twin.tcp_pose()
        fast = run_motion(twin, Servo(line_of_targets(here, 0.02, 2), period=0.3, speed=0.2,
                                      jaws=(0.03, 0.03)))
        assert fast.status == Status.SUCCESS, fast.feedback
        assert twin.tcp_pose().x == pytest.approx(here.x + 0.02, abs=2e-3)
        assert fast.info["tracking_error"] < 2e-3
        gap = twin.physics.tool.gap(twin.physics.data)
        assert gap == pytest.approx(0.03, abs=3e-3)
    finally:
        twin.close()


@pytest.mark.twin
@pytest.mark.parametrize("motion, message", [
    (Servo((Pose(0.0, 0.0, 2.0, 0.0),)), "servo target 0"),
    (Servo((Pose(0.0, 0.0, 0.1, 0.0),), speed=5.0), "servo speed"),
    (Servo((Pose(0.0, 0.0, 0.1, math.nan),)), "not a finite angle"),
    (Servo((Pose(0.0, 0.0, 0.1, 0.0),), jaws=(0.5,)), "jaw gap"),
    (Servo((Pose(0.0, 0.0, 0.1, 0.0),), jaws=(0.01, 0.01)), "jaw commands"),
    (Servo(()), "at least one pose"),
    (Servo((Pose(0.0, 0.0, 0.1, 0.0),), force_n=500.0), "servo force"),
])
def test_twin_refuses_an_unsafe_servo_stream(motion: Servo, message: str) -> None:
    twin = make_backend(MujocoConfig(channel="straight", seed=2, settle=False))
    try:
        before = twin.tcp_pose()
        with pytest.raises(SafetyLimitError, match=message):
            twin.start(motion)
        twin.advance(0.1)
        assert twin.tcp_pose().z == pytest.approx(before.z, abs=1e-4)
    finally:
        twin.close()


def mocked_robot(config: RobotConfig) -> tuple[UR5Backend, RtdeInterfaces]:
    """Autospec mocks of ur_rtde's interfaces, animated by the dry-run robot."""
    pytest.importorskip("rtde_control")
    from rtde_mocks import driven_mocks

    clock = SimulatedClock()
    w = config.world_in_base
    frames = CellFrames(w.x, w.y, w.z, w.yaw, config.yaw_offset, config.neutral_yaw)
    sim = DryRunRobot(config, frames, clock.now)
    mocks = driven_mocks(sim)
    ifaces = RtdeInterfaces(*mocks)
    return UR5Backend(config, interfaces=lambda: ifaces, clock=clock).connect(), ifaces


def test_ur5_servo_streams_speed_capped_servo_l_then_servo_stop() -> None:
    config = RobotConfig(gripper={"kind": "tool_output", "output_pin": 1,
                                  "actuation_time_s": 0.05})
    robot, ifaces = mocked_robot(config)
    start = robot.tcp_pose()
    poses = line_of_targets(start, 0.03, 3)
    result = run_motion(robot, Servo(poses, period=0.2, speed=0.1, jaws=(0.04, 0.0, 0.0)))
    assert result.status == Status.SUCCESS, result.feedback
    sent = [c.args[0] for c in ifaces.control.servoL.call_args_list]
    assert len(sent) > 10
    steps = np.linalg.norm(np.diff(np.array(sent)[:, :3], axis=0), axis=1)
    assert steps.max() <= 0.1 * config.press.control_period_s + 1e-9
    ifaces.control.servoStop.assert_called()
    end = robot.tcp_pose()
    assert (end.x, end.y, end.z) == pytest.approx((poses[-1].x, poses[-1].y, poses[-1].z),
                                                  abs=1e-3)
    ifaces.io.setToolDigitalOut.assert_called_with(1, True)  # the 0 m jaw command grasps
    robot.close()


def test_ur5_refuses_a_servo_target_outside_the_box_before_any_command() -> None:
    robot, ifaces = mocked_robot(RobotConfig(gripper={"kind": "none"}))
    here = robot.tcp_pose()
    with pytest.raises(SafetyLimitError, match="servo target 1"):
        robot.start(Servo((here, Pose(here.x, here.y, 5.0, here.yaw))))
    with pytest.raises(SafetyLimitError, match=r"limits\.max_speed"):
        robot.start(Servo((here,), speed=3.0))
    ifaces.control.servoL.assert_not_called()
    assert robot.summary()["refused"] == 2
    robot.close()


def test_ur5_dry_run_servo_and_its_stream_record_round_trip() -> None:
    robot = UR5Backend(RobotConfig(gripper={"kind": "none"}), dry_run=True).connect()
    here = robot.tcp_pose()
    motion = Servo(line_of_targets(here, -0.02, 2), period=0.1, speed=0.25, jaws=(0.02, 0.0))
    assert run_motion(robot, motion).status == Status.SUCCESS
    assert robot.tcp_pose().x == pytest.approx(here.x - 0.02, abs=1e-3)
    assert motion_from_dict(motion_to_dict(motion)) == motion
    robot.close()
