"""UR5Backend: the Backend protocol over ur_rtde, with the safety envelope around every motion.

Nothing happens in `__init__`; `connect()` opens the robot, gripper and camera. The executive
calls `advance(period)` after each tick: it runs the active motion's control steps (every
`press.control_period_s`) and sleeps in between to keep the period, and it watches the robot:
a protective or emergency stop, a stopped control script or a connection that cannot be
re-established halts everything and raises RobotFaultError, which ends the run with its
reason. Ctrl-C while waiting stops the robot (stopL / forceModeStop / stopScript) first.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

from bt_gasket.backends.base import (
    CameraModel,
    Frame,
    Grasp,
    Home,
    Motion,
    MoveTo,
    Pose,
    PressUntil,
    Release,
    Servo,
    Slide,
    ToolSpec,
)
from bt_gasket.backends.ur5.camera import Camera, check_size
from bt_gasket.backends.ur5.config import RobotConfig
from bt_gasket.backends.ur5.dryrun import Contact, DryRunRobot
from bt_gasket.backends.ur5.envelope import CommandGuard
from bt_gasket.backends.ur5.frames import CellFrames
from bt_gasket.backends.ur5.gripper import (
    DryRunGripper,
    Gripper,
    RobotiqSocketGripper,
    ToolOutputGripper,
)
from bt_gasket.backends.ur5.motions import (
    HOME_LIFT_Z,
    STOP_L_DECELERATION,
    GripperMove,
    MotionContext,
    MoveHome,
    MoveJoints,
    MoveLinear,
    PressDown,
    ServoStream,
    SlideForce,
    UrMotion,
)
from bt_gasket.backends.ur5.rtde_link import RtdeInterfaces, RtdeLink, connect_rtde
from bt_gasket.backends.ur5.safety import SafetyEnvelope
from bt_gasket.backends.ur5.stream import CommandStream, motion_to_dict
from bt_gasket.errors import (
    BackendError,
    BackendNotConnectedError,
    ConfigError,
    SafetyLimitError,
)
from bt_gasket.geometry.visibility import gripper_in_view


class RobotFaultError(BackendError):
    """The robot stopped (protective or emergency stop, script died, link lost): run over."""


def robot_tool(config: RobotConfig) -> ToolSpec:
    """The cell's ToolSpec with robot.yaml's jaw openings and caps (refusals name its keys)."""
    g, lim = config.gripper, config.limits
    return ToolSpec(
        jaw_open_width=g.open_width_m, jaw_stroke=g.stroke_m,
        max_speed=lim.max_speed, max_home_speed=lim.max_speed,
        max_press_speed=lim.max_press_speed, max_slide_speed=lim.max_slide_speed,
        max_force_n=lim.max_force_n, max_press_travel=lim.max_press_travel,
        setting_names=(
            ("jaw_open_width", "gripper.open_width_m"), ("jaw_stroke", "gripper.stroke_m"),
            ("max_speed", "limits.max_speed"), ("max_home_speed", "limits.max_speed"),
            ("max_press_speed", "limits.max_press_speed"),
            ("max_slide_speed", "limits.max_slide_speed"),
            ("max_force_n", "limits.max_force_n"),
            ("max_press_travel", "limits.max_press_travel"),
        ),
        source="robot.yaml",
    )


class MonotonicClock:
    def now(self) -> float:
        return time.monotonic()


class SimulatedClock:
    """Dry-run time: moves only when the backend sleeps, so a dry run takes no wall time."""

    def __init__(self) -> None:
        self.t = 0.0

    def now(self) -> float:
        return self.t

    def sleep(self, dt: float) -> None:
        self.t += max(0.0, dt)


class UR5Backend:
    """The robot cell. `dry_run=True` connects to nothing and moves a pretend robot."""

    name = "ur5"

    def __init__(
        self,
        config: RobotConfig,
        *,
        dry_run: bool = False,
        camera: Camera | None = None,
        camera_model: CameraModel | None = None,
        stream: CommandStream | None = None,
        interfaces: Callable[[], RtdeInterfaces] | None = None,
        gripper: Gripper | None = None,
        clock: Any = None,
        sleep: Callable[[float], None] | None = None,
    ) -> None:
        self.config = config
        self.tool = robot_tool(config)
        self.arm_cell = config.cell_model()  # the arm on its mount (clear_view's looks)
        self.workspace = config.box  # robot.yaml's box: the pick-place keeps its targets in
        self.dry_run = dry_run
        self.frames = CellFrames(config.world_in_base.x, config.world_in_base.y,
                                 config.world_in_base.z, config.world_in_base.yaw,
                                 config.yaw_offset, config.neutral_yaw)
        self.safety = SafetyEnvelope(config)
        self.stream = stream or CommandStream(None)
        if clock is None:
            clock = SimulatedClock() if dry_run else MonotonicClock()
        self.clock = clock
        self._sleep = sleep or getattr(clock, "sleep", None) or time.sleep
        self._interfaces = interfaces
        self._camera = camera
        self._camera_model = camera_model
        self._gripper = gripper
        self._link: RtdeLink | None = None
        self._active: UrMotion | None = None
        self._deadline: float | None = None
        self.fault: str | None = None
        self.motion_counts: dict[str, int] = {}
        self.refused = 0
        self.failures: list[str] = []
        self.reconnects = 0
        self._pretend: DryRunRobot | None = None

    def feel(self, contact: Contact) -> None:
        """A dry run's contact model (the twin's world, for --dry-run --twin)."""
        if self._pretend is None:
            raise BackendError("only a connected dry run takes a contact model")
        self._pretend.contact = contact

    # --- life --------------------------------------------------------------------------------

    def connect(self) -> UR5Backend:
        """Open the robot interfaces, set TCP and payload, then the gripper and the camera."""
        if self._link is not None:
            return self
        cfg = self.config
        if self._interfaces is not None:
            interfaces = self._interfaces()
        elif self.dry_run:
            robot = DryRunRobot(cfg, self.frames, self.clock.now)
            self._pretend = robot
            interfaces = RtdeInterfaces(robot, robot, robot)
        else:
            if not cfg.robot_ip:
                raise ConfigError("robot_ip is not set in robot.yaml (or use --dry-run)")
            interfaces = connect_rtde(cfg.robot_ip, cfg.connection, self._sleep)
        guard = CommandGuard(cfg, self.frames)
        self._link = RtdeLink(interfaces, self.stream, self.clock.now, guard)
        guard.attach(self._link)
        self._link.cmd("setTcp", list(cfg.tcp_offset))
        self._link.cmd("setPayload", cfg.payload_kg, list(cfg.payload_cog))
        if cfg.connection.watchdog_hz > 0:
            self._link.cmd("setWatchdog", cfg.connection.watchdog_hz)
        if self._gripper is None:
            self._gripper = self._make_gripper()
        if self._gripper is not None:
            self._gripper.connect()
        if self._camera is not None:
            self._camera.open()
        self._deadline = None
        return self

    def _make_gripper(self) -> Gripper | None:
        g = self.config.gripper
        if g.kind == "none":
            return None
        if self.dry_run:
            return DryRunGripper(self.config.dry_run.grasp_width_m, self.clock.now)
        if g.kind == "robotiq":
            host = g.host or self.config.robot_ip
            assert host is not None
            return RobotiqSocketGripper(g, host)
        link = self._require_link()
        return ToolOutputGripper(g, lambda pin, level: link.io_cmd("setToolDigitalOut", pin,
                                                                   level), self.clock.now)

    def _require_link(self) -> RtdeLink:
        if self._link is None:
            raise BackendNotConnectedError("the ur5 backend is not connected: call connect()")
        return self._link

    def close(self) -> None:
        """Stop, end the control script, disconnect everything (idempotent)."""
        if self._link is not None:
            self.stop()
            self._link.try_cmd("stopScript")
            self._link.disconnect()
            self._link = None
        if self._gripper is not None:
            self._gripper.close()
        if self._camera is not None:
            self._camera.close()
        self.stream.close()

    # --- motions -----------------------------------------------------------------------------

    def start(self, motion: Motion) -> UrMotion:
        """Check the motion against the envelope, then stop the running one and send the new
        motion's first commands (never blocks); a refused motion sends nothing."""
        link = self._require_link()
        if self.fault is not None:
            raise RobotFaultError(f"robot stopped: {self.fault}")
        now = self.clock.now()
        try:
            handle = self._plan(motion)
        except (SafetyLimitError, BackendError) as exc:
            # refused before anything is sent: a running motion (inside the envelope) goes on
            self.refused += 1
            self.stream.write("refused", now, motion=motion_to_dict(motion), reason=str(exc))
            raise
        if self._active is not None and self._active.running:
            self._active.cancel()
        self.stream.motion(now, motion)
        kind = type(motion).__name__
        self.motion_counts[kind] = self.motion_counts.get(kind, 0) + 1
        self._active = handle
        try:
            handle.begin()
        except BackendError as exc:
            handle.fail(str(exc))
            self.failures.append(handle.feedback)
            link.try_cmd("stopL", STOP_L_DECELERATION)
        return handle

    def _target(self, what: str, x: float, y: float, z: float) -> None:
        self.safety.check_point(x, y, z, what)
        self.stream.write("target", self.clock.now(), what=what, world=[x, y, z])

    def _plan(self, motion: Motion) -> UrMotion:
        """The safety checks of each motion, then its handle; nothing is sent yet."""
        link = self._require_link()
        ctx = MotionContext(link, self.config, self.frames, self.clock.now, self._gripper)
        actual = link.pose()
        state = (actual, link.joints())
        here = self.frames.to_world(actual)
        if isinstance(motion, MoveTo):
            joints = self.safety.move(motion, state)
            p = motion.pose
            self._target("MoveTo target", p.x, p.y, p.z)
            if joints is not None:  # joint_ok, and the arm cannot make the straight line
                return MoveJoints(ctx, joints, motion.speed)
            pose = Pose(p.x, p.y, p.z, self.frames.fold_yaw(p.yaw))
            return MoveLinear(ctx, self.frames.to_base(pose), motion.speed)
        if isinstance(motion, Home):
            lift = None
            if here.z < HOME_LIFT_Z:
                lift = [*actual[:2], self.frames.z_to_base(HOME_LIFT_Z), *actual[3:6]]
            self.safety.home(motion, state, lift)
            return MoveHome(ctx, motion.speed, lift)
        if isinstance(motion, PressUntil):
            floor = self.safety.press(motion, here, state)
            self._target("PressUntil lowest point", here.x, here.y, floor)
            return PressDown(ctx, motion.force_n, motion.speed, floor)
        if isinstance(motion, Slide):
            self.safety.slide(motion, here, state)
            for i, (x, y) in enumerate(motion.path):
                self._target(f"Slide path point {i}", x, y, here.z)
            return SlideForce(ctx, list(motion.path), motion.down_force_n, motion.speed)
        if isinstance(motion, Servo):
            self.safety.servo(motion, self.tool, state)
            for i, p in enumerate(motion.poses):
                self._target(f"Servo target {i}", p.x, p.y, p.z)
            targets = [self.frames.to_base(Pose(p.x, p.y, p.z, self.frames.fold_yaw(p.yaw)))
                       for p in motion.poses]
            return ServoStream(ctx, targets, motion.period, motion.speed, motion.jaws,
                               motion.force_n, Servo.CLOSE_BELOW)
        if isinstance(motion, Grasp):
            self.safety.grasp(motion)
            return GripperMove(ctx, 0.0, motion.force_n, grasp=True)
        if isinstance(motion, Release):
            self.safety.release(motion, self.tool)
            width = motion.width if motion.width is not None else self.tool.jaw_open_width
            return GripperMove(ctx, width, 0.0, grasp=False)
        raise BackendError(f"the ur5 backend cannot run {type(motion).__name__}")

    def stop(self) -> None:
        """Halt every motion now: the active handle's own stop, then stopL (idempotent)."""
        link = self._link
        if link is None:
            return
        if self._active is not None and self._active.running:
            self._active.cancel()
        link.try_cmd("stopL", STOP_L_DECELERATION)

    def emergency_halt(self, reason: str) -> None:
        """Ctrl-C or an unexpected error: stop motions, force mode and the control script."""
        link = self._link
        self.stream.write("halt", self.clock.now(), reason=reason)
        if link is None:
            return
        if self._active is not None and self._active.running:
            self._active.halt()
            self._active.fail_quietly(reason)
        link.try_cmd("forceModeStop")
        link.try_cmd("stopL", STOP_L_DECELERATION)
        link.try_cmd("stopScript")

    # --- time --------------------------------------------------------------------------------

    def advance(self, dt: float) -> None:
        """Run control steps for dt (from the end of the previous advance), sleeping between."""
        self._require_link()
        period = self.config.press.control_period_s
        now = self.clock.now()
        target = (self._deadline if self._deadline is not None else now) + dt
        if target < now:
            target = now  # the tick overran: one control step, no sleep
        self._deadline = target
        try:
            while True:
                self._control_step()
                remaining = target - self.clock.now()
                if remaining <= 1e-9:
                    break
                self._sleep(min(period, remaining))
                if self.clock.now() >= target - 1e-9:
                    break
        except KeyboardInterrupt:
            self.emergency_halt("interrupted (Ctrl-C)")
            raise
        except RobotFaultError:
            raise
        except Exception as exc:
            self.emergency_halt(f"{type(exc).__name__}: {exc}")
            raise

    def _control_step(self) -> None:
        link = self._require_link()
        if self.fault is not None:
            raise RobotFaultError(f"robot stopped: {self.fault}")
        if link.lost_connection():
            self._recover_connection(link)
        reason = link.fault()
        if reason is not None:
            self._enter_fault(reason)
        if self.config.connection.watchdog_hz > 0:
            link.control.kickWatchdog()
        active = self._active
        if active is not None and active.running:
            try:
                active.step()
            except BackendError as exc:
                active.fail(str(exc))
            if not active.running and active.status.name == "FAILURE":
                self.failures.append(active.feedback)

    def _recover_connection(self, link: RtdeLink) -> None:
        """Bounded reconnects; the motion in progress is abandoned either way."""
        if self._active is not None and self._active.running:
            self._active.fail_quietly("the connection to the robot was lost mid-motion")
            self.failures.append(self._active.feedback)
        retries = self.config.connection.retries
        for attempt in range(1, retries + 1):
            self.stream.write("reconnect", self.clock.now(), attempt=attempt)
            self.reconnects += 1
            if link.reconnect():
                return
            self._sleep(self.config.connection.retry_delay_s)
        self._enter_fault(f"lost the connection to the robot; {retries} reconnects failed")

    def _enter_fault(self, reason: str) -> None:
        self.fault = reason
        self.stream.write("fault", self.clock.now(), reason=reason)
        link = self._link
        if self._active is not None and self._active.running:
            self._active.fail(f"robot stopped: {reason}")
            self.failures.append(self._active.feedback)
        if link is not None and not link.lost_connection():
            link.try_cmd("forceModeStop")
            link.try_cmd("stopL", STOP_L_DECELERATION)
        raise RobotFaultError(f"robot stopped: {reason}")

    # --- state -------------------------------------------------------------------------------

    def capture(self, camera: str = "overhead") -> Frame:
        if camera != "overhead":
            raise BackendError(f"the ur5 cell has only the 'overhead' camera, not {camera!r}")
        if self._camera is None or self._camera_model is None:
            raise BackendError("no camera configured: set camera in robot.yaml or pass --images")
        image = self._camera.read()
        check_size(image, self._camera_model, "overhead camera")
        return Frame(image=image, camera=self._camera_model, stamp=self.clock.now(),
                     name="overhead", in_view=gripper_in_view(
                         self._camera_model, self.tcp_pose() if self._link else None, self.tool))

    def tcp_pose(self) -> Pose:
        return self.frames.to_world(self._require_link().pose())

    def tcp_force(self) -> float:
        return self._require_link().force()

    def summary(self) -> dict[str, object]:
        return {
            "backend": "ur5",
            "dry_run": self.dry_run,
            "motions": dict(self.motion_counts),
            "rtde_commands": self.stream.counts.get("rtde", 0),
            "refused": self.refused,
            "motion_failures": len(self.failures),
            "last_failure": self.failures[-1] if self.failures else None,
            "reconnects": self.reconnects,
            "fault": self.fault,
        }


def __getattr__(name: str) -> Any:
    if name == "load_camera":  # moved above the backends: it reads perception's camera.yaml
        import warnings

        from bt_gasket.backends.factory import load_camera

        warnings.warn("bt_gasket.backends.ur5.backend.load_camera is deprecated; use "
                      "bt_gasket.backends.factory.load_camera", DeprecationWarning, stacklevel=2)
        return load_camera
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
