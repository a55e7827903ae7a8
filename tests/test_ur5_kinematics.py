"""UR5 / UR5e kinematics: forward kinematics against the DH table, IK round trips, limits."""

from __future__ import annotations

import math

import numpy as np
import pytest

from bt_gasket.backends.arm.kinematics import (
    MANIPULABILITY_MIN,
    UR5,
    UR5E,
    ArmModel,
    KinematicsError,
    forward,
    inverse,
    inverse_all,
    joint_motion_time,
    manipulability,
    matrix_pose,
    pose_matrix,
)
from bt_gasket.backends.ur5.config import RobotConfig

HALF_PI = math.pi / 2


@pytest.mark.parametrize(("arm", "q", "flange"), [
    # all zeros: the arm stretched along -x, the flange at (a2 + a3, -(d4 + d6), d1 - d5),
    # the values Universal Robots give for the zero position
    (UR5, (0, 0, 0, 0, 0, 0), (-0.81725, -0.19145, -0.005491)),
    (UR5E, (0, 0, 0, 0, 0, 0), (-0.8172, -0.2329, 0.0628)),
    # upright (shoulder -90 deg, wrist 1 -90 deg): the arm points straight up
    (UR5, (0, -HALF_PI, 0, -HALF_PI, 0, 0), (0.0, -0.19145, 1.001059)),
    # the base turned 90 deg swings the zero pose about z
    (UR5, (HALF_PI, 0, 0, 0, 0, 0), (0.19145, -0.81725, -0.005491)),
    # wrist 2 at 90 deg: the last link (d6) turns from -y to -x
    (UR5, (0, 0, 0, 0, HALF_PI, 0), (-0.81725 - 0.0823, -0.10915, -0.005491)),
])
def test_forward_kinematics_matches_the_dh_table(arm: ArmModel, q: tuple, flange: tuple) -> None:
    assert forward(arm, q)[:3, 3] == pytest.approx(flange, abs=1e-6)


def test_the_tool_points_down_at_zero_wrist_angles_with_the_flange_tilted_by_wrist_2() -> None:
    # tool-down configurations (wrist 2 at +-90 deg with wrist 1 folded) give a flange z of -1
    t = forward(UR5, (0.3, -1.2, 1.5, -HALF_PI - 0.3, -HALF_PI, 0.0))
    assert t[2, 2] == pytest.approx(-1.0, abs=1e-9)


@pytest.mark.parametrize("arm", [UR5, UR5E])
def test_ik_round_trips_random_reachable_poses(arm: ArmModel) -> None:
    rng = np.random.default_rng(7)
    tcp = (0.0, 0.0, 0.17, 0.0, 0.0, 0.0)
    for _ in range(300):
        q = rng.uniform(-math.pi, math.pi, 6)
        target = forward(arm, q, tcp)
        pose = matrix_pose(target)
        sols = inverse_all(arm, target @ np.linalg.inv(pose_matrix(tcp)))
        assert 1 <= len(sols) <= 8
        for sol in sols:  # every solution puts the TCP there
            assert np.abs(forward(arm, sol, tcp) - target).max() < 1e-6
        back = inverse(arm, pose, q + 1e-3, tcp)  # nearest the joints it came from
        assert np.abs(np.array(back) - q).max() < 1e-5
        assert np.linalg.norm(forward(arm, back, tcp)[:3, 3] - target[:3, 3]) < 1e-6


def test_a_generic_pose_has_all_eight_solutions() -> None:
    q = (0.2, -2.0, 1.2, 0.4, 0.9, 0.3)  # the wrist centre well inside the reach
    sols = inverse_all(UR5, forward(UR5, q))
    assert len(sols) == 8
    assert len({tuple(np.round(s, 6)) for s in sols}) == 8


def test_the_nearest_solution_keeps_whole_turns_of_the_current_joints() -> None:
    q = [0.4 - 2 * math.pi, -1.1, 1.3, -1.7, -1.4, 0.6 - 2 * math.pi]  # base, wrist 3 wound
    back = inverse(UR5, matrix_pose(forward(UR5, q)), q)
    assert back == pytest.approx(q, abs=1e-6)


def test_unreachable_poses_raise_with_the_reason() -> None:
    down = [0.0, 0.0, 0.0, math.pi, 0.0, 0.0]  # tool pointing down
    with pytest.raises(KinematicsError, match="no ur5 joint solution"):
        inverse(UR5, [0.9, 0.3, 0.1, *down[3:]], [0.0] * 6)
    with pytest.raises(KinematicsError, match="base axis"):  # right over the base
        inverse(UR5, [0.0, 0.02, 0.3, *down[3:]], [0.0] * 6, (0, 0, 0.17, 0, 0, 0))


def test_manipulability_vanishes_at_each_singularity_and_not_over_the_table() -> None:
    generic = (0.4, -1.1, 1.3, -1.7, -1.4, 0.6)
    assert manipulability(UR5, generic) > 10 * MANIPULABILITY_MIN
    elbow = (0.4, -1.1, 0.0, -1.7, -1.4, 0.6)  # the forearm in line with the upper arm
    wrist = (0.4, -1.1, 1.3, -1.7, 0.0, 0.6)  # wrist 1 and wrist 3 axes in line
    assert manipulability(UR5, elbow) < 1e-9 and manipulability(UR5, wrist) < 1e-9
    # the default cell: the tool down 4 cm over the middle of the table is well conditioned
    config = RobotConfig()
    pose = [0.0, 0.42, 0.022, math.pi, 0.0, 0.0]
    q = inverse(UR5, pose, list(config.home_joints), config.tcp_offset)
    assert manipulability(UR5, q) > 5 * MANIPULABILITY_MIN


def test_joint_motion_time_uses_the_slowest_joint_and_the_joint_speed_limit() -> None:
    q0 = [0.0] * 6
    q1 = [0.5, 2.0, 0.0, 0.0, 0.0, 0.0]
    # the shoulder's 2 rad at 1 rad/s and 1.4 rad/s^2: trapezoid, 2 / 1 + 1 / 1.4
    assert joint_motion_time(UR5, q0, q1, 1.0, 1.4) == pytest.approx(2.0 + 1 / 1.4)
    # asking for more than the data sheet's 180 deg/s gets 180 deg/s
    fast = joint_motion_time(UR5, q0, q1, 10.0, 100.0)
    assert fast == pytest.approx(2.0 / math.pi + math.pi / 100.0)


def test_default_home_joints_put_the_tool_down_beside_the_base_out_of_view() -> None:
    config = RobotConfig()
    home = config.home_from_joints()
    assert (home.x, home.y, home.z) == pytest.approx((0.25, -0.40, 0.30), abs=1e-3)
    t = forward(UR5, config.home_joints, config.tcp_offset)
    assert t[2, 2] == pytest.approx(-1.0, abs=1e-6)  # tool pointing down
    base = config.world_in_base
    assert math.hypot(home.x + base.x, home.y + base.y) > 0.2  # far from the base axis
    assert config.dry_run_home == home
