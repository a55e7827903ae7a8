"""The real ur_rtde receive and IO interfaces against a loopback fake RTDE server.

The fake (tests/fake_rtde_server.py) runs in its own process because ur_rtde's constructors
hold the GIL. RTDEControlInterface also needs the controller's script and dashboard ports,
so it stays an autospec mock here. ur_rtde's RTDE port 30004 is fixed: when something else
holds it, these tests skip and say so.
"""

from __future__ import annotations

import socket
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from unittest import mock

import pytest

rtde_control = pytest.importorskip("rtde_control")
rtde_receive = pytest.importorskip("rtde_receive")
rtde_io = pytest.importorskip("rtde_io")

sys.path.insert(0, str(Path(__file__).parent))

from fake_rtde_server import RTDE_PORT, FakeRtdeServer, default_state  # noqa: E402

from bt_gasket.backends.base import Pose, PressUntil, Status  # noqa: E402
from bt_gasket.backends.ur5.backend import RobotFaultError, SimulatedClock, UR5Backend  # noqa: E402
from bt_gasket.backends.ur5.config import RobotConfig  # noqa: E402
from bt_gasket.backends.ur5.rtde_link import RtdeInterfaces, connect_rtde  # noqa: E402
from bt_gasket.errors import BackendNotConnectedError  # noqa: E402

HOST = "127.0.0.1"


def port_in_use() -> bool:
    with socket.socket() as s:
        s.settimeout(0.5)
        return s.connect_ex((HOST, RTDE_PORT)) == 0


def wait_for(condition: Callable[[], bool], what: str, limit: float = 5.0) -> None:
    """Wait until the receive thread has seen what the fake now sends (bounded)."""
    end = time.monotonic() + limit
    while not condition():
        if time.monotonic() > end:
            raise AssertionError(f"never saw {what} within {limit} s")
        time.sleep(0.005)


def test_connect_fails_with_a_clear_error_after_bounded_retries() -> None:
    if port_in_use():
        pytest.skip(f"{HOST}:{RTDE_PORT} is in use by another program")
    sleeps: list[float] = []
    config = RobotConfig(connection={"retries": 2, "retry_delay_s": 0.25})
    with pytest.raises(BackendNotConnectedError, match="after 3 attempts"):
        connect_rtde(HOST, config.connection, sleeps.append)
    assert sleeps == [0.25, 0.25]


@pytest.fixture(scope="module")
def server() -> Iterator[FakeRtdeServer]:
    if port_in_use():
        pytest.skip(f"{HOST}:{RTDE_PORT} is in use by another program")
    fake = FakeRtdeServer()
    why = fake.start()
    if why is not None:
        pytest.skip(why)
    yield fake
    fake.stop()


def control_mock() -> mock.Mock:
    control = mock.create_autospec(rtde_control.RTDEControlInterface, instance=True)
    for name in ("isConnected", "isProgramRunning", "moveL", "servoL", "zeroFtSensor",
                 "servoStop", "forceModeStop", "setTcp", "setPayload"):
        getattr(control, name).return_value = True
    control.getAsyncOperationProgressEx.return_value.isAsyncOperationRunning.return_value = False
    return control


@pytest.fixture
def cell(server: FakeRtdeServer) -> Iterator[tuple[UR5Backend, mock.Mock]]:
    server.set(**default_state())
    control = control_mock()
    receive = rtde_receive.RTDEReceiveInterface(HOST)
    io = rtde_io.RTDEIOInterface(HOST)
    config = RobotConfig(gripper={"kind": "tool_output", "output_pin": 1,
                                  "actuation_time_s": 0.0})
    backend = UR5Backend(config, interfaces=lambda: RtdeInterfaces(control, receive, io),
                         clock=SimulatedClock())
    backend.connect()
    yield backend, control
    backend.close()
    control.stopScript.assert_called()


