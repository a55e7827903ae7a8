"""Motions on the robot as non-blocking handles, advanced one control step at a time.

`begin()` sends the first commands; the backend calls `step()` every control period inside
`advance()` (never inside a tick), and skills only `poll()` and `cancel()`. A False from
ur_rtde, a force over its cap, a timeout or a cancel halts what the handle commanded
(stopL, servoStop, forceModeStop, stopJ) and ends it with FAILURE and the reason.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from py_trees.common import Status

from bt_gasket.backends.arm.kinematics import forward, home_joint_speed
from bt_gasket.backends.base import MotionHandleBase, Pose
from bt_gasket.backends.ur5.config import RobotConfig
from bt_gasket.backends.ur5.frames import CellFrames
from bt_gasket.backends.ur5.gripper import Gripper
from bt_gasket.backends.ur5.rtde_link import RtdeLink

STOP_L_DECELERATION = 10.0  # m/s^2, ur_rtde's default for stopL
STOP_J_DECELERATION = 2.0  # rad/s^2
ARRIVAL_GRACE_S = 0.3  # an async move may not report running at once
CONTACT_FRACTION = 0.8  # a slide starts along its path once this share of its force is felt
HOME_LIFT_Z = 0.08  # m above the table: Home first rises straight to here (the twin's LIFT_Z)


@dataclass
class MotionContext:
    link: RtdeLink
    config: RobotConfig
    frames: CellFrames
    now: Callable[[], float]
    gripper: Gripper | None


class UrMotion(MotionHandleBase):
    """A motion in progress; see the module docstring for its life."""

    label = "motion"

    def __init__(self, ctx: MotionContext) -> None:
        super().__init__(f"{self.label} starting")
        self.ctx = ctx
        self.link = ctx.link
        self.started_at = ctx.now()

    def begin(self) -> None:  # pragma: no cover - every motion overrides it
        raise NotImplementedError

    def step(self) -> None:  # pragma: no cover
        raise NotImplementedError

    def halt(self) -> None:
        """Stop the robot motion this handle commanded (best effort, never raises)."""
        self.link.try_cmd("stopL", STOP_L_DECELERATION)

    def cancel(self) -> None:
        if self.running:
            self.halt()
            self.fail_quietly(f"{self.label} cancelled")

    def fail(self, reason: str) -> None:
        """End with FAILURE and stop the robot."""
        if self.running:
            self.halt()
        self.fail_quietly(reason)

    def fail_quietly(self, reason: str) -> None:
        self.status = Status.FAILURE
        self.feedback = f"{self.label}: {reason}"

    def elapsed(self) -> float:
        return self.ctx.now() - self.started_at

    def end_on_contact(self) -> bool:
        """Another judge of contact (the twin in a dry run) says this motion's contact was made:
        end as the motion itself ends on contact. False when the motion has no such end."""
        return False

    def world_pose(self) -> Pose:
        return self.ctx.frames.to_world(self.link.pose())


class MoveLinear(UrMotion):
    """moveL asynchronous to one pose; done when the controller is idle and the tool is there."""

    label = "MoveTo"

    def __init__(self, ctx: MotionContext, target: list[float], speed: float) -> None:
        super().__init__(ctx)
        self.target = target
        self.speed = speed
        accel = ctx.config.limits.acceleration
        dist = math.dist(ctx.link.pose()[:3], target[:3])
        self.timeout = 2.0 * (dist / speed + speed / accel) + 2.0

    def begin(self) -> None:
        self.link.cmd("moveL", self.target, self.speed, self.ctx.config.limits.acceleration, True)
        self.feedback = f"moving at {self.speed:g} m/s"

    def step(self) -> None:
        error = math.dist(self.link.pose()[:3], self.target[:3])
        if not self.link.async_running():
            if error <= self.ctx.config.limits.position_tolerance:
                self.succeed(f"arrived within {error * 1000:.1f} mm", error=error)
                return
            if self.elapsed() > ARRIVAL_GRACE_S:
                self.fail(f"moveL ended {error * 1000:.1f} mm short of its target")
                return
        if self.elapsed() > self.timeout:
            self.fail(f"did not arrive within {self.timeout:.1f} s ({error * 1000:.1f} mm off)")
            return
        self.feedback = f"{error * 1000:.0f} mm to go"


class MoveHome(UrMotion):
    """moveJ asynchronous to the configured home joints, after a straight lift when low.

    From near the table a joint-space move sweeps the jaws sideways through whatever is there
    (the channel), so a tool below `HOME_LIFT_Z` first rises straight up with moveL, as the
    twin's Home does.
    """

    label = "Home"

    goal = "home"  # in the feedback
    arrived = "home"

    def __init__(self, ctx: MotionContext, speed: float, lift: list[float] | None = None,
                 q: list[float] | None = None) -> None:
        super().__init__(ctx)
        cfg = ctx.config
        self.q = list(cfg.home_joints) if q is None else list(q)
        self.lift = lift
        # Home's speed is the tool's (m/s), as on the twin: the lift runs at it, and the moveJ
        # turns its widest joint in the time the tool would take straight to home at it
        self.lift_speed = min(speed, cfg.limits.max_speed)
        self.phase = "lift" if lift is not None else "joints"
        dq = max(abs(a - b) for a, b in zip(ctx.link.joints(), self.q, strict=True))
        start = lift if lift is not None else ctx.link.pose()
        home = forward(cfg.arm_model, self.q, cfg.tcp_offset)[:3, 3]
        self.speed = home_joint_speed(speed, math.dist(start[:3], home), dq,
                                      cfg.limits.max_joint_speed)
        rise = math.dist(ctx.link.pose()[:3], lift[:3]) if lift is not None else 0.0
        self.timeout = (2.0 * (dq / self.speed + self.speed / cfg.limits.joint_acceleration)
                        + 2.0 * rise / self.lift_speed + 2.0)

    def begin(self) -> None:
        if self.lift is not None:
            self.link.cmd("moveL", self.lift, self.lift_speed, self.ctx.config.limits.acceleration,
                          True)
            self.feedback = "lifting before going home"
            return
        self._joints()

    def _joints(self) -> None:
        self.phase = "joints"
        self.joints_since = self.ctx.now()
        self.link.cmd("moveJ", self.q, self.speed, self.ctx.config.limits.joint_acceleration,
                      True)
        self.feedback = f"going {self.goal}" if self.goal == "home" else f"going to {self.goal}"

    def halt(self) -> None:
        if self.phase == "lift":
            self.link.try_cmd("stopL", STOP_L_DECELERATION)
        else:
            self.link.try_cmd("stopJ", STOP_J_DECELERATION)

    def step(self) -> None:
        if self.elapsed() > self.timeout:
            self.fail(f"did not reach {self.goal} within {self.timeout:.1f} s")
            return
        if self.phase == "lift":
            assert self.lift is not None
            error = math.dist(self.link.pose()[:3], self.lift[:3])
            if not self.link.async_running():
                if error <= self.ctx.config.limits.position_tolerance:
                    self._joints()
                elif self.elapsed() > ARRIVAL_GRACE_S:
                    self.fail(f"the lift ended {error * 1000:.1f} mm short")
            return
        error = max(abs(a - b) for a, b in zip(self.link.joints(), self.q, strict=True))
        if not self.link.async_running():
            if error <= self.ctx.config.limits.joint_tolerance:
                self.succeed(self.arrived, error=error)
                return
            if self.ctx.now() - self.joints_since > ARRIVAL_GRACE_S:
                self.fail(f"moveJ ended {math.degrees(error):.1f} deg from {self.goal}")


class MoveJoints(MoveHome):
    """A joint_ok MoveTo whose straight line the arm cannot make: moveJ asynchronous to the
    checked joints of its pose (safety.SafetyEnvelope.move), timed and capped as Home's."""

    label = "MoveTo"
    goal = "the target joints"
    arrived = "reached the target joints (a moveJ: the straight line was refused)"

    def __init__(self, ctx: MotionContext, q: list[float], speed: float) -> None:
        super().__init__(ctx, speed, None, q)


