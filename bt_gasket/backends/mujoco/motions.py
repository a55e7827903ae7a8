"""The twin's motion controllers: one control-law step per physics step, inside advance().

Speeds follow the authors' UR5 code (Adebola et al., CASE 2024): moves at 0.1 m/s (each straight
segment a moveL's trapezoid: from rest, cruise, to rest), presses at 1 cm/s until the wrist
force passes the threshold, slides under a z force loop. A controller
is the MotionHandle the polling skill holds; it ends in SUCCESS or FAILURE with a reason.
Controllers take the TwinPhysics (never the backend), and limits are checked against the
twin's ToolSpec with the checks both backends share (base.py).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from py_trees.common import Status

from bt_gasket.backends.arm.cell import DEFAULT_MOVE_ACCELERATION
from bt_gasket.backends.base import (
    Grasp,
    Home,
    Motion,
    MotionHandleBase,
    MoveTo,
    PressUntil,
    Release,
    Servo,
    Slide,
    ToolSpec,
    check_cap,
    check_point,
    check_release,
    check_servo,
)
from bt_gasket.errors import SafetyLimitError
from bt_gasket.geometry.frames import wrap_angle as _wrap
from bt_gasket.geometry.paths import cumulative_length

if TYPE_CHECKING:
    from bt_gasket.backends.mujoco.physics import TwinPhysics

YAW_RATE = 1.5  # rad/s of tool rotation during moves
YAW_ACCELERATION = 6.0  # rad/s^2: a move's turn reaches YAW_RATE in a quarter second
MOVE_ACCELERATION = DEFAULT_MOVE_ACCELERATION  # m/s^2, the UR's moveL default (robot.yaml)
LIFT_Z = 0.08  # Home rises to this height before travelling
GRASP_SETTLE = 0.25  # s the jaws get to close or open before the result is read
JAW_TIMEOUT = 0.8  # s at most for a jaw motion
JAW_SHORT = 0.002  # m: a Release that ends further than this from its width was stopped
# m/s per N of force error, z += gain * (F - F_target) * dt: slow enough to stay stable
# when the pads ride a rigid rim (5e-3 chattered into the protective stop there).
SLIDE_GAIN = 5e-4
# m/s: the fastest the slide's z may move either way, as the real slide's UR force mode lets
# its compliant axis move (the UR5 backend's slide.z_speed_limit, forceMode's limits).
# The gain alone asks for more only past 60 N of force error (near the 120 N stop), or when
# the contact is lost under a large down force (80 N asks 0.04 m/s of descent).
SLIDE_Z_SPEED = 0.03
SLIDE_DROP = 0.012  # m the slide may sink below its first-contact height
SLIDE_TURN_IN_PLACE = 0.2  # rad of yaw error above which a slide turns before moving on


def _norm(v: np.ndarray) -> float:
    """|v| as np.linalg.norm computes it for a 1-D vector (sqrt of v.v), bit for bit, at a
    fraction of its per-call cost (this runs every physics step)."""
    return math.sqrt(float(v.dot(v)))


def _clip(x: float, lo: float, hi: float) -> float:
    """np.clip for one number, bit for bit, without the array round trip."""
    return float(min(max(x, lo), hi))


class Controller(MotionHandleBase):
    """A motion in progress and its handle; subclasses implement `control(physics)` for one
    physics step."""

    def __init__(self, physics: TwinPhysics, what: str) -> None:
        super().__init__(f"{what} running")
        self.elapsed = 0.0
        self.what = what
        self.max_force = physics.tool_spec.max_force_n

    @property
    def finished(self) -> bool:
        return self.status != Status.RUNNING

    def step(self, physics: TwinPhysics) -> None:
        if self.finished:
            return
        self.control(physics)
        self.elapsed += physics.dt

    def control(self, physics: TwinPhysics) -> None:  # pragma: no cover - abstract
        raise NotImplementedError

    def abort(self, why: str) -> None:
        if not self.finished:
            self.fail(f"{self.what} {why}")

    def cancel(self) -> None:
        self.abort("cancelled")


def trapezoid_time(length: float, speed: float, acceleration: float) -> float:
    """The time to cover length from rest to rest, cruising at speed between ramps at
    acceleration (a triangle, peaking below speed, when the length is too short to cruise)."""
    if length <= 0:
        return 0.0
    if length <= speed * speed / acceleration:
        return 2 * math.sqrt(length / acceleration)
    return length / speed + speed / acceleration


def trapezoid_at(t: float, length: float, speed: float, acceleration: float) -> float:
    """The distance covered t into trapezoid_time(length, speed, acceleration)."""
    total = trapezoid_time(length, speed, acceleration)
    if t >= total:
        return length
    peak = min(speed, math.sqrt(length * acceleration))
    ramp = peak / acceleration
    if t <= ramp:
        return 0.5 * acceleration * t * t
    left = total - t
    if left <= ramp:
        return length - 0.5 * acceleration * left * left
    return 0.5 * acceleration * ramp * ramp + peak * (t - ramp)


def cruise_speed(lengths: list[float], duration: float, speed: float,
                 acceleration: float = MOVE_ACCELERATION) -> float:
    """The cruise speed, at most speed, at which trapezoids over lengths take duration in all:
    what a Path must cruise at to take a robot's time (it cannot go faster than speed, and a
    duration its ramps alone exceed comes back as the speed)."""
    def excess(v: float) -> float:
        return sum(trapezoid_time(d, v, acceleration) for d in lengths) - duration

    total = sum(lengths)
    if total <= 1e-12 or duration <= 0 or excess(speed) >= 0:
        return speed
    slow = min(total / duration, speed)  # the ramps come on top, so this is too slow
    if excess(slow) <= 0:
        return slow
    fast = speed
    for _ in range(60):  # bisection: the time falls as the speed rises, never rising again
        mid = 0.5 * (slow + fast)
        if excess(mid) > 0:
            slow = mid
        else:
            fast = mid
    return fast


class Path(Controller):
    """Follow straight segments through waypoints (x, y, z, yaw), each as a UR moveL does:
    from rest at acceleration, cruising at speed, back to rest at the segment's end, the yaw
    turning in proportion. A real arm never stops dead; a step of the hand's target from full
    speed to rest is a jerk the rope it carries cannot follow (it tore the twin's rope)."""

    def __init__(self, physics: TwinPhysics, waypoints: list[tuple[np.ndarray, float]],
                 speed: float, what: str, acceleration: float = MOVE_ACCELERATION) -> None:
        super().__init__(physics, what)
        self.speed = speed
        self.acceleration = acceleration
        self.waypoints = list(waypoints)
        pos, yaw = physics.tool.commanded(physics.data)
        self.pos = pos
        self.yaw = yaw
        self._segment: tuple[np.ndarray, float, np.ndarray, float, float, float] | None = None
        self._t = 0.0  # s into the current segment

    def _begin(self) -> tuple[np.ndarray, float, np.ndarray, float, float, float]:
        """The next segment in progress units (0 to 1): its start, its offsets, and the
        progress rate and acceleration that keep the tool within speed and acceleration and
        the turn within YAW_RATE and YAW_ACCELERATION."""
        target, target_yaw = self.waypoints[0]
        delta = target - self.pos
        dist = _norm(delta)
        dyaw = _wrap(target_yaw - self.yaw)
        rate, acc = math.inf, math.inf
        if dist > 0:
            rate, acc = self.speed / dist, self.acceleration / dist
        if dyaw != 0:
            rate = min(rate, YAW_RATE / abs(dyaw))
            acc = min(acc, YAW_ACCELERATION / abs(dyaw))
        self._t = 0.0
        return self.pos.copy(), self.yaw, delta, dyaw, rate, acc

    def control(self, physics: TwinPhysics) -> None:
        budget = physics.dt
        while self.waypoints and budget > 0:
            if self._segment is None:
                self._segment = self._begin()
            start, start_yaw, delta, dyaw, rate, acc = self._segment
            left = trapezoid_time(1.0, rate, acc) if math.isfinite(rate) else 0.0
            left -= self._t
            if left <= budget:
                self.pos = self.waypoints[0][0].copy()
                self.yaw = start_yaw + dyaw
                self.waypoints.pop(0)
                self._segment = None
                budget -= max(left, 0.0)
            else:
                self._t += budget
                s = trapezoid_at(self._t, 1.0, rate, acc)
                self.pos = start + delta * s
                self.yaw = start_yaw + dyaw * s
                budget = 0.0
        physics.tool.command(physics.data, self.pos, self.yaw)
        # A move straight up backs away from whatever presses on the tool (a press that
        # overshot its threshold), so the protective stop must not hold the tool there.
        # (The force first: it is free while nothing touches the tool.)
        if (physics.tool_force_exceeds(self.max_force)
                and not (self.waypoints and self._rising(physics))):
            here = physics.tool.position(physics.data)
            physics.tool.command(physics.data, here, physics.tool.yaw(physics.data))
            self.info.update({"contact_force": physics.tcp_force()})
            self.fail(f"{self.what} stopped: contact force {physics.tcp_force():.0f} N over the "
                      f"{self.max_force:.0f} N protective limit at z={here[2] * 1000:.1f} mm")
            return
        if not self.waypoints:
            err = float(np.linalg.norm(physics.tool.position(physics.data) - self.pos))
            self.info.update({"tracking_error": err})
            self.succeed(f"{self.what} reached ({self.pos[0]:.3f}, {self.pos[1]:.3f}, "
                         f"{self.pos[2]:.3f})")

    def _rising(self, physics: TwinPhysics) -> bool:
        """Whether the current waypoint lies mostly straight above the tool."""
        here = physics.tool.position(physics.data)
        delta = self.waypoints[0][0] - here
        return float(delta[2]) > 0 and float(np.linalg.norm(delta[:2])) <= float(delta[2])


class Jaws(Controller):
    """Close or open the jaws; a grasp then checks that it holds rope."""

    def __init__(self, physics: TwinPhysics, half_opening: float, grasp: bool) -> None:
        super().__init__(physics, "grasp" if grasp else "release")
        self.grasp = grasp
        physics.tool.set_jaws(physics.data, half_opening)
        self.target = max(half_opening, 0.0) * 2
        if not grasp:
            physics.detach()

    def control(self, physics: TwinPhysics) -> None:
        tool = physics.tool
        if self.elapsed < GRASP_SETTLE:
            return
        moving = tool.jaw_speed(physics.data) > 2e-3
        if moving and self.elapsed < JAW_TIMEOUT:
            return
        gap = max(tool.gap(physics.data), 0.0)
        self.info["width"] = gap
        if not self.grasp:
            # As a Robotiq reports an object when its fingers stop short of the target: a
            # Release that closes on a rope still between the pads stops at the rope's width.
            short = abs(gap - self.target) > JAW_SHORT
            self.succeed(f"jaws stopped at {gap * 1000:.1f} mm of the {self.target * 1000:.1f} mm "
                         f"asked: something is between or against them" if short
                         else f"jaws open to {gap * 1000:.1f} mm")
            return
        holds = tool.touches_rope(physics.data) and gap >= physics.params.gripper.missed_gap
        if physics.grasp_mode == "attach":
            holds = physics.attach_nearest()
        if holds:
            self.succeed(f"grasped the rope, jaw gap {gap * 1000:.1f} mm")
        else:
            self.fail(f"grasp missed: the jaws closed to {gap * 1000:.1f} mm without the rope "
                      f"between them")


class Press(Controller):
    """Descend at a constant speed until the wrist force reaches the threshold."""

    def __init__(self, physics: TwinPhysics, motion: PressUntil) -> None:
        super().__init__(physics, "press")
        self.motion = motion
        self.pos, self.yaw = physics.tool.commanded(physics.data)
        self.start_z = float(self.pos[2])
        self.peak = 0.0

    def control(self, physics: TwinPhysics) -> None:
        force = _norm(physics.tool.force(physics.data))
        self.peak = max(self.peak, force)
        travel = self.start_z - float(self.pos[2])
        z = float(physics.data.qpos[physics.tool.hand_qpos + 2])
        if force >= self.motion.force_n:
            self.info.update({"contact_z": z, "peak_force": self.peak, "travel": travel})
            self.succeed(f"press reached {force:.1f} N at z={z * 1000:.1f} mm")
            return
        if travel >= self.motion.max_travel:
            self.info.update({"contact_z": z, "peak_force": self.peak, "travel": travel})
            self.fail(f"press travelled {travel * 1000:.0f} mm (max_travel) without reaching "
                      f"{self.motion.force_n:.0f} N; peak {self.peak:.1f} N at z={z * 1000:.1f} mm")
            return
        self.pos[2] -= self.motion.speed * physics.dt
        physics.tool.command(physics.data, self.pos, self.yaw)


class SlideControl(Controller):
    """Go to the path start, press down to the force, then follow the path holding it."""

    APPROACH_SPEED = 0.01
    MAX_DESCENT = 0.04

    def __init__(self, physics: TwinPhysics, motion: Slide) -> None:
        super().__init__(physics, "slide")
        self.motion = motion
        path = np.asarray(motion.path, dtype=float)
        seg = np.linalg.norm(np.diff(path, axis=0), axis=1)
        keep = np.concatenate([[True], seg > 1e-6])
        self.path = path[keep]
        self.cum = cumulative_length(self.path)
        self.pos, self.yaw = physics.tool.commanded(physics.data)
        physics.tool.set_jaws(physics.data, physics.tool.close_target())
        self.phase = "align"
        self.along = 0.0
        self.forces: list[float] = []
        self.contact_z = 0.0
        self.start_z = float(self.pos[2])
        self.peak = 0.0
        self.max_z_speed = 0.0

    def _yaw_at(self, d: float, current: float) -> float:
        i = min(max(int(np.searchsorted(self.cum, d, side="right")) - 1, 0), len(self.path) - 2)
        t = self.path[i + 1] - self.path[i]
        across = math.atan2(t[1], t[0]) + math.pi / 2
        # Parallel jaws are symmetric: of the two yaws across the path, take the nearer.
        if abs(_wrap(across - current)) > math.pi / 2:
            across += math.pi
        return current + _wrap(across - current)

    def _point_at(self, d: float) -> np.ndarray:
        return np.array([np.interp(d, self.cum, self.path[:, 0]),
                         np.interp(d, self.cum, self.path[:, 1])])

    def control(self, physics: TwinPhysics) -> None:
        tool = physics.tool
        fz = float(tool.force(physics.data)[2])
        self.peak = max(self.peak, abs(fz))
        target = self.motion.down_force_n
        dt = physics.dt
        if self.phase == "align":
            goal = self._point_at(0.0)
            goal_yaw = self._yaw_at(0.0, self.yaw)
            delta = goal - self.pos[:2]
            dist = float(np.linalg.norm(delta))
            dyaw = _wrap(goal_yaw - self.yaw)
            need = max(dist / 0.1, abs(dyaw) / YAW_RATE)
            if need <= dt:
                self.pos[:2] = goal
                self.yaw += dyaw
                self.phase = "descend"
                self.start_z = float(self.pos[2])
            else:
                self.pos[:2] += delta * dt / need
                self.yaw += dyaw * dt / need
        elif self.phase == "descend":
            if fz >= target:
                self.contact_z = float(self.pos[2])
                self.phase = "follow"
            elif self.start_z - self.pos[2] >= self.MAX_DESCENT:
                self.fail(f"slide found no surface within {self.MAX_DESCENT * 1000:.0f} mm "
                          f"below its start")
                return
            else:
                self.pos[2] -= self.APPROACH_SPEED * dt
        else:
            if self.peak > self.max_force:
                self._finish(physics, f"slide stopped: force {self.peak:.0f} N over the "
                                   f"{self.max_force:.0f} N protective limit", ok=False)
                return
            self.forces.append(fz)
            # Turn at most YAW_RATE; at a sharp bend, stop advancing until the jaws are across.
            dyaw = _wrap(self._yaw_at(self.along, self.yaw) - self.yaw)
            self.yaw += _clip(dyaw, -YAW_RATE * dt, YAW_RATE * dt)
            if abs(dyaw) < SLIDE_TURN_IN_PLACE:
                self.along = min(self.along + self.motion.speed * dt, float(self.cum[-1]))
                self.pos[:2] = self._point_at(self.along)
            rate = _clip(SLIDE_GAIN * (fz - target), -SLIDE_Z_SPEED, SLIDE_Z_SPEED)
            z = _clip(self.pos[2] + rate * dt, self.contact_z - SLIDE_DROP, self.contact_z + 0.02)
            self.max_z_speed = max(self.max_z_speed, abs(z - float(self.pos[2])) / dt)
            self.pos[2] = z
            if self.along >= self.cum[-1] and abs(dyaw) < SLIDE_TURN_IN_PLACE:
                self._finish(physics, "", ok=True)
                return
        tool.command(physics.data, self.pos, self.yaw)

    def _finish(self, physics: TwinPhysics, reason: str, ok: bool) -> None:
        f = np.asarray(self.forces) if self.forces else np.zeros(1)
        self.info.update({
            "mean_force": float(f.mean()), "force_std": float(f.std()),
            "peak_force": self.peak, "length": float(self.along),
            "contact_z": self.contact_z, "max_z_speed": self.max_z_speed,
        })
        if ok:
            self.succeed(f"slid {self.along * 1000:.0f} mm at {f.mean():.1f} +- {f.std():.1f} N")
        else:
            self.fail(reason)


class ServoControl(Controller):
    """Track one pose target per period at capped speed and turn rate; set the jaws with it."""

    def __init__(self, physics: TwinPhysics, motion: Servo) -> None:
        super().__init__(physics, "servo")
        self.motion = motion
        self.force_n = motion.force_n if motion.force_n is not None else self.max_force
        self.pos, self.yaw = physics.tool.commanded(physics.data)
        self.index = -1

    def control(self, physics: TwinPhysics) -> None:
        m = self.motion
        i = min(int(self.elapsed / m.period + 1e-9), len(m.poses) - 1)
        if i != self.index and m.jaws:
            self._set_jaws(physics, m.jaws[i])
        self.index = i
        target = m.poses[i]
        delta = target.position - self.pos
        dist = float(np.linalg.norm(delta))
        step = m.speed * physics.dt
        self.pos = target.position.copy() if dist <= step else self.pos + delta * (step / dist)
        dyaw = _wrap(target.yaw - self.yaw)
        self.yaw += float(np.clip(dyaw, -YAW_RATE * physics.dt, YAW_RATE * physics.dt))
        physics.tool.command(physics.data, self.pos, self.yaw)
        if physics.tool_force_exceeds(self.force_n):
            here = physics.tool.position(physics.data)
            physics.tool.command(physics.data, here, physics.tool.yaw(physics.data))
            self.fail(f"servo stopped: contact force {physics.tcp_force():.0f} N over "
                      f"{self.force_n:.0f} N at target {i}")
            return
        if self.elapsed + physics.dt >= m.period * len(m.poses) - 1e-9:
            err = float(np.linalg.norm(physics.tool.position(physics.data) - target.position))
            self.succeed(f"servoed {len(m.poses)} targets, {err * 1000:.1f} mm off the last",
                         tracking_error=err)

    def _set_jaws(self, physics: TwinPhysics, width: float) -> None:
        tool = physics.tool
        if width <= Servo.CLOSE_BELOW:
            tool.set_jaws(physics.data, tool.close_target())
            return
        if width > tool.gap(physics.data) + 1e-3:
            physics.detach()  # opening lets go of an attached rope, as Release does
        tool.set_jaws(physics.data, width / 2)


def make_controller(physics: TwinPhysics, motion: Motion) -> Controller:
    """The controller for a motion, after checking it against the workspace and the caps."""
    ws = physics.workspace
    tool: ToolSpec = physics.tool_spec
    if isinstance(motion, MoveTo):
        check_cap(tool, "move speed", motion.speed, "max_speed", "m/s")
        p = motion.pose
        check_point(ws, p.x, p.y, p.z, "move target")
        return Path(physics, [(p.position, p.yaw)], motion.speed, "move")
    if isinstance(motion, Home):
        check_cap(tool, "home speed", motion.speed, "max_home_speed", "m/s")
        pos, yaw = physics.tool.commanded(physics.data)
        waypoints = []
        if pos[2] < LIFT_Z:
            waypoints.append((np.array([pos[0], pos[1], LIFT_Z]), yaw))
        home = physics.home_pose
        waypoints.append((home.position, home.yaw))
        return Path(physics, waypoints, motion.speed, "home")
    if isinstance(motion, Grasp):
        return Jaws(physics, physics.tool.close_target(), grasp=True)
    if isinstance(motion, Release):
        check_release(tool, motion.width)
        width = tool.jaw_open_width if motion.width is None else motion.width
        return Jaws(physics, width / 2, grasp=False)
    if isinstance(motion, PressUntil):
        check_cap(tool, "press speed", motion.speed, "max_press_speed", "m/s")
        check_cap(tool, "press force", motion.force_n, "max_force_n", "N")
        check_cap(tool, "press max_travel", motion.max_travel, "max_press_travel", "m")
        pos, _ = physics.tool.commanded(physics.data)
        # Only where it starts: the press ends on whatever it meets, the table at the latest.
        check_point(ws, pos[0], pos[1], pos[2], "press start")
        return Press(physics, motion)
    if isinstance(motion, Slide):
        check_cap(tool, "slide speed", motion.speed, "max_slide_speed", "m/s")
        if len(motion.path) < 2:
            raise SafetyLimitError("a slide path needs at least two points")
        check_cap(tool, "slide force", motion.down_force_n, "max_force_n", "N")
        pos, _ = physics.tool.commanded(physics.data)
        for x, y in motion.path:
            check_point(ws, x, y, pos[2], "slide point")
        return SlideControl(physics, motion)
    if isinstance(motion, Servo):
        check_servo(tool, ws, motion)
        return ServoControl(physics, motion)
    raise SafetyLimitError(f"the twin cannot run motion {type(motion).__name__}")
