"""MujocoBackend: the Backend protocol over the twin's physics, and nothing more.

It draws the scene (sampling.py, from a Generator seeded with the trial seed), builds its
MJCF (mjcf.py), compiles it into a TwinPhysics (physics.py), and then only adapts: `start`
makes a motion controller (motions.py), `advance` runs it and steps the physics once per
physics step, `capture` renders. See docs/twin.md.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from bt_gasket.backends.base import Clock, Frame, Motion, MotionHandle, Pose, ToolSpec
from bt_gasket.backends.mujoco import motions
from bt_gasket.backends.mujoco.arm import ARM_CHOICES, make_arm
from bt_gasket.backends.mujoco.cameras import default_cameras
from bt_gasket.backends.mujoco.mjcf import build_mjcf
from bt_gasket.backends.mujoco.params import TwinParams, with_overrides
from bt_gasket.backends.mujoco.physics import (  # noqa: F401  (names kept importable here)
    FREEZE_CLEARANCE,
    MAX_SPEED,
    MAX_SPIN,
    SETTLE_MAX,
    SETTLE_SPEED,
    TWIST_ARMATURE,
    SimClock,
    TwinPhysics,
)
from bt_gasket.backends.mujoco.sampling import sample_channel_pose, sample_gasket
from bt_gasket.errors import ConfigError, SimulationDivergedError
from bt_gasket.geometry.channels import ChannelDef, Pose2D, channel_def
from bt_gasket.geometry.workspace import HOME, REACHABLE, WORKSPACE

if TYPE_CHECKING:
    import mujoco

    from bt_gasket.backends.configs import MujocoConfig

DROP_HEIGHT = 0.01  # the dropped gasket starts this far above the table


@dataclass(frozen=True)
class Truth:
    """Ground truth for metrics and tests; skills never read it."""

    vertices: np.ndarray  # (N,3) world
    channel: ChannelDef
    pose: Pose2D
    rope_radius: float


class MujocoBackend:
    """The MuJoCo twin of the gasket cell (see docs/twin.md)."""

    name = "mujoco"

    def __init__(
        self,
        channel: str = "straight",
        seed: int = 0,
        *,
        channel_pose: Pose2D | tuple[float, float, float] | None = None,
        gasket_xy: np.ndarray | None = None,
        gasket_z: float | None = None,
        params: TwinParams | None = None,
        overrides: dict[str, Any] | None = None,
        grasp: str = "friction",
        image_size: tuple[int, int] = (640, 480),
        freeze: bool = True,
        sleep: bool = False,
        settle: bool = True,
        record: str | None = None,
        record_fps: float = 10.0,
        viewer: bool = False,
        arm: str = "none",
    ) -> None:
        try:  # a registered name or a channel file (the registry reads and registers it)
            definition = channel_def(channel)
        except ValueError as exc:
            raise ConfigError(str(exc)) from None
        if definition.gasket_length is not None and "rope.length" not in (overrides or {}):
            overrides = {**(overrides or {}), "rope.length": definition.gasket_length}
        if grasp not in ("friction", "attach"):
            raise ConfigError(f"unknown grasp mode {grasp!r}; expected 'friction' or 'attach'")
        params = with_overrides(params or TwinParams(), overrides or {})
        self.seed = int(seed)
        self.channel = definition
        rng = np.random.default_rng(self.seed)
        if channel_pose is None:
            self.channel_pose = sample_channel_pose(rng, self.channel, REACHABLE)
        elif isinstance(channel_pose, Pose2D):
            self.channel_pose = channel_pose
        else:
            self.channel_pose = Pose2D(*(float(v) for v in channel_pose))
        rope = params.rope
        self.cameras_spec = default_cameras(*image_size)
        if arm not in ARM_CHOICES:
            raise ConfigError(f"unknown arm {arm!r}; expected one of {', '.join(ARM_CHOICES)}")
        self.arm = make_arm(arm, self.channel, self.channel_pose, HOME)  # None: floating hand
        self.arm_cell = self.arm.cell if self.arm else None  # what may hide the camera's view
        xml = build_mjcf(self.channel, self.channel_pose, params, self.cameras_spec,
                         self.arm.mjcf() if self.arm else "")
        self.physics = TwinPhysics(xml, params, self.channel, self.cameras_spec,
                                   workspace=WORKSPACE, home=HOME, grasp_mode=grasp,
                                   freeze=freeze, sleep=sleep)
        self.clock: Clock = self.physics.clock
        self.tool: ToolSpec = self.physics.tool_spec
        self._time_debt = 0.0
        self._motion: motions.Controller | None = None

        if gasket_xy is None:
            gasket_xy = sample_gasket(rng, self.channel, self.channel_pose, REACHABLE,
                                      rope.length, rope.vertices, rope.radius)
        xy = np.asarray(gasket_xy, dtype=float)
        if xy.shape != (rope.vertices, 2):
            raise ConfigError(f"gasket_xy must be ({rope.vertices}, 2), got {xy.shape}")
        z = rope.radius + DROP_HEIGHT if gasket_z is None else gasket_z
        self.physics.place(np.column_stack([xy, np.full(len(xy), z)]), HOME,
                           params.gripper.open_width / 2)
        self.settle_time = self.physics.settle() if settle else 0.0
        if self.arm is not None:
            self.arm.bind(self.physics.model, self.physics.data)

        self._recorder = None
        if record:
            from bt_gasket.backends.mujoco.record import Recorder

            self._recorder = Recorder(record, self.physics, fps=record_fps,
                                      before=self._pose_arm)
        self._viewer = None
        if viewer:
            from bt_gasket.backends.mujoco.record import open_viewer

            self._viewer = open_viewer(self.physics.model, self.physics.data)

    @classmethod
    def from_config(cls, config: MujocoConfig) -> MujocoBackend:
        """The twin a MujocoConfig describes (what make_backend calls)."""
        return cls(**config.backend_kwargs())

    # --- what older callers read off the backend (the physics owns it now) -----------------

    @property
    def params(self) -> TwinParams:
        return self.physics.params

    @property
    def model(self) -> mujoco.MjModel:
        return self.physics.model

    @property
    def data(self) -> mujoco.MjData:
        return self.physics.data

    @property
    def stats(self) -> dict[str, int]:
        return self.physics.stats

    @property
    def dt(self) -> float:
        return self.physics.dt

    # --- protocol --------------------------------------------------------------------------

    def advance(self, dt: float) -> None:
        """Step physics by dt (whole physics steps; the remainder carries to the next call)."""
        physics = self.physics
        physics.check_usable()
        self._time_debt += dt
        steps = math.floor(self._time_debt / physics.dt + 1e-9)
        self._time_debt -= steps * physics.dt
        try:
            for _ in range(steps):
                if self._motion is not None:
                    self._motion.step(physics)
                    if self._motion.finished:
                        self._motion = None
                physics.step()
                if self._recorder is not None:
                    self._recorder.maybe_capture()
        except SimulationDivergedError:
            self._motion = None
            raise
        self._follow_arm()
        if self._viewer is not None:
            self._viewer.sync()

    def settle(self, max_time: float = SETTLE_MAX) -> float:
        """Let the rope fall and come to rest; returns the simulated time it took."""
        return self.physics.settle(max_time)

    def start(self, motion: Motion) -> MotionHandle:
        self.physics.check_usable()
        if self._motion is not None:
            self._motion.abort("superseded by a new motion")
        if self.arm is not None:  # the arm's check and the UR's timing; a refusal moves nothing
            motion = self.arm.plan(motion, self.physics)
        controller = motions.make_controller(self.physics, motion)
        self._motion = controller
        return controller

    def stop(self) -> None:
        if self._motion is not None:
            self._motion.abort("stopped")
            self._motion = None
        tool, data = self.physics.tool, self.physics.data
        tool.command(data, tool.position(data), tool.yaw(data))

    def tcp_pose(self) -> Pose:
        return self.physics.tcp_pose()

    def tcp_force(self) -> float:
        return self.physics.tcp_force()

    def _follow_arm(self) -> None:
        if self.arm is not None and self._viewer is not None:  # renders pose it themselves
            self.arm.follow(self.physics)

    def _pose_arm(self) -> None:
        if self.arm is not None:
            self.arm.follow(self.physics, render=True)

    def capture(self, camera: str = "overhead") -> Frame:
        self._pose_arm()
        try:
            return self.physics.render(camera)
        except ValueError as exc:
            raise ConfigError(str(exc)) from None

    def truth(self) -> Truth:
        return Truth(self.physics.rope_points(), self.channel, self.channel_pose,
                     self.physics.params.rope.radius)

    def summary(self) -> dict[str, object]:
        """The twin's own facts of a run; the outcome is scored from truth() by
        bt_gasket.evaluation.truth.judge (a backend does not score itself)."""
        return {}

    def close(self) -> None:
        if self._recorder is not None:
            self._recorder.close()
            self._recorder = None
        if self._viewer is not None:
            self._viewer.close()
            self._viewer = None
        self.physics.close()

    def __enter__(self) -> MujocoBackend:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