class PressDown(UrMotion):
    """The authors' press: zero the F/T, servoL down one step per control period, stop on force.

    Stops when the mean of the last `press.force_window` force magnitudes reaches the threshold
    (SUCCESS, with contact_z and peak_force), or at the travel bound, the timeout, or a force
    over `limits.max_force_n` (FAILURE).
    """

    label = "PressUntil"

    def __init__(self, ctx: MotionContext, force_n: float, speed: float, floor_z: float) -> None:
        super().__init__(ctx)
        self.force_n = force_n
        self.step_m = speed * ctx.config.press.control_period_s
        self.start = ctx.link.pose()
        self.command = list(self.start)
        self.floor_base = ctx.frames.z_to_base(floor_z)
        self.window: deque[float] = deque(maxlen=ctx.config.press.force_window)
        self.peak = 0.0
        self.servoing = False

    def begin(self) -> None:
        self.link.cmd("zeroFtSensor")
        self.feedback = f"descending to {self.force_n:g} N"

    def halt(self) -> None:
        if self.servoing:
            self.link.try_cmd("servoStop")
        self.link.try_cmd("stopL", STOP_L_DECELERATION)

    def end_on_contact(self) -> bool:
        if not self.running:
            return False
        self.link.cmd("servoStop")
        self.servoing = False
        pose = self.link.pose()
        world = self.ctx.frames.to_world(pose)
        travel = self.start[2] - pose[2]
        self.succeed(f"contact after {travel * 1000:.1f} mm", contact_z=world.z,
                     peak_force=self.peak, travel=travel)
        return True

    def step(self) -> None:
        cfg = self.ctx.config
        force = self.link.force()
        self.window.append(force)
        self.peak = max(self.peak, force)
        pose = self.link.pose()
        travel = self.start[2] - pose[2]
        if force > cfg.limits.max_force_n:
            self.fail(f"force {force:.1f} N over the cap limits.max_force_n = "
                      f"{cfg.limits.max_force_n:g} N")
            return
        mean = sum(self.window) / len(self.window)
        if len(self.window) == self.window.maxlen and mean >= self.force_n:
            self.link.cmd("servoStop")
            self.servoing = False
            world = self.ctx.frames.to_world(pose)
            self.succeed(f"contact: {mean:.1f} N after {travel * 1000:.1f} mm",
                         contact_z=world.z, peak_force=self.peak, travel=travel)
            return
        if self.command[2] <= self.floor_base and pose[2] <= self.floor_base + 5e-4:
            self.fail(f"no {self.force_n:g} N contact within {travel * 1000:.1f} mm of travel "
                      f"(mean force {mean:.1f} N)")
            return
        if self.elapsed() > cfg.press.timeout_s:
            self.fail(f"no contact within press.timeout_s = {cfg.press.timeout_s:g} s")
            return
        self.command[2] = max(self.floor_base, self.command[2] - self.step_m)
        self.link.cmd("servoL", list(self.command), 0.0, 0.0, cfg.press.control_period_s,
                      cfg.press.servo_lookahead_s, cfg.press.servo_gain)
        self.servoing = True
        self.feedback = f"{mean:.1f} N after {travel * 1000:.1f} mm"


