"""The UR arm in the twin (`--arm ur5`): its kinematics, its refusals before any motion, its
timing, and a shipped tree run with it."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from py_trees.common import Status
from pydantic import BaseModel, ConfigDict

from bt_gasket.backends.arm.cell import (
    DEFAULT_HOME_JOINTS,
    DEFAULT_TCP,
    DEFAULT_WORLD_IN_BASE,
    default_boxes,
)
from bt_gasket.backends.arm.kinematics import UR5, UR5E, forward, pose_matrix
from bt_gasket.backends.base import Home, Motion, MoveTo, Pose
from bt_gasket.backends.mujoco import MujocoBackend
from bt_gasket.backends.ur5.config import RobotConfig
from bt_gasket.errors import SafetyLimitError
from bt_gasket.executive import run_tree
from bt_gasket.geometry.workspace import HOME
from bt_gasket.skill import MotionSkill
from bt_gasket.tree import load_tree, load_tree_string

pytestmark = pytest.mark.twin
TREES = Path(__file__).resolve().parents[1] / "trees"


@pytest.fixture(scope="module")
def twin() -> Iterator[MujocoBackend]:
    backend = MujocoBackend("straight", seed=0, arm="ur5")
    yield backend
    backend.close()


def body_pose(backend: MujocoBackend, name: str) -> np.ndarray:
    import mujoco  # after bt_gasket.backends.mujoco, which picks the headless GL backend

    mujoco.mj_kinematics(backend.model, backend.data)
    i = mujoco.mj_name2id(backend.model, mujoco.mjtObj.mjOBJ_BODY, name)
    t = np.eye(4)
    t[:3, :3] = backend.data.xmat[i].reshape(3, 3)
    t[:3, 3] = backend.data.xpos[i]
    return t


def run_motion(backend: MujocoBackend, motion: Motion, limit: float = 30.0) -> tuple[Status, float]:
    handle = backend.start(motion)
    start = backend.clock.now()
    while handle.poll()[0] == Status.RUNNING and backend.clock.now() - start < limit:
        backend.advance(0.02)
    return handle.poll()[0], backend.clock.now() - start


def test_the_default_cell_is_robot_yaml_s() -> None:
    """The twin mounts its arm where robot.yaml's defaults put the robot, with its TCP."""
    config = RobotConfig()
    w = config.world_in_base
    assert (w.x, w.y, w.z, w.yaw) == DEFAULT_WORLD_IN_BASE
    assert tuple(config.tcp_offset) == DEFAULT_TCP
    assert tuple(config.home_joints) == DEFAULT_HOME_JOINTS
    robot_boxes = {b.name: b for b in config.cell_model().boxes}
    for box in default_boxes():
        assert robot_boxes[box.name] == box


@pytest.mark.parametrize("q", [
    [0.0] * 6,
    [0.0, -math.pi / 2, 0.0, -math.pi / 2, 0.0, 0.0],
    [0.4, -1.2, 1.7, -2.1, -1.5708, 0.9],
    [-1.0, -2.0, -1.0, 0.5, 1.0, 3.0],
])
def test_the_flange_in_the_scene_is_the_dh_model_s(twin: MujocoBackend, q: list[float]) -> None:
    arm = twin.arm
    assert arm is not None
    saved = list(arm.q)
    try:
        arm.q = list(q)
        arm.pose_bodies(twin.data)
        flange = body_pose(twin, "arm_flange")
        expected = arm.base @ forward(UR5, q)
        assert flange[:3, 3] == pytest.approx(expected[:3, 3], abs=1e-9)
        assert flange[:3, :3] == pytest.approx(expected[:3, :3], abs=1e-9)
        if not any(q):  # the published zero pose: flange at (-0.817, -0.191, -0.005) m in base
            base = np.linalg.inv(arm.base) @ flange
            assert base[:3, 3] == pytest.approx([-0.81725, -0.19145, -0.005491], abs=1e-5)
        # the last capsule (the gripper's body) starts at the flange, along the tool axis
        g = twin.model.geom("arm_gripper").id
        axis = twin.data.geom_xmat[g].reshape(3, 3)[:, 2]
        half = twin.model.geom_size[g][1]
        ends = [twin.data.geom_xpos[g] + s * half * axis for s in (-1, 1)]
        assert min(np.linalg.norm(e - flange[:3, 3]) for e in ends) < 1e-6
    finally:
        arm.q = saved
        arm.pose_bodies(twin.data)


