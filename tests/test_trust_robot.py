"""robot.yaml numbers and the safety envelope (issue 19, item 5): nothing non-finite, out of
range or outside the arm's reach reaches ur_rtde, and the tool always points down."""

from __future__ import annotations

import json
import math
from collections.abc import Iterator
from pathlib import Path
from unittest import mock

import pytest

rtde_control = pytest.importorskip("rtde_control")
rtde_receive = pytest.importorskip("rtde_receive")
rtde_io = pytest.importorskip("rtde_io")

import py_trees  # noqa: E402
from rtde_mocks import driven_mocks  # noqa: E402
from scipy.spatial.transform import Rotation  # noqa: E402

from bt_gasket.backends.base import (  # noqa: E402
    Home,
    Motion,
    MoveTo,
    Pose,
    PressUntil,
    Slide,
    Status,
)
from bt_gasket.backends.ur5.backend import SimulatedClock, UR5Backend  # noqa: E402
from bt_gasket.backends.ur5.config import RobotConfig, load_robot_config  # noqa: E402
from bt_gasket.backends.ur5.dryrun import DryRunRobot  # noqa: E402
from bt_gasket.backends.ur5.frames import CellFrames  # noqa: E402
from bt_gasket.backends.ur5.rtde_link import RtdeInterfaces  # noqa: E402
from bt_gasket.backends.ur5.stream import CommandStream  # noqa: E402
from bt_gasket.cli import main  # noqa: E402
from bt_gasket.errors import ConfigError, SafetyLimitError  # noqa: E402
from bt_gasket.executive import run_tree  # noqa: E402
from bt_gasket.skill import MotionSkill  # noqa: E402

MOTION_COMMANDS = {"moveL", "moveJ", "servoL", "speedL", "servoJ", "speedJ", "forceMode"}
HOME_TREE = "version: 1\nroot:\n  sequence:\n    children:\n      - home: {}\n"


def frames_of(config: RobotConfig) -> CellFrames:
    w = config.world_in_base
    return CellFrames(w.x, w.y, w.z, w.yaw, config.yaw_offset, config.neutral_yaw)


def mocked_backend(config: RobotConfig, tilt_deg: float = 0.0) -> tuple[UR5Backend, mock.Mock]:
    """The backend over autospec mocks of ur_rtde, animated by the dry-run robot, whose tool
    starts tilted by tilt_deg about the base x axis."""
    clock = SimulatedClock()
    sim = DryRunRobot(config, frames_of(config), clock.now)
    if tilt_deg:
        down = Rotation.from_rotvec(sim._pose[3:6])
        sim._pose[3:6] = (Rotation.from_euler("x", tilt_deg, degrees=True) * down).as_rotvec()
    mocks = driven_mocks(sim)
    backend = UR5Backend(config, interfaces=lambda: RtdeInterfaces(*mocks), clock=clock)
    return backend.connect(), mocks[0]


def sent(control: mock.Mock) -> list[str]:
    return [c[0] for c in control.method_calls if c[0] in MOTION_COMMANDS]


@pytest.mark.parametrize("text, field", [
    ("yaw_offset: .nan", "yaw_offset"),
    ("neutral_yaw: .inf", "neutral_yaw"),
    ("neutral_yaw: 1.0e+9", "neutral_yaw"),
    ("world_in_base: {x: .nan}", "world_in_base.x"),
    ("world_in_base: {z: -.inf}", "world_in_base.z"),
    ("world_in_base: {y: 100}", "world_in_base.y"),
    ("home_joints: [.nan, -1.5, -1.6, -1.5, 1.5, 0.5]", "home_joints"),
    ("home_joints: [7.0, -1.5, -1.6, -1.5, 1.5, 0.5]", "home_joints"),
    ("tcp_offset: [0, 0, .nan, 0, 0, 0]", "tcp_offset"),
    ("tcp_offset: [0, 0, 5.0, 0, 0, 0]", "tcp_offset"),
    ("payload_cog: [0, .inf, 0]", "payload_cog"),
    ("payload_kg: .nan", "payload_kg"),
    ("workspace: {xmax: .inf}", "workspace.xmax"),
    ("workspace: {xmin: -100, xmax: 100}", "workspace.xmin"),
    ("workspace: {zmin: -0.1}", "workspace.zmin"),
    ("workspace: {xmin: -0.9, xmax: 0.9}", "reach"),
    ("dry_run: {home_pose: [0, -0.4, .nan, 0]}", "dry_run.home_pose"),
    ("press: {timeout_s: .inf}", "press.timeout_s"),
    ("connection: {frequency: .nan}", "connection.frequency"),
])
def test_non_finite_or_unphysical_numbers_are_refused_naming_the_field(
        tmp_path: Path, capsys: pytest.CaptureFixture, text: str, field: str) -> None:
    robot = tmp_path / "robot.yaml"
    robot.write_text(text + "\n")
    with pytest.raises(ConfigError) as info:
        load_robot_config(robot)
    assert field in str(info.value) and "\n" not in str(info.value)
    tree = tmp_path / "t.yaml"
    tree.write_text(HOME_TREE)
    stream = tmp_path / "stream.jsonl"
    code = main(["run", str(tree), "--backend", "ur5", "--dry-run", "--robot", str(robot),
                 "--no-live", "--stream", str(stream)])
    err = capsys.readouterr().err
    assert code == 2 and field in err and "Traceback" not in err
    assert not stream.exists() or "rtde" not in stream.read_text()


