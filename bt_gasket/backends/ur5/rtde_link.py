"""The three ur_rtde interfaces behind one object that checks and logs every command.

ur_rtde reports most failures by returning False (protective stop, script not running,
controller not ready), takes positional arguments only, and raises RuntimeError when its
socket dies. `RtdeLink.cmd` turns a False or a raise into a BackendError naming the command,
and writes every command to the command stream before it is sent.
"""

from __future__ import annotations

import contextlib
import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from bt_gasket.backends.ur5.config import ConnectionSettings
from bt_gasket.backends.ur5.stream import CommandStream
from bt_gasket.errors import BackendError, BackendNotConnectedError, ConfigError

# getSafetyMode(): 1 NORMAL, 2 REDUCED are fine; 3 PROTECTIVE_STOP, 4 RECOVERY,
# 5 SAFEGUARD_STOP, 6 SYSTEM_EMERGENCY_STOP, 7 ROBOT_EMERGENCY_STOP, 8 VIOLATION, 9 FAULT.
SAFETY_MODES = {1: "normal", 2: "reduced", 3: "protective stop", 4: "recovery",
                5: "safeguard stop", 6: "system emergency stop", 7: "robot emergency stop",
                8: "safety violation", 9: "safety fault", 10: "validate joint id",
                11: "undefined", 12: "automatic mode safeguard stop",
                13: "system three-position enabling stop"}
ROBOT_MODE_RUNNING = 7


@dataclass
class RtdeInterfaces:
    control: Any
    receive: Any
    io: Any


def connect_rtde(host: str, settings: ConnectionSettings,
                 sleep: Callable[[float], None] = time.sleep) -> RtdeInterfaces:
    """Open receive, control and IO interfaces to host, retrying a bounded number of times."""
    try:
        import rtde_control
        import rtde_io
        import rtde_receive
    except ImportError:
        raise ConfigError("the ur5 backend needs ur_rtde: pip install 'bt-gasket[robot]' "
                          "(or use --dry-run)") from None

    flags = rtde_control.RTDEControlInterface.FLAG_UPLOAD_SCRIPT
    if settings.upper_range_registers:
        flags |= rtde_control.RTDEControlInterface.FLAG_UPPER_RANGE_REGISTERS
    last = ""
    for attempt in range(settings.retries + 1):
        if attempt:
            sleep(settings.retry_delay_s)
        opened: list[Any] = []
        try:
            opened.append(rtde_receive.RTDEReceiveInterface(
                host, settings.frequency, [], False, settings.upper_range_registers))
            opened.append(rtde_control.RTDEControlInterface(host, settings.frequency, flags))
            opened.append(rtde_io.RTDEIOInterface(host, False, settings.upper_range_registers))
            receive, control, io = opened
            return RtdeInterfaces(control, receive, io)
        except RuntimeError as exc:
            last = str(exc).strip()
            for iface in opened:  # do not leave half a connection open between attempts
                with contextlib.suppress(RuntimeError):
                    iface.disconnect()
    raise BackendNotConnectedError(
        f"cannot connect to the UR controller at {host} after {settings.retries + 1} "
        f"attempts: {last} (is the robot on, in remote control, and the IP right?)")


class RtdeLink:
    """Checked, logged access to the robot. Commands raise BackendError; reads never log."""

    def __init__(self, interfaces: RtdeInterfaces, stream: CommandStream,
                 now: Callable[[], float],
                 guard: Callable[[str, tuple[Any, ...]], None] | None = None) -> None:
        self.interfaces = interfaces
        self.stream = stream
        self.now = now
        self.guard = guard  # the safety envelope's last check; raises to refuse a command

    @property
    def control(self) -> Any:
        return self.interfaces.control

    @property
    def receive(self) -> Any:
        return self.interfaces.receive

    @property
    def io(self) -> Any:
        return self.interfaces.io

    def _call(self, interface: str, target: Any, name: str, args: tuple[Any, ...]) -> Any:
        if self.guard is not None:
            self.guard(name, args)
        self.stream.rtde(self.now(), interface, name, args)
        try:
            result = getattr(target, name)(*args)
        except RuntimeError as exc:
            raise BackendError(f"ur_rtde {name} failed: {exc}") from None
        if result is False:
            raise BackendError(
                f"ur_rtde {name} returned False: the controller refused it (protective stop, "
                "control script not running, or not ready)")
        return result

    def cmd(self, name: str, *args: Any) -> Any:
        """A command on the control interface; False or a raise becomes BackendError."""
        return self._call("control", self.control, name, args)

    def io_cmd(self, name: str, *args: Any) -> Any:
        return self._call("io", self.io, name, args)

    def try_cmd(self, name: str, *args: Any) -> str | None:
        """A best-effort command (while stopping): the error message, or None when it worked."""
        try:
            self.cmd(name, *args)
        except BackendError as exc:
            return str(exc)
        return None

    # --- reads -------------------------------------------------------------------------------

    def pose(self) -> list[float]:
        return list(self.receive.getActualTCPPose())

    def force_vector(self) -> list[float]:
        return list(self.receive.getActualTCPForce())

    def force(self) -> float:
        f = self.force_vector()
        return math.sqrt(f[0] ** 2 + f[1] ** 2 + f[2] ** 2)

    def joints(self) -> list[float]:
        return list(self.receive.getActualQ())

    def async_running(self) -> bool:
        return bool(self.control.getAsyncOperationProgressEx().isAsyncOperationRunning())

    def fault(self) -> str | None:
        """Why the robot cannot be commanded now (stop, mode, lost link), or None."""
        if not self.receive.isConnected():
            return "lost the RTDE receive connection"
        if not self.control.isConnected():
            return "lost the RTDE control connection"
        if self.receive.isEmergencyStopped():
            return "emergency stop"
        if self.receive.isProtectiveStopped():
            return "protective stop"
        mode = int(self.receive.getSafetyMode())
        if mode not in (1, 2):
            return f"safety mode {mode} ({SAFETY_MODES.get(mode, 'unknown')})"
        robot_mode = int(self.receive.getRobotMode())
        if robot_mode != ROBOT_MODE_RUNNING:
            return f"robot mode {robot_mode} (not running: power or brakes off?)"
        if not self.control.isProgramRunning():
            return "the ur_rtde control script is not running on the controller"
        return None

    def lost_connection(self) -> bool:
        return not (self.receive.isConnected() and self.control.isConnected())

    def reconnect(self) -> bool:
        """One reconnect attempt of every interface; True when all are connected again."""
        ok = True
        for iface in (self.receive, self.control, self.io):
            try:
                if not iface.isConnected():
                    ok = bool(iface.reconnect()) and ok
            except RuntimeError:
                ok = False
        return ok

    def disconnect(self) -> None:
        for iface in (self.control, self.io, self.receive):
            with contextlib.suppress(RuntimeError):
                iface.disconnect()
