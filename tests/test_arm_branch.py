"""The arm's IK branch: joints unwrapped only within their ranges (the elbow within +-pi), and a
moveL that would change branch refused with its reason, on the robot's envelope and the twin's
arm alike (both run backends/arm/checks.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from bt_gasket.backends.arm.cell import CellModel
from bt_gasket.backends.arm.checks import JOINT_LIMIT, SINGULARITY, ArmChecks
from bt_gasket.backends.arm.kinematics import (
    UR5,
    forward,
    inverse,
    inverse_all,
    matrix_pose,
    nearest,
    shift_within,
)
from bt_gasket.backends.base import Pose
from bt_gasket.backends.mujoco.arm import TwinArm
from bt_gasket.backends.ur5.config import RobotConfig
from bt_gasket.backends.ur5.envelope import JointSpace
from bt_gasket.errors import SafetyLimitError
from bt_gasket.geometry.channels import Pose2D, channel_def
from bt_gasket.geometry.workspace import HOME

TWO_PI = 2 * math.pi
# the twin's arm after roll_off_wall on the S-bend seed 5 at the sixth stop: the elbow-down
# branch (elbow 0.963 rad) unwrapped one turn down, past -pi
UNWRAPPED = [4.97, -0.72, -5.32, 1.33, 1.57, -4.05]


def robot_checks() -> JointSpace:
    return JointSpace(RobotConfig())


def twin_checks() -> JointSpace:
    return TwinArm("ur5", channel_def("straight"), Pose2D(0.0, 0.0, 0.0), HOME).checks


def test_the_arm_s_own_ranges_keep_the_elbow_within_half_a_turn() -> None:
    assert UR5.ranges[2] == (-math.pi, math.pi)
    assert all(r == (-TWO_PI, TWO_PI) for i, r in enumerate(UR5.ranges) if i != 2)


def test_a_joint_is_shifted_by_whole_turns_only_within_its_range() -> None:
    sol = [a - round(a / TWO_PI) * TWO_PI for a in UNWRAPPED]  # as the IK returns it
    assert shift_within(sol, UNWRAPPED) == pytest.approx(UNWRAPPED)  # unlimited: unwrapped
    q = shift_within(sol, UNWRAPPED, UR5.ranges)
    assert q is not None
    assert q[2] == pytest.approx(-5.32 + TWO_PI)  # the elbow stays in (-pi, pi)
    assert q[0] == pytest.approx(4.97) and q[5] == pytest.approx(-4.05)  # the others keep turns
    assert shift_within([2.0, 0, 0, 0, 0, 0], [0.0] * 6, [(-1.0, 1.0)] * 6) is None


@pytest.mark.parametrize("current", [UNWRAPPED, [4.97, -0.72, -3.1, 1.33, 1.57, -4.05],
                                     [-1.3, -2.4, 3.0, -0.3, -1.57, 5.9]])
def test_inverse_never_puts_the_elbow_past_pi(current: list[float]) -> None:
    """Whatever the joints it starts from, the solution the arm is sent to is one it can take."""
    q = [a - round(a / TWO_PI) * TWO_PI for a in UNWRAPPED]
    pose = matrix_pose(forward(UR5, q))
    back = inverse(UR5, pose, current)
    assert -math.pi < back[2] < math.pi
    assert np.abs(forward(UR5, back)[:3, 3] - forward(UR5, q)[:3, 3]).max() < 1e-6
    sols = inverse_all(UR5, forward(UR5, q))
    best = nearest(sols, current, UR5.ranges)
    assert best is not None and all(lo <= a <= hi for a, (lo, hi) in zip(best, UR5.ranges,
                                                                         strict=True))


@pytest.mark.parametrize("make", [robot_checks, twin_checks])
def test_an_elbow_past_pi_is_refused_as_past_its_range(make: type[JointSpace]) -> None:
    checks = make()
    with pytest.raises(SafetyLimitError, match=r"elbow joint at -5.320 rad.*own range") as err:
        checks.check_joints(UNWRAPPED, "the target")
    assert getattr(err.value, "failure_code", None) == JOINT_LIMIT


@pytest.mark.parametrize("make", [robot_checks, twin_checks])
def test_a_line_starts_from_the_joints_of_its_start(make: type[JointSpace]) -> None:
    """A press from joints whose wrist 3 is half a turn off its start pose (the twin's fold of
    a yaw at 90 degrees; at the sixth stop its first sample jumped to another shoulder and
    elbow branch, the base 2.7 rad in one step): the line starts from the joints of its start
    on the same branch and turns every joint smoothly."""
    checks = make()
    start_q = [1.801, -1.685, -2.169, -0.859, 1.571, 1.801]
    start = checks.tcp_pose(start_q)
    low = [*start[:2], start[2] - 0.014, *start[3:]]
    off = [*start_q[:5], start_q[5] - math.pi]
    for current in (start_q, off):
        qs = np.array(checks.line_joints(start, low, current, "press"))
        assert np.abs(np.diff(qs, axis=0)).max() < 0.1
        assert qs[0][:5] == pytest.approx(start_q[:5], abs=1e-6)  # the branch it was on


def test_a_line_through_the_wrist_singularity_is_refused_as_a_branch_change() -> None:
    """With the singularity check off (limits.min_manipulability 0), a line whose wrist 2
    passes near 0 has its nearest joints jump between two samples: refused with the joint,
    never taken as a jump."""
    cell = CellModel(UR5, np.eye(4), (0.0,) * 6, ())
    checks = ArmChecks(UR5, [0.0] * 6, cell, [(-TWO_PI, TWO_PI)] * 6, 0.0)
    qa, qb = [0.3, -1.6, 1.6, -1.2, 0.1, 0.2], [0.3, -1.6, 1.6, -1.2, -0.1, 0.2]
    with pytest.raises(SafetyLimitError, match=r"would switch the arm's branch: the wrist \d "
                       r"joint jumps") as err:
        checks.line_joints(matrix_pose(forward(UR5, qa)), matrix_pose(forward(UR5, qb)), qa,
                           "line")
    assert getattr(err.value, "failure_code", None) == SINGULARITY


def test_the_twin_s_solve_keeps_the_elbow_in_range() -> None:
    """The twin follows the hand on the branch of the last joints, within the ranges: from
    joints whose elbow is unwrapped a turn (past pi) it comes back to the elbow's range."""
    arm = TwinArm("ur5", channel_def("straight"), Pose2D(0.0, 0.0, 0.0), HOME)
    pose = Pose(0.1, 0.0, 0.1, 0.3)
    q = arm.solve(pose, arm.home_q)
    wound = [*q[:2], q[2] + TWO_PI if q[2] < 0 else q[2] - TWO_PI, *q[3:]]
    back = arm.solve(pose, wound)
    assert -math.pi < back[2] < math.pi
    assert np.abs(arm.flange_world(back) - arm.flange_world(q)).max() < 1e-6