class SlideForce(UrMotion):
    """URScript force mode, compliant in base z at the down force, while moveL follows the path.

    Force mode first lowers the tool from wherever the slide starts until it feels 80 % of the
    down force (bounded by limits.max_press_travel), then moveL runs the path. The robot's own
    500/125 Hz controller holds the force, so a slow client cannot let the tool dig in or lift
    off; the client watches the force (a snag over the cap stops it) and the height, and
    records the force's mean and spread along the path.
    """

    label = "Slide"

    def __init__(self, ctx: MotionContext, path: list[tuple[float, float]], down_force_n: float,
                 speed: float) -> None:
        super().__init__(ctx)
        start = ctx.link.pose()
        self.start = start
        self.down_force_n = down_force_n
        self.speed = speed
        world_z = ctx.frames.to_world(start).z
        cfg = ctx.config.slide
        accel = ctx.config.limits.acceleration
        self.rows: list[list[float]] = []
        points = [ctx.frames.point_to_base(x, y, world_z) for x, y in path]
        for i, (bx, by, bz) in enumerate(points):
            blend = 0.0
            if 0 < i < len(points) - 1:
                seg = min(math.dist(points[i - 1], points[i]), math.dist(points[i], points[i + 1]))
                blend = min(cfg.blend, 0.45 * seg)
            self.rows.append([bx, by, bz, *start[3:6], speed, accel, blend])
        length = sum(math.dist(a, b) for a, b in zip([start[:3], *points], points, strict=False))
        self.timeout = cfg.settle_s + 2.0 * length / speed + 3.0
        self.forces: list[float] = []
        self.phase = "settle"

    def begin(self) -> None:
        self.feedback = "settling before force mode"

    def halt(self) -> None:
        if self.phase in ("descending", "moving"):
            self.link.try_cmd("forceModeStop")
        self.link.try_cmd("stopL", STOP_L_DECELERATION)

    def _descend(self, force: float, pose: list[float]) -> None:
        """Force mode first finds the surface under the start point, then the path begins."""
        cfg = self.ctx.config
        if force >= CONTACT_FRACTION * self.down_force_n:
            self._start_path()
            return
        travel = self.start[2] - pose[2]
        if travel > cfg.limits.max_press_travel:
            self.fail(f"no contact within {travel * 1000:.0f} mm of force-mode descent "
                      "(limits.max_press_travel)")
        elif self.ctx.now() - self.descent_since > cfg.press.timeout_s:
            self.fail(f"no contact within press.timeout_s = {cfg.press.timeout_s:g} s")
        else:
            self.feedback = f"finding the surface: {force:.1f} N"

    def _enter_force_mode(self) -> None:
        cfg = self.ctx.config.slide
        self.link.cmd("zeroFtSensor")
        self.link.cmd("forceModeSetDamping", cfg.damping)
        if cfg.gain_scaling is not None:
            self.link.cmd("forceModeSetGainScaling", cfg.gain_scaling)
        limits = [cfg.deviation_limit, cfg.deviation_limit, cfg.z_speed_limit,
                  cfg.deviation_limit, cfg.deviation_limit, cfg.deviation_limit]
        self.phase = "descending"
        self.link.cmd("forceMode", [0.0] * 6, [0, 0, 1, 0, 0, 0],
                      [0.0, 0.0, -self.down_force_n, 0.0, 0.0, 0.0], 2, limits)
        self.descent_since = self.ctx.now()

    def _start_path(self) -> None:
        self.phase = "moving"
        self.link.cmd("moveL", self.rows, True)
        self.moving_since = self.ctx.now()

    def step(self) -> None:
        if self.phase == "settle":
            if self.elapsed() >= self.ctx.config.slide.settle_s:
                self._enter_force_mode()
            return
        force = self.link.force()
        cap = self.ctx.config.limits.max_force_n
        if force > cap:
            self.fail(f"force {force:.1f} N over the cap limits.max_force_n = {cap:g} N "
                      "(snagged?)")
            return
        pose = self.link.pose()
        world_z = pose[2] - self.ctx.frames.z
        if world_z < self.ctx.config.workspace.zmin:
            self.fail(f"force mode took the tool to z = {world_z * 1000:.1f} mm, below the "
                      "workspace floor (no surface under it?)")
            return
        if self.phase == "descending":
            self._descend(force, pose)
            return
        self.forces.append(force)
        end = self.rows[-1]
        error = math.hypot(pose[0] - end[0], pose[1] - end[1])
        if not self.link.async_running():
            if error <= max(self.ctx.config.limits.position_tolerance, 0.005):
                self.link.cmd("forceModeStop")
                self.phase = "done"
                f = np.asarray(self.forces)
                self.succeed(f"slid at {f.mean():.1f} +- {f.std():.1f} N",
                             mean_force=float(f.mean()), force_std=float(f.std()))
                return
            if self.ctx.now() - self.moving_since > ARRIVAL_GRACE_S:
                self.fail(f"the path ended {error * 1000:.1f} mm short of its last point")
                return
        if self.elapsed() > self.timeout:
            self.fail(f"did not finish within {self.timeout:.1f} s")
            return
        self.feedback = f"{force:.1f} N, {error * 1000:.0f} mm to go"


