"""`bt-gasket run TREE --backend ur5 --dry-run --images DIR`: the whole command stream, offline.

The overhead image is drawn from the straight channel's definition (perception's synthetic
scenes), with its camera.yaml beside it, exactly as a folder of twin renders would be.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import cv2
import pytest

from bt_gasket.backends.base import Home, MoveTo, Pose, PressUntil, Release
from bt_gasket.backends.preview import main as preview_main
from bt_gasket.backends.preview import preview
from bt_gasket.backends.shadow import TwinShadowBackend
from bt_gasket.backends.ur5.backend import UR5Backend
from bt_gasket.backends.ur5.config import RobotConfig
from bt_gasket.backends.ur5.envelope import JointSpace
from bt_gasket.backends.ur5.frames import CellFrames
from bt_gasket.backends.ur5.stream import (
    CommandStream,
    read_stream,
    recorded_motions,
    targets_outside,
)
from bt_gasket.cli import main
from bt_gasket.geometry.channels import Pose2D, channel_def
from bt_gasket.perception.calibration import save_camera
from bt_gasket.perception.synthetic import draw_scene, overhead_camera, smooth_curve

ROOT = Path(__file__).parent.parent


@pytest.fixture(scope="module")
def scene(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("overhead")
    camera = overhead_camera(640, 480, fovy_deg=43.0)
    rope = smooth_curve((-0.3, -0.15), (0.3, -0.2), 0.05)
    frame = draw_scene(camera, channel_def("straight"), Pose2D(0.0, 0.05, 0.2), rope)
    cv2.imwrite(str(folder / "000.png"), cv2.cvtColor(frame.image, cv2.COLOR_RGB2BGR))
    save_camera(camera, folder / "camera.yaml")
    return folder


def test_dry_run_of_binary_plus_streams_every_command_inside_the_box(
        scene: Path, tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    stream = tmp_path / "run.jsonl"
    code = main(["run", str(ROOT / "trees" / "binary_plus_open_loop.yaml"), "--backend", "ur5",
                 "--dry-run", "--images", str(scene), "--stream", str(stream), "--no-live"])
    out = capsys.readouterr().out
    # A still image cannot show the rope going in, so the trees' final vision check may refuse
    # the assembly; the command stream must still hold the whole plan.
    refused = re.search(r"FAILURE\s+check_assembled -- gasket in the channel along \d+%", out)
    assert code == 0 or (code == 1 and refused), out[-2000:]
    assert "plan_done -- 20/20 steps" in out and "dry_run: True" in out
    records = read_stream(stream)
    motions = [type(m).__name__ for m in recorded_motions(records)]
    # Binary+ on an open channel: 9 pick-place-press steps, reinforcing presses, 2 slides
    assert motions.count("Grasp") == 9 and motions.count("Slide") == 2
    assert motions.count("PressUntil") >= 9
    config = RobotConfig()
    assert targets_outside(records, config.box) == []
    # independently of the backend's own target records: every pose sent to the robot
    frames = CellFrames(config.world_in_base.x, config.world_in_base.y, config.world_in_base.z,
                        config.world_in_base.yaw)
    sent = 0
    for r in records:
        if r["kind"] == "rtde" and r["cmd"] in ("moveL", "servoL"):
            rows = r["args"][0] if isinstance(r["args"][0][0], list) else [r["args"][0]]
            for row in rows:
                p = frames.to_world(row[:6])
                assert config.box.contains(p.x, p.y, p.z), (r, p)
                sent += 1
    assert sent > 500  # presses servo only their last 9 mm (issue 16), ~1000 in all
    # joint by joint: the stream replayed from home_joints through the shared joint-space
    # check, every moveJ along its joint line and every moveL and servoL target along the line
    # from the one before (reach, robot.yaml's joint limits, manipulability, collision with
    # the cell, at every sample), on the IK branch the arm is on
    joint_space = JointSpace(config)
    q = list(config.home_joints)
    pose = joint_space.tcp_pose(q)
    lines = turns = 0
    for r in records:
        if r["kind"] != "rtde":
            continue
        if r["cmd"] == "moveJ":
            joint_space.joint_line(q, r["args"][0], "moveJ")
            q, pose = list(r["args"][0]), joint_space.tcp_pose(r["args"][0])
            turns += 1
        elif r["cmd"] in ("moveL", "servoL"):
            rows = r["args"][0] if isinstance(r["args"][0][0], list) else [r["args"][0]]
            for row in rows:
                q = joint_space.line(pose, row[:6], q, f"{r['cmd']} at t = {r['t']}")
                pose = list(row[:6])
                lines += 1
        for i, (a, (lo, hi)) in enumerate(zip(q, config.limits.joint_ranges, strict=True)):
            assert lo <= a <= hi, (i, a, r)
    assert lines == sent and turns >= 2  # Home at the start and at the end
    assert q == pytest.approx(list(config.home_joints), abs=1e-6)  # the run ends at home
    commands = {r["cmd"] for r in records if r["kind"] == "rtde"}
    assert {"moveL", "moveJ", "servoL", "zeroFtSensor", "forceMode", "forceModeStop",
            "stopScript"} <= commands


def test_dry_run_prints_the_stream_when_no_file_is_given(scene: Path,
                                                         capsys: pytest.CaptureFixture) -> None:
    tree = Path(scene) / "home.yaml"
    tree.write_text("version: 1\nroot:\n  home: {}\n")
    code = main(["run", str(tree), "--backend", "ur5", "--dry-run", "--images", str(scene),
                 "--no-live"])
    lines = [json.loads(x) for x in capsys.readouterr().out.splitlines() if x.startswith("{")]
    assert code == 0
    assert [r["cmd"] for r in lines if r["kind"] == "rtde"][:3] == ["setTcp", "setPayload",
                                                                  "moveJ"]


def test_a_recorded_stream_replays_on_another_backend(tmp_path: Path) -> None:
    path = tmp_path / "s.jsonl"
    robot = UR5Backend(RobotConfig(), dry_run=True, stream=CommandStream(path)).connect()
    plan = [Home(), MoveTo(Pose(0.1, 0.0, 0.08, 0.3), 0.2), Release(),
            MoveTo(Pose(0.9, 0.0, 0.08), 0.2)]  # the last one is refused and not recorded
    for motion in plan:
        try:
            handle = robot.start(motion)
        except ValueError:
            continue
        while handle.poll()[0].name == "RUNNING":
            robot.advance(0.02)
    robot.close()
    replayed = list(recorded_motions(read_stream(path)))
    assert replayed == plan[:3]
    other = UR5Backend(RobotConfig(), dry_run=True).connect()
    steps = preview(replayed, other)
    assert [s.status for s in steps] == ["SUCCESS"] * 3
    end = other.tcp_pose()
    assert (end.x, end.y, end.z) == pytest.approx((0.1, 0.0, 0.08))


def test_preview_on_the_twin(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    pytest.importorskip("mujoco")
    path = tmp_path / "s.jsonl"
    robot = UR5Backend(RobotConfig(), dry_run=True, stream=CommandStream(path)).connect()
    for motion in (Home(), MoveTo(Pose(0.05, 0.0, 0.1, 0.0), 0.2)):
        handle = robot.start(motion)
        while handle.poll()[0].name == "RUNNING":
            robot.advance(0.02)
    robot.close()
    assert preview_main([str(path), "--channel", "straight"]) == 0
    out = capsys.readouterr().out
    assert "2 motions, 0 not successful" in out


def test_dry_run_with_the_twin_in_the_loop_sees_the_twin(
        tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    pytest.importorskip("mujoco")
    tree = tmp_path / "look.yaml"
    tree.write_text("version: 1\nroot:\n  sequence:\n    children:\n      - home: {}\n"
                    "      - perceive: {}\n")
    stream = tmp_path / "s.jsonl"
    code = main(["run", str(tree), "--backend", "ur5", "--dry-run", "--twin", "--channel",
                 "straight", "--seed", "0", "--stream", str(stream), "--no-live"])
    out = capsys.readouterr().out
    assert code == 0, out[-1500:]  # no camera is configured: the frame came from the twin
    assert "straight channel" in out and "twin: {'alignment'" in out
    records = read_stream(stream)
    assert [type(m).__name__ for m in recorded_motions(records)] == ["Home"]
    assert [r["cmd"] for r in records if r["kind"] == "rtde"][:3] == [
        "setTcp", "setPayload", "moveJ"]


def test_the_shadowed_robot_feels_the_twin_and_fails_when_it_finds_nothing() -> None:
    # its own pretend surface (2 cm) does not count: the "twin" (a second pretend robot here)
    # has none, so the press finds nothing on either side and the run is told so
    robot = UR5Backend(RobotConfig(dry_run={"surface_z": 0.02}), dry_run=True).connect()
    twin = UR5Backend(RobotConfig(dry_run={"surface_z": -1.0}), dry_run=True).connect()
    both = TwinShadowBackend(robot, twin)
    for motion in (MoveTo(Pose(0.0, 0.0, 0.045), 0.2), PressUntil()):
        handle = both.start(motion)
        while handle.poll()[0].name == "RUNNING":
            both.advance(0.02)
    status, feedback = handle.poll()
    assert status.name == "FAILURE" and "PressUntil: no 40 N contact" in feedback
    assert handle.robot.poll()[0].name == handle.twin.poll()[0].name == "FAILURE"
    assert both.summary()["twin"]["motions"] == {"MoveTo": 1, "PressUntil": 1}
    both.close()


def test_a_press_ends_on_the_robot_when_the_twin_meets_its_force(tmp_path: Path) -> None:
    path = tmp_path / "s.jsonl"
    robot = UR5Backend(RobotConfig(dry_run={"surface_z": -1.0}), dry_run=True,
                       stream=CommandStream(path)).connect()
    twin = UR5Backend(RobotConfig(dry_run={"surface_z": 0.02}), dry_run=True).connect()
    both = TwinShadowBackend(robot, twin)
    for motion in (MoveTo(Pose(0.0, 0.0, 0.045), 0.2), PressUntil()):
        handle = both.start(motion)
        while handle.poll()[0].name == "RUNNING":
            both.advance(0.02)
    assert handle.poll()[0].name == "SUCCESS"
    assert handle.info["contact_z"] < 0.02  # the twin's spring, 2 mm deep at 40 N
    assert robot.tcp_pose().z == pytest.approx(twin.tcp_pose().z, abs=0.002)
    both.close()
    sent = [r["cmd"] for r in read_stream(path) if r["kind"] == "rtde"]
    assert "servoStop" in sent[sent.index("zeroFtSensor"):]


def test_twin_needs_a_dry_run(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    tree = tmp_path / "home.yaml"
    tree.write_text("version: 1\nroot:\n  home: {}\n")
    assert main(["run", str(tree), "--backend", "ur5", "--twin"]) == 2
    assert "--twin only goes with --dry-run" in capsys.readouterr().err
