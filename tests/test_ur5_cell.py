"""The cell's collision model and the joint-space refusals: nothing is sent for a bad target.

Refusals go through the UR5 backend's public `start` with ur_rtde replaced by a recording
stand-in (the dry-run robot behind a spy), so the tests see exactly which commands would have
reached the robot: none, for every limit.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import pytest

from bt_gasket.backends.arm.cell import Box
from bt_gasket.backends.base import Home, MoveTo, Pose, PressUntil, Servo, Slide
from bt_gasket.backends.ur5.backend import SimulatedClock, UR5Backend
from bt_gasket.backends.ur5.config import RobotConfig, load_robot_config
from bt_gasket.backends.ur5.dryrun import DryRunRobot
from bt_gasket.backends.ur5.frames import CellFrames
from bt_gasket.backends.ur5.rtde_link import RtdeInterfaces
from bt_gasket.errors import ConfigError, SafetyLimitError

MOVES = {"moveL", "moveJ", "servoL", "speedL", "forceMode"}


class Spy:
    """The dry-run robot, recording every method called on it."""

    def __init__(self, robot: DryRunRobot) -> None:
        self.robot = robot
        self.calls: list[str] = []

    def __getattr__(self, name: str) -> Any:
        attr = getattr(self.robot, name)
        if not callable(attr):
            return attr

        def call(*args: Any) -> Any:
            self.calls.append(name)
            return attr(*args)
        return call

    def sent(self) -> list[str]:
        return [c for c in self.calls if c in MOVES]


def spied(config: RobotConfig) -> tuple[UR5Backend, Spy]:
    clock = SimulatedClock()
    w = config.world_in_base
    frames = CellFrames(w.x, w.y, w.z, w.yaw, config.yaw_offset, config.neutral_yaw)
    spy = Spy(DryRunRobot(config, frames, clock.now))
    backend = UR5Backend(config, interfaces=lambda: RtdeInterfaces(spy, spy, spy), clock=clock)
    return backend.connect(), spy


def run(backend: UR5Backend, motion: Any) -> str:
    handle = backend.start(motion)
    for _ in range(3000):
        status, feedback = handle.poll()
        if status.name != "RUNNING":
            assert status.name == "SUCCESS", feedback
            return feedback
        backend.advance(0.02)
    raise AssertionError("still running")


def config(**kw: Any) -> RobotConfig:
    return RobotConfig(gripper={"kind": "none"}, **kw)


def test_home_and_the_middle_of_the_table_are_clear() -> None:
    cfg = config()
    cell = cfg.cell_model()
    assert cell.collision(cfg.home_joints) is None
    backend, spy = spied(cfg)
    run(backend, MoveTo(Pose(0.0, 0.0, 0.05, 0.3), 0.2))
    run(backend, PressUntil())
    assert "servoL" in spy.sent()


@pytest.mark.parametrize(("q", "hit"), [
    ((0.5, 0.3, -1.2, -1.8, 1.57, 0.0), "of the table"),  # the shoulder lowered into the table
    ((0.0, -1.57, 2.5, 2.5, 1.57, 0.0), "forearm would come within 3 mm of the gripper"),
])
def test_collisions_are_named(q: tuple, hit: str) -> None:
    reason = config().cell_model().collision(q)
    assert reason is not None and hit in reason


def test_the_upright_arm_meets_a_camera_mount_over_the_base() -> None:
    cfg = config(cell={"camera_mount": {"center": (0.0, -0.42, 1.05), "size": (0.2, 0.2, 0.1)}})
    upright = (0.0, -math.pi / 2, 0.0, -math.pi / 2, 0.0, 0.0)
    reason = cfg.cell_model().collision(upright)
    assert reason is not None and "camera mount" in reason
    assert config().cell_model().collision(upright) is None  # the default camera is elsewhere


def test_box_distance_is_signed() -> None:
    box = Box("b", (0.0, 0.0, 0.0), (0.2, 0.2, 0.2), yaw=math.pi / 4)
    import numpy as np
    d = box.distance(np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.3], [0.2, 0.0, 0.0]]))
    assert d[0] == pytest.approx(-0.1) and d[1] == pytest.approx(0.2)
    assert d[2] == pytest.approx(0.2 - 0.1 * math.sqrt(2))  # a corner points along x


# --- a target past each limit is refused before any command -----------------------------

@pytest.mark.parametrize(("cfg", "motion", "reason"), [
    # reach: straight over the base, where no tool-down solution exists
    (config(), MoveTo(Pose(0.0, -0.42, 0.2, 0.0), 0.2), "base axis"),
    # a joint limit: wrist 3 may not turn far enough for this yaw
    (config(limits={"joint_limits": [[-6.28, 6.28]] * 5 + [[-1.2, 1.2]]}),
     MoveTo(Pose(0.1, 0.0, 0.1, 1.5), 0.2), "wrist 3 joint"),
    # a singularity: the wrist centre 0.4 mm off the shoulder's axis (manipulability 0.0013,
    # under the default 0.002)
    (config(), MoveTo(Pose(0.1095, -0.42, 0.25, 0.0), 0.2), "near a singularity"),
    # collision: a fixture box in the forearm's way
    (config(cell={"obstacles": [{"center": (0.0, -0.2, 0.35), "size": (0.6, 0.1, 0.1)}]}),
     MoveTo(Pose(0.0, 0.1, 0.05, 0.0), 0.2), "obstacle 1"),
    # a press whose line down runs the gripper into a box on the table
    (config(cell={"obstacles": [{"center": (0.25, -0.4, 0.28), "size": (0.2, 0.2, 0.02)}]}),
     PressUntil(max_travel=0.06), "obstacle 1"),
    # a slide along a line that passes over the base axis
    (config(), Slide.along([(-0.25, -0.40), (0.3, -0.44)]), "base axis"),
])
def test_a_target_past_a_limit_is_refused_and_nothing_is_sent(
        cfg: RobotConfig, motion: Any, reason: str) -> None:
    backend, spy = spied(cfg)
    with pytest.raises(SafetyLimitError, match=reason):
        backend.start(motion)
    assert spy.sent() == []
    assert backend.summary()["refused"] == 1


# --- the policy's servo stream goes through the same joint-space envelope ----------------

def stream(*targets: tuple[float, float, float, float]) -> Servo:
    """A policy-like Servo: two good targets near the middle of the table, then `targets`."""
    return Servo((Pose(0.0, 0.0, 0.12, 0.0), Pose(0.03, 0.01, 0.10, 0.1),
                  *(Pose(*t) for t in targets)), period=0.5, speed=0.1)


@pytest.mark.parametrize(("cfg", "motion", "reason"), [
    # reach: the last target straight over the base (inside the box, no tool-down solution)
    (config(), stream((0.0, -0.42, 0.25, 0.0)), "Servo target 2 .*base axis"),
    # a joint limit: wrist 3 may not turn far enough for the last target's yaw
    (config(limits={"joint_limits": [[-6.28, 6.28]] * 5 + [[-1.2, 1.2]]}),
     stream((0.05, 0.0, 0.1, 1.5)), "Servo target 2 .*wrist 3 joint"),
    # a singularity: the wrist centre 1.6 cm off the shoulder's (manipulability 0.0086)
    (config(limits={"min_manipulability": 0.01}), stream((0.125, -0.42, 0.25, 0.0)),
     "Servo target 2 .*near a singularity"),
    # collision: a fixture on the table that the last target runs the gripper into
    (config(cell={"obstacles": [{"center": (0.15, 0.05, 0.06), "size": (0.08, 0.08, 0.1)}]}),
     stream((0.15, 0.05, 0.06, 0.0)), "Servo target 2 .*obstacle 1"),
])
def test_a_servo_stream_past_a_limit_is_refused_and_nothing_is_sent(
        cfg: RobotConfig, motion: Servo, reason: str) -> None:
    backend, spy = spied(cfg)
    run(backend, MoveTo(Pose(0.0, 0.0, 0.12, 0.0), 0.2))
    spy.calls.clear()
    with pytest.raises(SafetyLimitError, match=reason):
        backend.start(motion)
    assert spy.sent() == []
    assert backend.summary()["refused"] == 1


def test_a_good_servo_stream_runs_and_every_servo_l_is_solved_by_the_guard() -> None:
    backend, spy = spied(config())
    run(backend, MoveTo(Pose(0.0, 0.0, 0.12, 0.0), 0.2))
    guard = backend._require_link().guard
    solved: list[list[float]] = []
    check = guard.joint_space.solve

    def counting(pose: Any, current: Any, what: str) -> list[float]:
        solved.append(list(pose))
        return check(pose, current, what)

    guard.joint_space.solve = counting  # type: ignore[method-assign]
    spy.calls.clear()
    run(backend, stream((0.06, 0.02, 0.08, 0.2)))
    sent = spy.sent()
    assert sent.count("servoL") > 10 and set(sent) == {"servoL"}
    assert len(solved) >= 5  # re-solved every SERVO_RESOLVE_M of the 6 cm stream
    assert backend.tcp_pose().position == pytest.approx([0.06, 0.02, 0.08], abs=2e-3)


def test_home_from_the_table_lifts_straight_up_first() -> None:
    backend, spy = spied(config())
    run(backend, MoveTo(Pose(0.0, 0.0, 0.03, 0.0), 0.2))
    spy.calls.clear()
    run(backend, Home())
    assert spy.sent()[:2] == ["moveL", "moveJ"]
    assert backend.tcp_pose().z == pytest.approx(0.30, abs=1e-3)


def test_the_guard_refuses_a_command_the_motion_checks_never_saw() -> None:
    # a tight joint range set after the motion was planned: the next command is refused
    backend, spy = spied(config())
    handle = backend.start(MoveTo(Pose(0.0, 0.0, 0.05, 0.0), 0.2))
    assert handle.poll()[0].name == "RUNNING"
    guard = backend._require_link().guard
    tight = config(limits={"joint_limits": [[-0.1, 0.1]] * 6})
    guard.joint_space.joint_limits = tight.limits.joint_ranges
    spy.calls.clear()
    with pytest.raises(SafetyLimitError, match="past its limit"):
        backend._require_link().cmd("moveL", [0.0, 0.42, 0.05, math.pi, 0, 0], 0.2, 1.2, True)
    assert spy.sent() == []


def test_robot_yaml_home_pose_must_agree_with_the_joints(tmp_path: Path) -> None:
    path = tmp_path / "robot.yaml"
    path.write_text("dry_run: {home_pose: [0.0, -0.40, 0.30, 0.0]}\n")
    with pytest.raises(ConfigError, match=r"dry_run.*from where home_joints put the TCP"):
        load_robot_config(path)
    path.write_text("home_joints: [-1.0758, -1.5193, -1.6563, -1.5371, 1.5727, 0.4934]\n")
    with pytest.raises(ConfigError, match="outside the workspace box"):
        load_robot_config(path)


# --- bt-gasket check-cell -----------------------------------------------------------------

def test_check_cell_reports_the_reachable_table_and_accepts_the_default_cell(
        capsys: pytest.CaptureFixture) -> None:
    from bt_gasket.cli import main

    assert main(["check-cell", "--grid", "0.1", "--json"]) == 0
    import json
    report = json.loads(capsys.readouterr().out)
    assert report["trials_ok"] and report["trial_points_unreachable"] == []
    assert 0 < report["reachable_points"] < report["table_points"]  # the far corners are not
    assert report["reachable_radius_m"][1] <= 0.85


def test_check_cell_refuses_trials_that_could_draw_under_a_fixture(
        tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    from bt_gasket.cli import main

    path = tmp_path / "robot.yaml"
    path.write_text("cell:\n  obstacles:\n"
                    "    - {center: [0.3, 0.2, 0.15], size: [0.3, 0.3, 0.05]}\n")
    assert main(["check-cell", str(path), "--grid", "0.1"]) == 1
    err = capsys.readouterr().err
    assert "refused:" in err and "obstacle 1" in err
    assert main(["check-cell", str(path), "--grid", "0"]) == 2
    assert "--grid" in capsys.readouterr().err


def test_the_one_pass_path_check_refuses_every_path_the_per_sample_check_refuses() -> None:
    """Random moveL lines over the table and beyond its edges, at random yaws: whatever the
    per-sample walk (IK nearest the last joints, then limits, singularity and collision at
    every sample) refuses, the one-pass check refuses too; where both pass they end at the
    same joints."""
    import numpy as np

    from bt_gasket.backends.arm.kinematics import pose_matrix
    from bt_gasket.backends.ur5.envelope import JointSpace

    cfg = config(cell={"obstacles": [{"center": (0.1, 0.0, 0.1), "size": (0.1, 0.1, 0.2)}]})
    js = JointSpace(cfg)
    w = cfg.world_in_base
    frames = CellFrames(w.x, w.y, w.z, w.yaw, cfg.yaw_offset, cfg.neutral_yaw)
    rng = np.random.default_rng(7)
    outcomes = {"passed": 0, "refused": 0}
    for _ in range(60):
        a, b = (Pose(*rng.uniform([-0.45, -0.5, 0.0], [0.45, 0.45, 0.35]),
                     float(rng.uniform(-1.5, 1.5))) for _ in range(2))
        start, end = frames.to_base(a), frames.to_base(b)
        try:
            q0 = js.solve_any(start, "start")
        except SafetyLimitError:
            continue
        n = max(1, math.ceil(math.dist(start[:3], end[:3]) / 0.01))
        try:
            walked: list[float] | str = js._walk_line(pose_matrix(start), pose_matrix(end), n,
                                                       [q0], "line")[-1]
        except SafetyLimitError as exc:
            walked = str(exc)
        try:
            fast: list[float] | str = js.line(start, end, q0, "line")
        except SafetyLimitError as exc:
            fast = str(exc)
        if isinstance(walked, str):
            assert isinstance(fast, str), (a, b, walked)
            outcomes["refused"] += 1
        elif not isinstance(fast, str):  # (the one pass samples more densely where joints
            assert fast == pytest.approx(walked, abs=1e-6)  # turn fast: it may refuse more)
            outcomes["passed"] += 1
    assert outcomes["passed"] >= 10 and outcomes["refused"] >= 10, outcomes
