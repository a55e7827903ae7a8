"""`--dry-run`: a pretend controller that answers ur_rtde's calls and moves in backend time.

It stands in for the control, receive and IO interfaces at once, with the same method names
(tests check them against the real ur_rtde classes), so a dry run exercises exactly the
command sequences a real run sends. Motion is kinematic: moves travel at their commanded
speed, moveJ interpolates joints at the UR's joint speeds (the pose follows by forward
kinematics) and the joints follow Cartesian moves by inverse kinematics; force is a spring
under a flat surface at `dry_run.surface_z` (world), so presses end and force mode settles
where the spring balances the commanded force. With the twin in the loop the contact comes
from the twin instead (`Contact`, set by bt_gasket/backends/shadow.py).
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from bt_gasket.backends.arm.kinematics import (
    KinematicsError,
    forward,
    interpolate_pose,
    inverse,
    joint_motion_time,
    matrix_pose,
    pose_matrix,
)
from bt_gasket.backends.ur5.config import RobotConfig
from bt_gasket.backends.ur5.frames import CellFrames


class Contact(Protocol):
    """What the pretend tool touches: the force at a base-frame pose, and the base z at which
    force mode comes to rest pressing down with a force."""

    def force(self, pose: np.ndarray) -> float: ...

    def rest_z(self, force_n: float) -> float: ...


@dataclass
class SpringSurface:
    """A flat spring under base z = surface (none when surface is far below the table)."""

    surface: float
    stiffness: float

    def force(self, pose: np.ndarray) -> float:
        return self.stiffness * max(0.0, self.surface - float(pose[2]))

    def rest_z(self, force_n: float) -> float:
        return self.surface - force_n / self.stiffness


@dataclass
class _AsyncStatus:
    running: bool

    def isAsyncOperationRunning(self) -> bool:
        return self.running


class DryRunRobot:
    """Kinematic stand-in for RTDEControlInterface, RTDEReceiveInterface and RTDEIOInterface."""

    def __init__(self, config: RobotConfig, frames: CellFrames, now: Callable[[], float]) -> None:
        self._now = now
        self._t = now()
        self._arm = config.arm_model
        self._tcp = list(config.tcp_offset)
        self._accel = config.limits.joint_acceleration
        self._home = frames.to_base(config.dry_run_home)
        self._pose = np.array(self._home, dtype=float)
        self._q = np.array(config.home_joints, dtype=float)
        self._q_pose = self._pose.copy()  # the pose _q was solved at
        self.contact: Contact = SpringSurface(frames.z_to_base(config.dry_run.surface_z),
                                              config.dry_run.stiffness)
        self._queue: list[tuple[np.ndarray, float]] = []  # (target pose, speed)
        self._joint_move: tuple[np.ndarray, np.ndarray, float, float] | None = None
        self._force_mode_n: float | None = None
        self._ft_zero = 0.0
        self.connected = True
        self.outputs: dict[tuple[str, int], bool] = {}

    # --- simulation --------------------------------------------------------------------------

    def _advance(self) -> None:
        t = self._now()
        dt, self._t = max(0.0, t - self._t), t
        if self._joint_move is not None:
            q0, q1, t0, duration = self._joint_move
            u = min(1.0, (t - t0) / duration)
            self._q = q0 + (q1 - q0) * u
            self._pose = np.array(matrix_pose(forward(self._arm, self._q, self._tcp)))
            self._q_pose = self._pose.copy()
            if u >= 1.0:
                self._joint_move = None
            return
        while self._queue and dt > 0:
            target, speed = self._queue[0]
            delta = target[:3] - self._pose[:3]
            if self._force_mode_n is not None:
                delta[2] = 0.0
            dist = float(np.linalg.norm(delta))
            step = speed * dt
            if step >= dist:
                self._pose[:2] = target[:2]
                if self._force_mode_n is None:
                    self._pose[2] = target[2]
                self._pose[3:] = target[3:]
                self._queue.pop(0)
                self._follow_joints()
                dt -= dist / speed if speed > 0 else dt
            else:
                self._pose[:3] += delta / dist * step
                dt = 0.0
        if self._force_mode_n is not None:
            self._pose[2] = self.contact.rest_z(self._force_mode_n)

    def _follow_joints(self) -> None:
        """Solve the joints at the current pose from the last ones, along the straight line
        between them in 1 cm steps (moves are straight lines), so they never jump branch."""
        if np.array_equal(self._pose, self._q_pose) or not np.isfinite(self._pose).all():
            return
        a, b = pose_matrix(self._q_pose), pose_matrix(self._pose)
        n = max(1, math.ceil(float(np.linalg.norm(b[:3, 3] - a[:3, 3])) / 0.01))
        q = list(self._q)
        # the envelope refuses targets without a solution; there the last joints stay
        with contextlib.suppress(KinematicsError):
            for k in range(1, n + 1):
                q = inverse(self._arm, matrix_pose(interpolate_pose(a, b, k / n)), q, self._tcp)
            self._q = np.array(q)
        self._q_pose = self._pose.copy()

    def _contact_force(self) -> float:
        return self.contact.force(self._pose)

    # --- control interface -------------------------------------------------------------------

    def moveL(self, pose: Sequence, speed: float = 0.25, acceleration: float = 1.2,
              asynchronous: bool = False) -> bool:
        self._advance()
        if pose and isinstance(pose[0], Sequence):  # the path overload: rows of 9
            self._queue = [(np.array(row[:6], float), float(row[6])) for row in pose]
        else:
            self._queue = [(np.array(pose, float), float(speed))]
        return True

    def moveJ(self, q: Sequence[float], speed: float = 1.05, acceleration: float = 1.4,
              asynchronous: bool = False) -> bool:
        self._advance()
        self._follow_joints()
        self._queue = []
        duration = max(joint_motion_time(self._arm, self._q, q, speed, acceleration), 0.1)
        self._joint_move = (self._q.copy(), np.array(q, float), self._t, duration)
        return True

    def getAsyncOperationProgressEx(self) -> _AsyncStatus:
        self._advance()
        return _AsyncStatus(bool(self._queue) or self._joint_move is not None)

    def servoL(self, pose: Sequence[float], speed: float, acceleration: float,
               time: float, lookahead_time: float, gain: float) -> bool:
        self._advance()
        self._queue = []
        self._pose = np.array(pose, float)
        return True

    def forceMode(self, task_frame: Sequence[float], selection: Sequence[int],
                  wrench: Sequence[float], kind: int, limits: Sequence[float]) -> bool:
        self._advance()
        self._force_mode_n = abs(float(wrench[2])) if selection[2] else None
        return True

    def forceModeStop(self) -> bool:
        self._advance()
        self._force_mode_n = None
        return True

    def zeroFtSensor(self) -> bool:
        self._advance()
        self._ft_zero = self._contact_force()
        return True

    def _halt(self, *_: float) -> bool:
        self._advance()
        self._queue = []
        self._joint_move = None
        return True

    stopL = _halt
    stopJ = _halt
    speedStop = _halt
    servoStop = _halt

    def stopScript(self) -> None:
        self._halt()

    def forceModeSetDamping(self, damping: float) -> bool:
        return True

    def forceModeSetGainScaling(self, scaling: float) -> bool:
        return True

    def setTcp(self, tcp: Sequence[float]) -> bool:
        return True

    def setPayload(self, mass: float, cog: Sequence[float]) -> bool:
        return True

    def setWatchdog(self, min_frequency: float) -> bool:
        return True

    def kickWatchdog(self) -> bool:
        return True

    def isProgramRunning(self) -> bool:
        return True

    # --- receive interface -------------------------------------------------------------------

    def getActualTCPPose(self) -> list[float]:
        self._advance()
        return [float(v) for v in self._pose]

    def getActualTCPForce(self) -> list[float]:
        self._advance()
        return [0.0, 0.0, self._contact_force() - self._ft_zero, 0.0, 0.0, 0.0]

    def getActualQ(self) -> list[float]:
        self._advance()
        self._follow_joints()
        return [float(v) for v in self._q]

    def getSafetyMode(self) -> int:
        return 1

    def getRobotMode(self) -> int:
        return 7

    def isProtectiveStopped(self) -> bool:
        return False

    def isEmergencyStopped(self) -> bool:
        return False

    # --- io interface ------------------------------------------------------------------------

    def setToolDigitalOut(self, pin: int, level: bool) -> bool:
        self.outputs[("tool", pin)] = level
        return True

    def setStandardDigitalOut(self, pin: int, level: bool) -> bool:
        self.outputs[("standard", pin)] = level
        return True

    # --- every interface ---------------------------------------------------------------------

    def isConnected(self) -> bool:
        return self.connected

    def reconnect(self) -> bool:
        self.connected = True
        return True

    def disconnect(self) -> None:
        self.connected = False


