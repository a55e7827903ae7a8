"""The UR5 adapter's command sequences and safety cases, against autospec mocks of ur_rtde.

The mocks are `mock.create_autospec` of the real ur_rtde 1.6 classes (so a misspelt command
fails), animated by the dry-run robot so the state they report follows the commands.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Iterator
from unittest import mock

import pytest

rtde_control = pytest.importorskip("rtde_control")
rtde_receive = pytest.importorskip("rtde_receive")
rtde_io = pytest.importorskip("rtde_io")

import py_trees  # noqa: E402
from rtde_mocks import driven_mocks  # noqa: E402

from bt_gasket.backends.arm.kinematics import forward  # noqa: E402
from bt_gasket.backends.base import (  # noqa: E402
    Backend,
    Grasp,
    Home,
    Motion,
    MotionHandle,
    MoveTo,
    Pose,
    PressUntil,
    Release,
    Slide,
    Status,
)
from bt_gasket.backends.ur5.backend import RobotFaultError, SimulatedClock, UR5Backend  # noqa: E402
from bt_gasket.backends.ur5.config import RobotConfig  # noqa: E402
from bt_gasket.backends.ur5.dryrun import DryRunRobot  # noqa: E402
from bt_gasket.backends.ur5.frames import CellFrames  # noqa: E402
from bt_gasket.backends.ur5.rtde_link import RtdeInterfaces  # noqa: E402
from bt_gasket.errors import SafetyLimitError  # noqa: E402
from bt_gasket.executive import run_tree  # noqa: E402
from bt_gasket.skill import MotionSkill  # noqa: E402

MOVES = {"moveL", "moveJ", "servoL", "speedL", "forceMode", "movePath", "moveUntilContact"}


def animated_mocks(config: RobotConfig, clock: SimulatedClock) -> RtdeInterfaces:
    """Autospec mocks of the three interfaces, each method driven by one DryRunRobot."""
    frames = CellFrames(config.world_in_base.x, config.world_in_base.y, config.world_in_base.z,
                        config.world_in_base.yaw, config.yaw_offset, config.neutral_yaw)
    sim = DryRunRobot(config, frames, clock.now)
    mocks = driven_mocks(sim)
    return RtdeInterfaces(*mocks)


def make_backend(config: RobotConfig | None = None) -> tuple[UR5Backend, RtdeInterfaces]:
    config = config or RobotConfig(gripper={"kind": "none"})
    clock = SimulatedClock()
    ifaces = animated_mocks(config, clock)
    backend = UR5Backend(config, interfaces=lambda: ifaces, clock=clock)
    return backend.connect(), ifaces


def run_motion(backend: UR5Backend, motion: Motion, limit: int = 5000) -> tuple[Status, str, dict]:
    handle = backend.start(motion)
    for _ in range(limit):
        status, feedback = handle.poll()
        if status != Status.RUNNING:
            return status, feedback, handle.info
        backend.advance(0.02)
    raise AssertionError(f"{motion} still running after {limit} ticks")


def names(m: mock.Mock) -> list[str]:
    """The commands sent to an interface, in order (state reads left out)."""
    return [c[0] for c in m.method_calls if not c[0].startswith(("is", "get"))]


def test_dry_run_robot_only_uses_real_ur_rtde_names() -> None:
    real = set()
    for cls in (rtde_control.RTDEControlInterface, rtde_receive.RTDEReceiveInterface,
                rtde_io.RTDEIOInterface):
        real |= {n for n in dir(cls) if not n.startswith("_")}
    ours = {n for n in dir(DryRunRobot) if not n.startswith("_")} - {"connected", "outputs"}
    assert ours <= real, f"not in ur_rtde 1.6: {sorted(ours - real)}"


def test_connect_sets_tcp_and_payload_positionally() -> None:
    config = RobotConfig(gripper={"kind": "none"}, payload_kg=1.2, tcp_offset=(0, 0, 0.2, 0, 0, 0))
    backend, ifaces = make_backend(config)
    assert isinstance(backend, Backend)
    assert isinstance(backend.start(Home()), MotionHandle)
    ifaces.control.setTcp.assert_called_once_with([0, 0, 0.2, 0, 0, 0])
    ifaces.control.setPayload.assert_called_once_with(1.2, [0.0, 0.0, 0.06])


def test_move_to_sends_async_move_l_in_the_base_frame_and_waits_for_arrival() -> None:
    backend, ifaces = make_backend()
    target = Pose(0.1, -0.05, 0.08, 0.0)
    status, feedback, _ = run_motion(backend, MoveTo(target, speed=0.1))
    assert status == Status.SUCCESS, feedback
    (pose, speed, accel, asynchronous), _ = ifaces.control.moveL.call_args
    w = backend.config.world_in_base
    assert pose[:3] == pytest.approx([0.1 + w.x, -0.05 + w.y, 0.08 + w.z])
    assert pose[3:] == pytest.approx([math.pi, 0.0, 0.0], abs=1e-9)  # tool down, yaw 0
    assert (speed, accel, asynchronous) == (0.1, 1.2, True)
    reached = backend.tcp_pose()
    assert (reached.x, reached.y, reached.z) == pytest.approx((0.1, -0.05, 0.08))


def test_home_is_an_async_move_j_to_the_configured_joints() -> None:
    backend, ifaces = make_backend()
    run_motion(backend, MoveTo(Pose(0.0, 0.0, 0.2), 0.2))
    q0, start = backend._link.joints(), backend._link.pose()  # type: ignore[union-attr]
    status, _, _ = run_motion(backend, Home(speed=0.1))
    assert status == Status.SUCCESS
    (q, speed, _, asynchronous), _ = ifaces.control.moveJ.call_args
    assert q == list(backend.config.home_joints) and asynchronous is True
    # Home's speed is the tool's, m/s: the widest joint turns in the time the tool would take
    # straight to home at 0.1 m/s (so a Home takes the same robot time as on the twin)
    home = forward(backend.config.arm_model, q, backend.config.tcp_offset)[:3, 3]
    dq = max(abs(a - b) for a, b in zip(q0, q, strict=True))
    assert speed == pytest.approx(dq / (math.dist(start[:3], home) / 0.1))
    assert 0 < speed < backend.config.limits.max_joint_speed


@pytest.mark.parametrize("motion, message", [
    (MoveTo(Pose(0.9, 0.0, 0.1)), "outside the workspace box"),
    (MoveTo(Pose(0.0, 0.0, -0.05)), "outside the workspace box"),
    (MoveTo(Pose(0.0, 0.0, 0.1), speed=0.6), "limits.max_speed"),
    (PressUntil(force_n=90.0), "limits.max_force_n"),
    (PressUntil(speed=0.05), "limits.max_press_speed"),
    (Slide.along([(0.0, 0.0), (0.7, 0.0)]), "Slide path point 1"),
    (Slide.along([(0.0, 0.0)], down_force_n=200.0), "limits.max_force_n"),
    (Home(speed=0.6), "limits.max_speed"),
])
def test_unsafe_motion_is_refused_before_any_command(motion: Motion, message: str) -> None:
    backend, ifaces = make_backend()
    run_motion(backend, MoveTo(Pose(0.0, 0.0, 0.05), 0.2))
    ifaces.control.reset_mock()
    with pytest.raises(SafetyLimitError, match=message):
        backend.start(motion)
    assert not MOVES & set(names(ifaces.control)), names(ifaces.control)
    assert backend.summary()["refused"] == 1


def test_press_zeroes_then_servos_down_in_small_steps_until_the_force() -> None:
    config = RobotConfig(gripper={"kind": "none"}, dry_run={"surface_z": 0.02})
    backend, ifaces = make_backend(config)
    run_motion(backend, MoveTo(Pose(0.0, 0.0, 0.04), 0.1))
    ifaces.control.reset_mock()
    status, feedback, info = run_motion(backend, PressUntil(force_n=40.0, speed=0.01))
    assert status == Status.SUCCESS, feedback
    calls = names(ifaces.control)
    assert calls.index("zeroFtSensor") < calls.index("servoL")
    assert calls[-1] == "servoStop"
    zs = [c.args[0][2] for c in ifaces.control.servoL.call_args_list]
    steps = [a - b for a, b in itertools.pairwise(zs)]
    assert steps == pytest.approx([0.01 * 0.01] * len(steps))  # 0.1 mm per 10 ms
    # contact begins 20 mm up; 40 N on the 20 kN/m pretend surface is 2 mm below it
    assert info["contact_z"] == pytest.approx(0.018, abs=0.001)
    assert info["peak_force"] >= 40.0


def test_press_without_contact_fails_at_the_travel_limit_and_stops() -> None:
    config = RobotConfig(gripper={"kind": "none"}, dry_run={"surface_z": -1.0})
    backend, ifaces = make_backend(config)
    run_motion(backend, MoveTo(Pose(0.0, 0.0, 0.05), 0.1))
    status, feedback, _ = run_motion(backend, PressUntil(max_travel=0.02))
    assert status == Status.FAILURE and "no 40 N contact" in feedback
    assert backend.tcp_pose().z == pytest.approx(0.03, abs=1e-6)
    assert ifaces.control.servoStop.called and ifaces.control.stopL.called


def test_press_travel_stops_at_the_workspace_floor() -> None:
    config = RobotConfig(gripper={"kind": "none"}, dry_run={"surface_z": -1.0},
                         workspace={"zmin": 0.01})
    backend, ifaces = make_backend(config)
    run_motion(backend, MoveTo(Pose(0.0, 0.0, 0.03), 0.1))
    status, _, _ = run_motion(backend, PressUntil(max_travel=0.05))
    assert status == Status.FAILURE
    lowest = min(c.args[0][2] for c in ifaces.control.servoL.call_args_list)
    assert lowest == pytest.approx(backend.frames.z_to_base(0.01))


def test_slide_enters_force_mode_then_follows_the_path_and_leaves_it() -> None:
    config = RobotConfig(gripper={"kind": "none"}, dry_run={"surface_z": 0.02})
    backend, ifaces = make_backend(config)
    run_motion(backend, MoveTo(Pose(0.0, 0.0, 0.03), 0.1))
    ifaces.control.reset_mock()
    path = [(0.0, 0.0), (0.05, 0.0), (0.1, 0.02)]
    status, feedback, info = run_motion(backend, Slide.along(path, down_force_n=20.0, speed=0.05))
    assert status == Status.SUCCESS, feedback
    calls = names(ifaces.control)
    assert calls.index("forceModeSetDamping") < calls.index("forceMode") < calls.index("moveL")
    assert calls.index("moveL") < calls.index("forceModeStop")
    frame, selection, wrench, kind, _ = ifaces.control.forceMode.call_args.args
    assert (frame, selection, wrench, kind) == ([0.0] * 6, [0, 0, 1, 0, 0, 0],
                                                [0.0, 0.0, -20.0, 0.0, 0.0, 0.0], 2)
    rows, asynchronous = ifaces.control.moveL.call_args.args
    assert asynchronous is True and len(rows) == 3 and all(len(r) == 9 for r in rows)
    assert info["mean_force"] == pytest.approx(20.0, abs=0.5)
    end = backend.tcp_pose()
    assert (end.x, end.y) == pytest.approx((0.1, 0.02), abs=1e-6)


def test_a_false_return_becomes_failure_with_a_reason_and_stops() -> None:
    backend, ifaces = make_backend()
    ifaces.control.moveL.side_effect = None
    ifaces.control.moveL.return_value = False
    status, feedback, _ = run_motion(backend, MoveTo(Pose(0.0, 0.0, 0.1), 0.1))
    assert status == Status.FAILURE and "moveL returned False" in feedback
    assert ifaces.control.stopL.called


def test_protective_stop_mid_press_faults_the_backend_and_halts() -> None:
    backend, ifaces = make_backend(RobotConfig(gripper={"kind": "none"},
                                               dry_run={"surface_z": -1.0}))
    run_motion(backend, MoveTo(Pose(0.0, 0.0, 0.05), 0.1))
    handle = backend.start(PressUntil())
    for _ in range(5):
        backend.advance(0.02)
    ifaces.receive.isProtectiveStopped.side_effect = None
    ifaces.receive.isProtectiveStopped.return_value = True
    with pytest.raises(RobotFaultError, match="protective stop"):
        backend.advance(0.02)
    status, feedback = handle.poll()
    assert status == Status.FAILURE and "protective stop" in feedback
    assert ifaces.control.servoStop.called
    with pytest.raises(RobotFaultError):  # nothing more is sent to a stopped robot
        backend.start(MoveTo(Pose(0.0, 0.0, 0.1)))


def test_lost_connection_is_retried_then_fails_safely() -> None:
    config = RobotConfig(gripper={"kind": "none"}, connection={"retries": 2, "retry_delay_s": 0.5})
    backend, ifaces = make_backend(config)
    handle = backend.start(MoveTo(Pose(0.0, 0.0, 0.2), 0.05))
    ifaces.receive.isConnected.side_effect = None
    ifaces.receive.isConnected.return_value = False
    ifaces.receive.reconnect.side_effect = None
    ifaces.receive.reconnect.return_value = False
    with pytest.raises(RobotFaultError, match="2 reconnects failed"):
        backend.advance(0.02)
    assert ifaces.receive.reconnect.call_count == 2
    assert handle.poll()[0] == Status.FAILURE


def test_a_reconnect_that_works_abandons_the_motion_but_not_the_run() -> None:
    backend, ifaces = make_backend()
    handle = backend.start(MoveTo(Pose(0.0, 0.0, 0.2), 0.05))
    ifaces.receive.isConnected.side_effect = [False] + [True] * 1000
    ifaces.receive.reconnect.side_effect = None
    ifaces.receive.reconnect.return_value = True
    backend.advance(0.02)
    assert handle.poll()[0] == Status.FAILURE and "lost" in handle.poll()[1]
    assert run_motion(backend, MoveTo(Pose(0.0, 0.0, 0.2), 0.1))[0] == Status.SUCCESS


class _Descend(MotionSkill):
    """Test skill: move above the table, then press."""

    def motions(self) -> Iterator[Motion]:
        yield MoveTo(Pose(0.0, 0.0, 0.05), 0.1)
        yield PressUntil()


def test_ctrl_c_during_a_run_stops_the_robot_and_the_script() -> None:
    config = RobotConfig(gripper={"kind": "none"}, dry_run={"surface_z": -1.0})
    clock = SimulatedClock()
    ifaces = animated_mocks(config, clock)
    calls = {"n": 0}

    def sleep(dt: float) -> None:
        calls["n"] += 1
        if calls["n"] == 700:  # mid-press (the move takes about 480)
            raise KeyboardInterrupt
        clock.sleep(dt)

    backend = UR5Backend(config, interfaces=lambda: ifaces, clock=clock, sleep=sleep).connect()
    result = run_tree(_Descend(name="descend"), backend, period=0.02, time_limit=60.0)
    assert result.status == "INTERRUPTED"
    control = names(ifaces.control)
    assert "servoL" in control
    assert {"servoStop", "forceModeStop", "stopL", "stopScript"} <= set(control)


def test_grasp_release_and_gripperless_cell() -> None:
    backend, _ = make_backend(RobotConfig(gripper={"kind": "none"}))
    status, feedback, _ = run_motion(backend, Grasp())
    assert status == Status.FAILURE and "no gripper configured" in feedback
    backend2, ifaces = make_backend(RobotConfig(gripper={"kind": "tool_output", "output_pin": 1,
                                                         "actuation_time_s": 0.2}))
    assert run_motion(backend2, Grasp())[0] == Status.SUCCESS
    ifaces.io.setToolDigitalOut.assert_called_with(1, True)
    assert run_motion(backend2, Release())[0] == Status.SUCCESS
    ifaces.io.setToolDigitalOut.assert_called_with(1, False)


def test_tree_run_ends_with_the_fault_reason() -> None:
    backend, ifaces = make_backend(RobotConfig(gripper={"kind": "none"},
                                               dry_run={"surface_z": -1.0}))
    ifaces.receive.isEmergencyStopped.side_effect = [False] * 300 + [True] * 10000
    result = run_tree(_Descend(name="descend"), backend, period=0.02, time_limit=60.0)
    assert result.status == "FAILURE"
    assert "emergency stop" in result.reason
    assert result.summary["fault"] == "emergency stop"
    py_trees.blackboard.Blackboard.storage.clear()


def test_slide_with_nothing_underneath_stops_force_mode_at_the_travel_bound() -> None:
    backend, ifaces = make_backend(RobotConfig(gripper={"kind": "none"},
                                               dry_run={"surface_z": -1.0}))
    run_motion(backend, MoveTo(Pose(0.0, 0.0, 0.2), 0.2))
    # the pretend force mode has no surface to meet: it sinks, as a real one would
    ifaces.receive.getActualTCPPose.side_effect = None
    start = backend.frames.to_base(Pose(0.0, 0.0, 0.2))
    ifaces.receive.getActualTCPPose.return_value = start
    ifaces.receive.getActualTCPForce.side_effect = None
    ifaces.receive.getActualTCPForce.return_value = [0.0] * 6
    handle = backend.start(Slide.along([(0.0, 0.0), (0.1, 0.0)]))
    for dz in (0.0, 0.0, 0.0, 0.0, 0.0, 0.02, 0.05, 0.07):
        ifaces.receive.getActualTCPPose.return_value = [*start[:2], start[2] - dz, *start[3:]]
        backend.advance(0.02)
    status, feedback = handle.poll()
    assert status == Status.FAILURE and "no contact within" in feedback
    assert ifaces.control.forceMode.called and ifaces.control.forceModeStop.called
    assert not any(c.args and isinstance(c.args[0][0], list)
                   for c in ifaces.control.moveL.call_args_list)  # the path never started


def test_a_command_whose_socket_died_fails_with_the_reason() -> None:
    backend, ifaces = make_backend()
    ifaces.control.moveJ.side_effect = RuntimeError("write: Broken pipe")
    status, feedback, _ = run_motion(backend, Home())
    assert status == Status.FAILURE and "moveJ failed: write: Broken pipe" in feedback


def test_stop_and_close_are_idempotent() -> None:
    backend, ifaces = make_backend()
    backend.start(MoveTo(Pose(0.0, 0.0, 0.2), 0.05))
    backend.stop()
    backend.stop()
    backend.close()
    backend.close()
    assert ifaces.control.stopScript.call_count == 1
    assert ifaces.control.disconnect.call_count == 1


class _Overreach(MotionSkill):
    """Test skill: a move past the edge of the table."""

    def motions(self) -> Iterator[Motion]:
        yield MoveTo(Pose(0.0, 0.0, 0.05), 0.1)
        yield MoveTo(Pose(0.0, 0.8, 0.05), 0.1)


def test_a_tree_asking_for_a_target_outside_the_box_fails_with_the_reason() -> None:
    backend, ifaces = make_backend()
    result = run_tree(_Overreach(name="overreach"), backend, period=0.02, time_limit=60.0)
    assert result.status == "FAILURE"
    assert "MoveTo target (0.0000, 0.8000, 0.0500) m is outside the workspace box" in result.reason
    assert ifaces.control.moveL.call_count == 1  # only the first, safe move was sent
    assert result.summary["refused"] == 1
    py_trees.blackboard.Blackboard.storage.clear()