def test_pose_and_force_come_from_the_receive_interface(server: FakeRtdeServer,
                                                        cell: tuple[UR5Backend, mock.Mock]
                                                        ) -> None:
    backend, _ = cell
    world = Pose(0.12, -0.03, 0.07, 0.4)
    server.set(actual_TCP_pose=backend.frames.to_base(world),
               actual_TCP_force=[3.0, 0.0, 4.0, 0.1, 0.0, 0.0])
    wait_for(lambda: abs(backend.tcp_force() - 5.0) < 1e-9, "the 5 N force")
    seen = backend.tcp_pose()
    assert (seen.x, seen.y, seen.z, seen.yaw) == pytest.approx((0.12, -0.03, 0.07, 0.4))


def test_protective_stop_seen_on_the_receive_interface_stops_a_press(
        server: FakeRtdeServer, cell: tuple[UR5Backend, mock.Mock]) -> None:
    backend, control = cell
    server.set(actual_TCP_pose=backend.frames.to_base(Pose(0.0, 0.0, 0.05)))
    wait_for(lambda: abs(backend.tcp_pose().z - 0.05) < 1e-9, "the start pose")
    handle = backend.start(PressUntil(force_n=40.0))
    for _ in range(3):
        backend.advance(0.02)
    assert control.servoL.call_count >= 3 and handle.poll()[0] == Status.RUNNING
    server.set(safety_mode=3, safety_status_bits=1 | 4)
    wait_for(lambda: backend._link.receive.isProtectiveStopped(), "the protective stop")
    with pytest.raises(RobotFaultError, match="protective stop"):
        backend.advance(0.02)
    status, feedback = handle.poll()
    assert status == Status.FAILURE and "protective stop" in feedback
    control.servoStop.assert_called()
    control.stopL.assert_called()
    assert backend.summary()["fault"] == "protective stop"


def test_tool_output_gripper_goes_through_the_real_io_interface(
        server: FakeRtdeServer, cell: tuple[UR5Backend, mock.Mock]) -> None:
    from bt_gasket.backends.base import Grasp

    backend, _ = cell
    handle = backend.start(Grasp())
    backend.advance(0.02)
    assert handle.poll()[0] == Status.SUCCESS

    def sent() -> list[dict]:
        return [entry[1] for entry in server.log()
                if entry[0] == "input" and "tool_digital_output_mask" in entry[1]]

    wait_for(lambda: bool(sent()), "the tool output packet")
    assert sent()[-1]["tool_digital_output_mask"] == 0b10
    assert sent()[-1]["tool_digital_output"] == 0b10


def test_a_servo_stream_is_checked_in_joint_space_before_any_servo_l(
        server: FakeRtdeServer, cell: tuple[UR5Backend, mock.Mock]) -> None:
    """The policy's Servo through the real receive interface: the actual pose and joints the
    fake sends are where the joint-space check starts; a stream whose last target would turn
    wrist 3 past its limit sends nothing, a good one is streamed."""
    from bt_gasket.backends.base import Servo
    from bt_gasket.errors import SafetyLimitError

    backend, control = cell
    start = Pose(0.0, 0.0, 0.12, 0.0)
    js = backend.safety.joint_space
    q = js.solve(backend.frames.to_base(start), backend.config.home_joints, "start")
    server.set(actual_TCP_pose=backend.frames.to_base(start), actual_q=q)
    wait_for(lambda: abs(backend.tcp_pose().z - 0.12) < 1e-9, "the start pose")
    limits = list(js.joint_limits)
    js.joint_limits[5] = (q[5] - 1.0, q[5] + 1.0)  # a cell whose wrist 3 may turn +-1 rad
    try:
        bad = Servo((Pose(0.01, 0.0, 0.12, 0.3), Pose(0.02, 0.0, 0.12, 1.4)), period=0.2)
        with pytest.raises(SafetyLimitError, match=r"Servo target 1 .*wrist 3 joint"):
            backend.start(bad)
        control.servoL.assert_not_called()
        good = Servo((Pose(0.01, 0.0, 0.12, 0.3), Pose(0.02, 0.0, 0.12, 0.6)), period=0.2)
        backend.start(good)
        backend.advance(0.02)
        assert control.servoL.call_count >= 1
    finally:
        js.joint_limits[:] = limits