def test_the_example_robot_file_still_loads() -> None:
    config = load_robot_config(Path(__file__).parent.parent / "examples" / "robot.yaml")
    assert config.workspace.zmin == 0.0


def test_a_target_inside_the_box_but_beyond_the_arms_reach_is_refused() -> None:
    # The default box's far corner lies 0.92 m from the base: inside the box, out of reach.
    backend, control = mocked_backend(RobotConfig(gripper={"kind": "none"}))
    with pytest.raises(SafetyLimitError, match="reach"):
        backend.start(MoveTo(Pose(0.49, 0.34, 0.05)))
    assert sent(control) == []


def test_every_move_l_points_the_tool_straight_down() -> None:
    backend, control = mocked_backend(RobotConfig(gripper={"kind": "none"}, yaw_offset=1.0,
                                                  neutral_yaw=-2.0))
    for yaw in (0.0, 1.3, -2.9, 3.1):
        handle = backend.start(MoveTo(Pose(0.05, -0.1, 0.1, yaw), 0.2))
        while handle.poll()[0] == Status.RUNNING:
            backend.advance(0.02)
    poses = [c.args[0] for c in control.method_calls if c[0] == "moveL"]
    assert len(poses) == 4
    for pose in poses:
        axis = Rotation.from_rotvec(pose[3:6]).apply([0.0, 0.0, 1.0])
        assert axis == pytest.approx([0.0, 0.0, -1.0], abs=1e-9)


def test_a_press_from_a_tilted_tool_is_refused_before_the_servo_moves() -> None:
    # The press servos from the pose the robot reports; a tool leaning 30 deg (a bumped wrist,
    # a wrong tcp_offset) must not be driven into the table.
    backend, control = mocked_backend(RobotConfig(gripper={"kind": "none"}), tilt_deg=30.0)
    handle = backend.start(PressUntil(force_n=20.0))
    for _ in range(50):
        if handle.poll()[0] != Status.RUNNING:
            break
        backend.advance(0.02)
    status, feedback = handle.poll()
    assert status == Status.FAILURE and "deg from straight down" in feedback
    assert "servoL" not in sent(control)


def test_a_slide_from_a_tilted_tool_sends_no_path() -> None:
    backend, control = mocked_backend(RobotConfig(gripper={"kind": "none"}), tilt_deg=25.0)
    handle = backend.start(Slide.along([(0.1, -0.1), (0.15, -0.1)]))  # reachable from home
    for _ in range(200):
        if handle.poll()[0] != Status.RUNNING:
            break
        backend.advance(0.02)
    assert handle.poll()[0] == Status.FAILURE
    assert "moveL" not in sent(control)


def test_set_tcp_and_payload_go_through_the_envelope() -> None:
    # A config built without validation (as a library user might) still cannot send NaN.
    bad = RobotConfig.model_construct(**{**dict(RobotConfig(gripper={"kind": "none"})),
                                         "tcp_offset": (0.0, 0.0, math.nan, 0.0, 0.0, 0.0)})
    with pytest.raises(SafetyLimitError, match="setTcp"):
        mocked_backend(bad)
    bad = RobotConfig.model_construct(**{**dict(RobotConfig(gripper={"kind": "none"})),
                                         "home_joints": (0.0, -1.5, math.inf, -1.5, 1.5, 0.5)})
    backend, control = mocked_backend(bad)
    with pytest.raises(SafetyLimitError, match="home_joints"):
        backend.start(Home())
    assert sent(control) == []


class _FarCorner(MotionSkill):
    """Test skill: a safe move, then one to the box's far corner, out of the arm's reach."""

    def motions(self) -> Iterator[Motion]:
        yield MoveTo(Pose(0.0, 0.0, 0.05), 0.1)
        yield MoveTo(Pose(0.49, 0.34, 0.05), 0.1)


def test_a_dry_run_refuses_an_unreachable_target_and_streams_no_motion(tmp_path: Path) -> None:
    stream_path = tmp_path / "stream.jsonl"
    config = RobotConfig(gripper={"kind": "none"})
    backend = UR5Backend(config, dry_run=True, stream=CommandStream(stream_path)).connect()
    try:
        result = run_tree(_FarCorner(name="far corner"), backend, time_limit=60.0)
    finally:
        backend.close()
        py_trees.blackboard.Blackboard.storage.clear()
    assert result.status == "FAILURE" and "reach" in result.reason, result.reason
    records = [json.loads(x) for x in stream_path.read_text().splitlines()]
    assert any(r["kind"] == "refused" and "reach" in r["reason"] for r in records)
    moves = [r["args"][0] for r in records if r["kind"] == "rtde" and r["cmd"] == "moveL"]
    assert len(moves) == 1  # the safe one
