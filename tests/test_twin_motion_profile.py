"""The twin's moves as a UR moveL runs them: a trapezoid from rest to rest, in the UR's time,
with and without the arm, and the Binary run it no longer tears."""

from __future__ import annotations

import math
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from py_trees.common import Status

from bt_gasket.backends.base import Motion, MoveTo, Pose
from bt_gasket.backends.mujoco import MujocoBackend
from bt_gasket.backends.mujoco.motions import MOVE_ACCELERATION, trapezoid_time
from bt_gasket.cli import main

pytestmark = pytest.mark.twin
ACC = 1.2  # m/s^2, the UR's moveL default (robot.yaml)
TREES = Path(__file__).resolve().parents[1] / "trees"


@pytest.fixture(scope="module")
def hand() -> Iterator[MujocoBackend]:
    backend = MujocoBackend("straight", seed=0, arm="none")
    yield backend
    backend.close()


@pytest.fixture(scope="module")
def arm() -> Iterator[MujocoBackend]:
    backend = MujocoBackend("straight", seed=0, arm="ur5")
    yield backend
    backend.close()


def step_through(backend: MujocoBackend, motion: Motion) -> tuple[Status, float, np.ndarray]:
    """Run a motion one physics step at a time: its status, its backend time and the tool's
    positions, one per step (the first before it starts)."""
    handle = backend.start(motion)
    start = backend.clock.now()
    points = [backend.tcp_pose().position]
    while handle.poll()[0] == Status.RUNNING and backend.clock.now() - start < 10.0:
        backend.advance(backend.dt)
        points.append(backend.tcp_pose().position)
    return handle.poll()[0], backend.clock.now() - start, np.asarray(points)


def test_the_ur_s_moveL_acceleration_is_the_default() -> None:
    assert MOVE_ACCELERATION == ACC
    assert trapezoid_time(0.2, 0.2, ACC) == pytest.approx(0.2 / 0.2 + 0.2 / ACC)
    assert trapezoid_time(0.01, 0.2, ACC) == pytest.approx(2 * math.sqrt(0.01 / ACC))


def test_a_move_ramps_up_and_down_and_ends_at_rest(hand: MujocoBackend) -> None:
    """No step jumps the tool's speed by much more than acceleration * dt (the old constant
    speed path jumped from rest to 0.2 m/s and back in one step), it cruises at the speed,
    and it ends at rest on the target."""
    step_through(hand, MoveTo(Pose(0.0, 0.0, 0.15, 0.0), speed=0.2))
    hand.advance(0.3)  # come to rest
    target = Pose(0.2, 0.0, 0.15, 0.0)
    status, took, points = step_through(hand, MoveTo(target, speed=0.2))
    assert status == Status.SUCCESS
    dt = hand.dt
    speed = np.linalg.norm(np.diff(points, axis=0), axis=1) / dt
    jumps = np.abs(np.diff(speed))
    assert jumps.max() <= ACC * dt * 1.5 + 2e-3, (jumps.max(), ACC * dt)
    assert speed.max() == pytest.approx(0.2, abs=0.01)
    assert speed[0] <= 2 * ACC * dt + 2e-3 and speed[-1] <= 2 * ACC * dt + 2e-3
    hand.advance(0.2)
    assert np.linalg.norm(hand.tcp_pose().position - target.position) < 1e-3
    assert took == pytest.approx(trapezoid_time(0.2, 0.2, ACC), abs=dt + 1e-9)


@pytest.mark.parametrize("target", [
    Pose(0.2, 0.0, 0.15, 0.0),  # cruises at the speed
    Pose(0.2, 0.0, 0.16, 0.0),  # a short move: a triangle that never reaches it
    Pose(0.0, 0.1, 0.2, 0.0),  # a diagonal
])
def test_a_move_takes_the_arm_s_movel_time_within_a_step(arm: MujocoBackend,
                                                         target: Pose) -> None:
    """The arm times a MoveTo as the UR's moveL; the twin's trapezoid takes that time."""
    here = Pose(0.0, 0.0, 0.15, 0.0)  # where the hand is commanded to, the arm's start
    step_through(arm, MoveTo(here, speed=0.25))
    arm.advance(0.3)  # come to rest
    arm.capture("overhead")  # a render solves the arm's joints for the hand's pose now
    assert arm.arm is not None
    qs = arm.arm._line(here, target, "test line")  # the arm's own moveL timing
    dist = math.dist(here.position, target.position)
    expected = arm.arm._line_time(qs, dist, 0.25)
    status, took, _ = step_through(arm, MoveTo(target, speed=0.25))
    assert status == Status.SUCCESS
    assert took == pytest.approx(expected, abs=arm.dt + 1e-9)
    assert took >= trapezoid_time(dist, 0.25, ACC) - arm.dt


def test_binary_straight_206_passes_the_end_of_its_first_carry(
        capsys: pytest.CaptureFixture[str]) -> None:
    """With the arm, this run's rope diverged at 5.26 s, the dead stop ending its first carry
    at the UR's speed; with ramps it runs to the 20 s limit."""
    code = main(["run", str(TREES / "binary.yaml"), "--channel", "straight", "--seed", "206",
                 "--no-live", "--time-limit", "20"])
    out = capsys.readouterr().out
    assert "diverge" not in out.lower(), out[-2000:]
    assert code != 0 and "time limit of 20 s" in out, out[-2000:]