def test_the_arm_carries_the_hand_at_the_tcp_offset(twin: MujocoBackend) -> None:
    status, _ = run_motion(twin, MoveTo(Pose(0.12, 0.05, 0.12, 0.6), speed=0.2))
    assert status == Status.SUCCESS
    twin.capture("overhead")  # a render poses the arm where the hand is now
    tcp = body_pose(twin, "arm_flange") @ pose_matrix(DEFAULT_TCP)
    hand = twin.tcp_pose()
    assert tcp[:3, 3] == pytest.approx(hand.position, abs=1e-3)
    assert tcp[:3, 2] == pytest.approx([0.0, 0.0, -1.0], abs=1e-6)  # the tool points down
    assert math.atan2(tcp[1, 0], tcp[0, 0]) == pytest.approx(hand.yaw, abs=2e-3)


def test_a_ur5e_arm_follows_its_own_dh_table() -> None:
    backend = MujocoBackend("curved", seed=1, arm="ur5e")
    try:
        arm = backend.arm
        assert arm is not None and arm.model is UR5E
        flange = body_pose(backend, "arm_flange")
        tcp = flange @ pose_matrix(DEFAULT_TCP)
        assert tcp[:3, 3] == pytest.approx(HOME.position, abs=1e-6)
        assert flange == pytest.approx(arm.base @ forward(UR5E, arm.q), abs=1e-9)
    finally:
        backend.close()


def test_a_move_takes_the_robot_s_time(twin: MujocoBackend) -> None:
    """moveL at 0.2 m/s with 1.2 m/s^2: the cruise plus one ramp; without the arm, the
    floating hand moves the same trapezoid."""
    run_motion(twin, MoveTo(Pose(0.0, 0.0, 0.15, 0.0), speed=0.2))
    _, took = run_motion(twin, MoveTo(Pose(0.2, 0.0, 0.15, 0.0), speed=0.2))
    assert took == pytest.approx(0.2 / 0.2 + 0.2 / 1.2, abs=0.03)
    hand = MujocoBackend("straight", seed=0)
    try:
        run_motion(hand, MoveTo(Pose(0.0, 0.0, 0.15, 0.0), speed=0.2))
        _, free = run_motion(hand, MoveTo(Pose(0.2, 0.0, 0.15, 0.0), speed=0.2))
    finally:
        hand.close()
    assert free == pytest.approx(0.2 / 0.2 + 0.2 / 1.2, abs=0.03)  # the same moveL trapezoid


def test_a_turn_of_the_wrist_is_timed_at_the_joint_speed_limit(twin: MujocoBackend) -> None:
    """A short move with a large yaw: wrist 3 at the UR5's 180 deg/s bounds its time."""
    run_motion(twin, MoveTo(Pose(0.0, 0.0, 0.15, 0.0), speed=0.2))
    twin.capture("overhead")  # a render solves the arm for the hand's pose now
    start = list(twin.arm.q) if twin.arm is not None else []
    _, took = run_motion(twin, MoveTo(Pose(0.0, 0.0, 0.16, 1.5), speed=0.2))
    twin.capture("overhead")
    assert twin.arm is not None
    turned = max(abs(a - b) for a, b in zip(start, twin.arm.q, strict=True))
    assert turned == pytest.approx(1.5, abs=0.02)
    # the floating hand would take 1.5 rad / 1.5 rad/s; the arm's wrist is faster (pi rad/s),
    # so its 1 cm at 0.2 m/s plus the ramp or the wrist's turn bounds it, not the hand's rate
    assert took >= max(turned / math.pi, 0.01 / 0.2) - 0.02