class ServoStream(UrMotion):
    """servoL toward one pose target per period, each control step at most speed * step away.

    The client caps the step (the robot's servoL would otherwise jump to the target at its own
    gains), watches the force against the motion's cap, and sets the jaws with each target.
    It ends with servoStop at the end of the stream, on a cancel or on a fault.
    """

    label = "Servo"

    def __init__(self, ctx: MotionContext, targets: list[list[float]], period: float,
                 speed: float, jaws: tuple[float, ...], force_n: float | None,
                 close_below: float) -> None:
        super().__init__(ctx)
        self.targets = targets
        self.period = period
        self.speed = speed
        self.jaws = jaws
        self.force_n = force_n if force_n is not None else ctx.config.limits.max_force_n
        self.close_below = close_below
        self.command = list(ctx.link.pose())
        self.index = -1
        self.jaw: float | None = None

    def begin(self) -> None:
        self.feedback = f"servoing {len(self.targets)} targets"

    def halt(self) -> None:
        self.link.try_cmd("servoStop")

    def step(self) -> None:
        cfg = self.ctx.config
        force = self.link.force()
        if force > self.force_n:
            self.fail(f"force {force:.1f} N over the servo cap {self.force_n:g} N")
            return
        i = min(int(self.elapsed() / self.period + 1e-9), len(self.targets) - 1)
        if i != self.index and self.jaws and self.ctx.gripper is not None \
                and self.jaws[i] != self.jaw:
            width = self.jaw = self.jaws[i]
            grasp = width <= self.close_below
            self.ctx.gripper.command(0.0 if grasp else width, self.force_n if grasp else 0.0,
                                     grasp)
        self.index = i
        target = self.targets[i]
        dt = cfg.press.control_period_s
        delta = np.subtract(target[:3], self.command[:3])
        dist = float(np.linalg.norm(delta))
        reach = self.speed * dt
        if dist > reach:
            delta = delta * (reach / dist)
        self.command = [*(np.add(self.command[:3], delta).tolist()), *target[3:6]]
        if self.elapsed() >= self.period * len(self.targets):
            self.link.cmd("servoStop")
            error = math.dist(self.link.pose()[:3], target[:3])
            self.succeed(f"servoed {len(self.targets)} targets, {error * 1000:.1f} mm off the "
                         "last", tracking_error=error)
            return
        self.link.cmd("servoL", list(self.command), 0.0, 0.0, dt, cfg.press.servo_lookahead_s,
                      cfg.press.servo_gain)
        self.feedback = f"target {i + 1}/{len(self.targets)}, {force:.1f} N"


