"""Free transits as joint moves: a joint_ok MoveTo whose straight line the arm cannot make
runs as the UR's moveJ, checked as Home's, on the twin with the arm and on the UR5 backend."""

from __future__ import annotations

import math
from collections.abc import Iterator

import numpy as np
import pytest
from py_trees.common import Status

from bt_gasket.backends.arm.cell import DEFAULT_JOINT_ACCELERATION, DEFAULT_MAX_JOINT_SPEED
from bt_gasket.backends.arm.kinematics import (
    UR5,
    forward,
    home_joint_speed,
    joint_motion_time,
)
from bt_gasket.backends.base import Motion, MoveTo, Pose
from bt_gasket.backends.mujoco import MujocoBackend
from bt_gasket.errors import SafetyLimitError

LOOK = Pose(0.23, -0.34, 0.12, 0.0)  # about where clear_view looks from
FAR_PICK = Pose(-0.2, -0.3, 0.05, 0.0)  # above the channel's far half: the line passes the base
LOW_NEAR_BASE = Pose(-0.1, -0.35, 0.05, 0.0)  # every way there puts the upper arm in the table


def run_twin(backend: MujocoBackend, motion: Motion, limit: float = 30.0) -> tuple[Status, float]:
    handle = backend.start(motion)
    start = backend.clock.now()
    while handle.poll()[0] == Status.RUNNING and backend.clock.now() - start < limit:
        backend.advance(0.02)
    return handle.poll()[0], backend.clock.now() - start


@pytest.fixture
def twin() -> Iterator[MujocoBackend]:
    backend = MujocoBackend("straight", seed=0, arm="ur5")
    assert run_twin(backend, MoveTo(LOOK, 0.25))[0] == Status.SUCCESS
    yield backend
    backend.close()


@pytest.mark.twin
def test_a_line_past_the_base_axis_is_refused_and_made_as_a_joint_move(
        twin: MujocoBackend) -> None:
    arm = twin.arm
    assert arm is not None
    with pytest.raises(SafetyLimitError) as refused:
        twin.start(MoveTo(FAR_PICK, 0.25))
    assert refused.value.failure_code == "collision"  # type: ignore[attr-defined]
    here = twin.tcp_pose()
    assert math.dist(here.position, LOOK.position) < 2e-3  # nothing moved
    q0 = list(arm.q)
    status, took = run_twin(twin, MoveTo(FAR_PICK, 0.25, joint_ok=True))
    assert status == Status.SUCCESS
    end = twin.tcp_pose()
    assert math.dist(end.position, FAR_PICK.position) < 2e-3
    arm.follow(twin.physics, render=True)  # as a render solves it: from the hand, on the branch
    q1 = list(arm.q)  # of the joint line's last sample
    assert np.allclose(forward(UR5, q1, arm.tcp)[:3, 3],
                       (arm.world_to_base @ np.array([*FAR_PICK.position, 1.0]))[:3], atol=2e-3)
    assert all(lo <= a <= hi for a, (lo, hi) in zip(q1, arm.checks.joint_limits, strict=True))
    dist = math.dist(here.position, FAR_PICK.position)
    dq = max(abs(a - b) for a, b in zip(q0, q1, strict=True))
    movej = joint_motion_time(UR5, q0, q1,
                              home_joint_speed(0.25, dist, dq, DEFAULT_MAX_JOINT_SPEED),
                              DEFAULT_JOINT_ACCELERATION)
    assert took == pytest.approx(movej, abs=0.05)  # the moveJ's robot time
    assert took > dist / 0.25 + 0.1  # not the line's at the commanded speed


@pytest.mark.twin
def test_a_joint_move_into_the_table_is_still_refused(twin: MujocoBackend) -> None:
    refusals = twin.arm.refusals if twin.arm is not None else 0
    with pytest.raises(SafetyLimitError) as refused:
        twin.start(MoveTo(LOW_NEAR_BASE, 0.25, joint_ok=True))
    message = str(refused.value)
    assert "as a joint move" in message and "table" in message
    assert refused.value.failure_code == "collision"  # type: ignore[attr-defined]
    assert math.dist(twin.tcp_pose().position, LOOK.position) < 2e-3
    assert twin.arm is not None and twin.arm.refusals == refusals + 1