@pytest.mark.parametrize("target, code, words", [
    (Pose(0.0, -0.42, 0.30, 0.0), "out_of_reach", "out of reach"),
    (Pose(0.0, -0.40, 0.02, 0.0), "collision", "would come within"),
    (Pose(0.45, -0.30, 0.30, 0.0), "joint_limit", "past its limit"),
    # the wrist centre 0.4 mm off the shoulder's axis: manipulability 0.0013 < 0.002
    (Pose(0.1095, -0.42, 0.25, 0.0), "singularity", "near a singularity"),
])
def test_a_target_the_arm_cannot_take_is_refused_before_any_motion(
        twin: MujocoBackend, target: Pose, code: str, words: str) -> None:
    assert twin.arm is not None
    run_motion(twin, MoveTo(Pose(0.1, 0.0, 0.15, 0.0), speed=0.2))
    limits = list(twin.arm.checks.joint_limits)
    if code == "joint_limit":  # a cell whose base joint may turn only +-0.3 rad (cables)
        here = twin.arm.q[0]
        twin.arm.checks.joint_limits[0] = (here - 0.3, here + 0.3)
    before = twin.tcp_pose()
    refused = twin.arm.refusals
    try:
        with pytest.raises(SafetyLimitError, match=words) as err:
            twin.start(MoveTo(target, speed=0.2))
    finally:
        twin.arm.checks.joint_limits[:] = limits
    assert getattr(err.value, "failure_code", None) == code
    assert twin.arm.refusals == refused + 1
    twin.advance(0.5)
    after = twin.tcp_pose()
    assert math.dist(before.position, after.position) < 1e-6  # nothing moved


def test_home_is_checked_and_timed_as_the_robot_s_move_j(twin: MujocoBackend) -> None:
    run_motion(twin, MoveTo(Pose(-0.2, 0.1, 0.04, 0.0), speed=0.2))
    status, took = run_motion(twin, Home(speed=0.25))
    assert status == Status.SUCCESS
    assert twin.tcp_pose().position == pytest.approx(HOME.position, abs=2e-3)
    twin.capture("overhead")
    assert twin.arm is not None
    assert twin.arm.q == pytest.approx(twin.arm.home_q, abs=1e-3)  # the same branch as it left
    # lift 4 cm, then a moveJ no faster than the tool's straight line at 0.25 m/s
    straight = math.dist((-0.2, 0.1, 0.08), HOME.position) / 0.25
    assert took >= 0.04 / 0.25 + straight


def test_home_past_the_base_axis_is_the_robot_s_move_j_not_a_line(twin: MujocoBackend) -> None:
    """From the far side of the base, the straight line to home passes over the base axis
    (no tool-down solution there); the robot's Home is a moveJ, which never meets it, and
    so is the twin's check: Home passes and ends on the home joints."""
    assert twin.arm is not None
    for pose in (Pose(-0.2, -0.1, 0.15, 0.0), Pose(-0.25, -0.42, 0.10, 0.0)):
        status, _ = run_motion(twin, MoveTo(pose, speed=0.3))
        assert status == Status.SUCCESS
    refused = twin.arm.refusals
    status, _ = run_motion(twin, Home(speed=0.25))
    assert status == Status.SUCCESS and twin.arm.refusals == refused
    twin.capture("overhead")
    assert twin.arm.q == pytest.approx(twin.arm.home_q, abs=1e-3)


class ReachFor(MotionSkill):
    """Move to one fixed point (a test skill)."""

    class Params(BaseModel):
        model_config = ConfigDict(extra="forbid")
        x: float
        y: float
        z: float

    params: Params

    def motions(self) -> Iterator[Motion]:
        p = self.params
        yield MoveTo(Pose(p.x, p.y, p.z, 0.0), speed=0.1)


def test_the_tick_log_names_a_refusal(twin: MujocoBackend, tmp_path: Path) -> None:
    tree = """
root:
  sequence:
    name: reach
    children:
      - test_twin_arm:ReachFor: {name: over the base, x: 0.0, y: -0.42, z: 0.3}
"""
    root = load_tree_string(tree, trust=["test_twin_arm"])
    before = twin.tcp_pose()
    log = tmp_path / "ticks.jsonl"
    result = run_tree(root, twin, time_limit=5, log_path=log)
    assert result.status == "FAILURE"
    assert "out of reach" in result.reason
    failures = [json.loads(line) for line in log.read_text().splitlines()
                if "last_failure" in line]
    assert any("out_of_reach" in json.dumps(f) for f in failures)
    assert math.dist(before.position, twin.tcp_pose().position) < 1e-6