class GripperMove(UrMotion):
    """Close on the rope (Grasp) or set the jaw gap (Release; a gap of 0 closes them empty).

    A grasp that closes on nothing fails when the gripper can tell (Robotiq's object status).
    """

    def __init__(self, ctx: MotionContext, width: float, force_n: float, grasp: bool) -> None:
        super().__init__(ctx)
        self.width = width
        self.force_n = force_n
        self.grasp = grasp
        self.label = "Grasp" if grasp else "Release"

    def begin(self) -> None:
        if self.ctx.gripper is None:
            self.fail_quietly("no gripper configured (gripper.kind: none)")
            return
        self.ctx.gripper.command(self.width, self.force_n, self.grasp)
        self.feedback = "closing" if self.grasp else f"opening to {self.width * 1000:.0f} mm"

    def halt(self) -> None:
        """The gripper stops by itself; the arm is not moving."""

    def step(self) -> None:
        assert self.ctx.gripper is not None
        state = self.ctx.gripper.state()
        if state.moving:
            if self.elapsed() > self.ctx.config.gripper.timeout_s + 3.0:
                self.fail("the gripper is still moving after its timeout")
            return
        if (self.grasp and self.ctx.config.gripper.require_object
                and state.object_detected is False):
            self.fail(f"the jaws closed on nothing (gap {state.width * 1000:.1f} mm)")
            return
        self.succeed("holding" if self.grasp else "set", width=state.width)