# --- the UR5 backend, against autospec mocks of ur_rtde --------------------------------------


def make_ur5():  # type: ignore[no-untyped-def]
    pytest.importorskip("rtde_control")
    from rtde_mocks import driven_mocks

    from bt_gasket.backends.ur5.backend import SimulatedClock, UR5Backend
    from bt_gasket.backends.ur5.config import RobotConfig
    from bt_gasket.backends.ur5.dryrun import DryRunRobot
    from bt_gasket.backends.ur5.frames import CellFrames
    from bt_gasket.backends.ur5.rtde_link import RtdeInterfaces

    config = RobotConfig(gripper={"kind": "none"})
    clock = SimulatedClock()
    w = config.world_in_base
    frames = CellFrames(w.x, w.y, w.z, w.yaw, config.yaw_offset, config.neutral_yaw)
    ifaces = RtdeInterfaces(*driven_mocks(DryRunRobot(config, frames, clock.now)))
    backend = UR5Backend(config, interfaces=lambda: ifaces, clock=clock)
    return backend.connect(), ifaces


def run_ur5(backend, motion: Motion) -> tuple[Status, str]:  # type: ignore[no-untyped-def]
    handle = backend.start(motion)
    for _ in range(5000):
        status, feedback = handle.poll()
        if status != Status.RUNNING:
            return status, feedback
        backend.advance(0.02)
    raise AssertionError(f"{motion} still running")


def test_the_ur5_sends_one_checked_move_j_for_a_refused_transit() -> None:
    backend, ifaces = make_ur5()
    assert run_ur5(backend, MoveTo(LOOK, 0.25))[0] == Status.SUCCESS
    with pytest.raises(SafetyLimitError):
        backend.start(MoveTo(FAR_PICK, 0.25))
    ifaces.control.moveJ.reset_mock()
    ifaces.control.moveL.reset_mock()
    status, feedback = run_ur5(backend, MoveTo(FAR_PICK, 0.25, joint_ok=True))
    assert status == Status.SUCCESS, feedback
    assert ifaces.control.moveJ.call_count == 1 and not ifaces.control.moveL.called
    (q, speed, accel, asynchronous), _ = ifaces.control.moveJ.call_args
    cfg = backend.config
    tcp = forward(cfg.arm_model, q, cfg.tcp_offset)[:3, 3]
    w = cfg.world_in_base
    assert tcp == pytest.approx([FAR_PICK.x + w.x, FAR_PICK.y + w.y, FAR_PICK.z + w.z], abs=1e-6)
    assert 0 < speed <= cfg.limits.max_joint_speed and asynchronous is True
    assert accel == cfg.limits.joint_acceleration
    end = backend.tcp_pose()
    assert math.dist(end.position, FAR_PICK.position) < 1e-3


def test_the_ur5_stops_a_joint_move_the_controller_refuses() -> None:
    backend, ifaces = make_ur5()
    assert run_ur5(backend, MoveTo(LOOK, 0.25))[0] == Status.SUCCESS
    ifaces.control.moveJ.side_effect = None
    ifaces.control.moveJ.return_value = False
    status, feedback = run_ur5(backend, MoveTo(FAR_PICK, 0.25, joint_ok=True))
    assert status == Status.FAILURE and "moveJ returned False" in feedback
    assert ifaces.control.stopL.called or ifaces.control.stopJ.called
    assert math.dist(backend.tcp_pose().position, LOOK.position) < 1e-3


def test_the_ur5_refuses_a_joint_move_into_the_table_before_sending() -> None:
    backend, ifaces = make_ur5()
    assert run_ur5(backend, MoveTo(LOOK, 0.25))[0] == Status.SUCCESS
    ifaces.control.moveJ.reset_mock()
    with pytest.raises(SafetyLimitError, match=r"as a joint move.*table"):
        backend.start(MoveTo(LOW_NEAR_BASE, 0.25, joint_ok=True))
    assert not ifaces.control.moveJ.called