def test_binary_plus_runs_on_the_twin_with_the_arm() -> None:
    backend = MujocoBackend("straight", seed=0, arm="ur5")
    try:
        result = run_tree(load_tree(TREES / "binary_plus.yaml"), backend, time_limit=40)
        assert backend.arm is not None
        assert result.status == "TIMEOUT", result.reason  # still working at the limit
        assert result.counters["skill_runs"] > 5  # looked, planned, picked, placed, pressed
        assert backend.arm.refusals == 0, result.reason
        # the arm followed the hand all along: its flange carries the TCP where the hand is
        backend.capture("overhead")
        tcp = body_pose(backend, "arm_flange") @ pose_matrix(DEFAULT_TCP)
        assert tcp[:3, 3] == pytest.approx(backend.tcp_pose().position, abs=2e-3)
    finally:
        backend.close()


def test_the_arm_is_in_the_renders_and_out_of_the_overhead_look_from_home() -> None:
    hand = MujocoBackend("straight", seed=0)
    arm = MujocoBackend("straight", seed=0, arm="ur5")
    try:
        a, b = (t.capture("record").image.astype(int) for t in (hand, arm))
        assert int((np.abs(a - b).max(axis=2) > 8).sum()) > 5000  # the video shows the arm
        a, b = (t.capture("overhead").image.astype(int) for t in (hand, arm))
        differs = np.abs(a - b).max(axis=2) > 8
        # from home only the base at the image's edge shows (under 1 % of the pixels), in
        # the rows beyond the table's reachable area
        assert 0 < differs.sum() < 0.01 * differs.size
        rows = np.flatnonzero(differs.any(axis=1))
        assert rows.min() > 0.9 * differs.shape[0] or rows.max() < 0.1 * differs.shape[0]
    finally:
        hand.close()
        arm.close()


def test_an_unknown_arm_is_one_line_and_exit_2(tmp_path: Path) -> None:
    done = subprocess.run([sys.executable, "-m", "bt_gasket.cli", "run",
                           str(TREES / "binary_plus.yaml"), "--arm", "ur10", "--no-live"],
                          cwd=tmp_path, capture_output=True, text=True, timeout=120, check=False)
    assert done.returncode == 2 and "Traceback" not in done.stderr
    lines = done.stderr.strip().splitlines()
    assert "--arm" in lines[-1] and "ur10" in lines[-1]


def test_a_hand_yaw_that_winds_on_does_not_wind_the_wrist_past_its_limit(
        twin: MujocoBackend) -> None:
    """The robot folds a target's yaw by whole half turns (symmetric jaws); the twin's arm
    too, so eight moves turning the hand 1 rad each way (8 rad in all) and Home pass."""
    assert twin.arm is not None
    refused = twin.arm.refusals
    for k in range(1, 9):
        status, _ = run_motion(twin, MoveTo(Pose(0.05 * (k % 2), 0.0, 0.15, 1.0 * k), speed=0.5))
        assert status == Status.SUCCESS
    twin.capture("overhead")
    assert abs(twin.arm.q[5]) < math.pi  # far from its +-2 pi limit after 8 rad of yaw
    status, _ = run_motion(twin, Home(speed=0.25))
    assert status == Status.SUCCESS and twin.arm.refusals == refused


def test_trials_run_with_the_arm_and_their_records_say_which(tmp_path: Path) -> None:
    """`bt-gasket trials --arm ur5`: the trial runs with the arm (its Home and looks checked,
    none refused); the record names the arm and its refusals, and the settings fingerprint
    differs from the floating hand's, so a resumed batch never mixes the two."""
    from bt_gasket.cli import main

    records = {}
    for arm in ("none", "ur5"):
        out = tmp_path / arm
        argv = ["trials", str(TREES / "common.yaml"), "--channel", "straight", "-n", "1",
                "--seed", "2", "--time-limit", "20", "--jobs", "1", "--no-images", "--quiet",
                "--out", str(out), "--arm", arm]
        assert main(argv) == 0
        (records[arm],) = [json.loads(line)
                           for line in (out / "trials.jsonl").read_text().splitlines()]
    hand, arm = records["none"], records["ur5"]
    assert hand["arm"] == "none" and "arm_refusals" not in hand
    assert arm["arm"] == "ur5" and arm["arm_refusals"] == 0
    assert arm["status"] == hand["status"] == "SUCCESS", (arm["reason"], hand["reason"])
    assert arm["fingerprint"] != hand["fingerprint"]
