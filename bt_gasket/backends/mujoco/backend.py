"""MujocoBackend: the digital twin behind the Backend protocol.

One object owns the model, the data, the tool, the cameras and the running motion. Motions
run inside `advance()`, one control-law step per physics step (motions.py). While the rope
is at rest and the tool is clear above everything, physics is skipped and the tool moves
kinematically ("frozen rope"): nothing can touch anything then, so the outcome is the same
and free-space transit runs far faster than real time.

MUJOCO_GL=egl is set by bt_gasket/__init__.py, which always runs before this module.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np

from bt_gasket import metrics
from bt_gasket.backends.base import Frame, Motion, MotionHandle, Pose
from bt_gasket.backends.mujoco import motions
from bt_gasket.backends.mujoco.cameras import Cameras, default_cameras
from bt_gasket.backends.mujoco.gripper import Tool
from bt_gasket.backends.mujoco.params import TwinParams, with_overrides
from bt_gasket.backends.mujoco.plasticity import bend_plasticity
from bt_gasket.backends.mujoco.rope import RopeState
from bt_gasket.backends.mujoco.scene import build_mjcf
from bt_gasket.backends.mujoco.scenes import (
    sample_channel_pose,
    sample_gasket,
)
from bt_gasket.errors import ConfigError, SimulationDivergedError
from bt_gasket.geometry.channels import CHANNEL_KINDS, ChannelDef, Pose2D, channel_def
from bt_gasket.geometry.workspace import HOME, REACHABLE, WORKSPACE

DROP_HEIGHT = 0.01  # the dropped gasket starts this far above the table
SETTLE_MAX = 3.0  # s of settling at most
SETTLE_SPEED = 2e-3  # m/s: the rope counts as at rest below this vertex speed
MAX_SPEED = 20.0  # m/s: a rope vertex or the hand faster than this means the step diverged
MAX_SPIN = 1e5  # rad/s for the rope's twist hinges: they spin fast harmlessly, but not this
TWIST_ARMATURE = 1e-7  # kg m^2 added to each twist hinge, 3x a segment's own 3.4e-8
FREEZE_CLEARANCE = 0.012  # m of air the tool keeps above rope and rim while frozen


class SimClock:
    """Backend time of the twin: simulated seconds."""

    def __init__(self, data: mujoco.MjData) -> None:
        self._data = data

    def now(self) -> float:
        return float(self._data.time)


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
        settle: bool = True,
        record: str | None = None,
        record_fps: float = 10.0,
        viewer: bool = False,
    ) -> None:
        if channel not in CHANNEL_KINDS:
            raise ConfigError(f"unknown channel {channel!r}; expected one of {list(CHANNEL_KINDS)}")
        if grasp not in ("friction", "attach"):
            raise ConfigError(f"unknown grasp mode {grasp!r}; expected 'friction' or 'attach'")
        self.params = with_overrides(params or TwinParams(), overrides or {})
        self.seed = int(seed)
        self.grasp_mode = grasp
        self.freeze_enabled = freeze
        self.channel = channel_def(channel)
        self.workspace = WORKSPACE
        self.home_pose = HOME
        rng = np.random.default_rng(self.seed)
        if channel_pose is None:
            self.channel_pose = sample_channel_pose(rng, self.channel, REACHABLE)
        elif isinstance(channel_pose, Pose2D):
            self.channel_pose = channel_pose
        else:
            self.channel_pose = Pose2D(*(float(v) for v in channel_pose))
        rope = self.params.rope
        self.cameras_spec = default_cameras(*image_size)
        xml = build_mjcf(self.channel, self.channel_pose, self.params, self.cameras_spec)
        self.model = mujoco.MjModel.from_xml_string(xml)
        self.data = mujoco.MjData(self.model)
        self.clock = SimClock(self.data)
        self.rope = RopeState(self.model)
        self.plasticity = bend_plasticity(self.model, self.rope, rope.yield_curvature)
        # The twist hinges carry only a thin segment's polar inertia and can spin up to
        # thousands of rad/s at a sharp bend; a little armature (the braid's rotary inertia
        # and internal friction) calms them without touching the statics.
        twist = np.setdiff1d(self.rope.dofs, (self.rope.qvel_adr[:, None] + np.arange(3)).ravel())
        self.model.dof_armature[twist] += TWIST_ARMATURE
        self.tool = Tool(self.model, self.params.gripper, self.rope.flex_id)
        self.cameras = Cameras(self.model, self.cameras_spec)
        self.dt = float(self.model.opt.timestep)
        self._linear_dofs = np.concatenate([
            (self.rope.qvel_adr[:, None] + np.arange(3)).ravel(),
            np.arange(self.tool.hand_dof, self.tool.hand_dof + 3),
        ])
        self._time_debt = 0.0
        self._motion: motions.Controller | None = None
        self._frozen = False
        self._broken: str | None = None
        self._bad_qacc = 0
        self.attached_vertex: int | None = None
        self.stats = {"steps": 0, "frozen_steps": 0}

        if gasket_xy is None:
            gasket_xy = sample_gasket(rng, self.channel, self.channel_pose, REACHABLE,
                                      rope.length, rope.vertices, rope.radius)
        xy = np.asarray(gasket_xy, dtype=float)
        if xy.shape != (rope.vertices, 2):
            raise ConfigError(f"gasket_xy must be ({rope.vertices}, 2), got {xy.shape}")
        z = rope.radius + DROP_HEIGHT if gasket_z is None else gasket_z
        self.rope.set_positions(self.data, np.column_stack([xy, np.full(len(xy), z)]))
        self.tool.command(self.data, HOME.position, HOME.yaw)
        self.tool.set_jaws(self.data, self.params.gripper.open_width / 2)
        self.tool.snap_to_command(self.data)
        mujoco.mj_forward(self.model, self.data)
        self.settle_time = self.settle() if settle else 0.0

        self._recorder = None
        if record:
            from bt_gasket.backends.mujoco.record import Recorder

            self._recorder = Recorder(record, self, fps=record_fps)
        self._viewer = None
        if viewer:
            from bt_gasket.backends.mujoco.record import open_viewer

            self._viewer = open_viewer(self.model, self.data)

    # --- physics ---------------------------------------------------------------------------

    def settle(self, max_time: float = SETTLE_MAX) -> float:
        """Let the rope fall and come to rest; returns the simulated time it took."""
        start = self.data.time
        min_time = 0.3
        while self.data.time - start < max_time:
            self._step_physics()
            if self.data.time - start > min_time and self.rope.max_speed(self.data) < SETTLE_SPEED:
                break
        return float(self.data.time - start)

    def advance(self, dt: float) -> None:
        """Step physics by dt (whole physics steps; the remainder carries to the next call)."""
        if self._broken:
            raise SimulationDivergedError(self._broken)
        self._time_debt += dt
        steps = math.floor(self._time_debt / self.dt + 1e-9)
        self._time_debt -= steps * self.dt
        for _ in range(steps):
            if self._motion is not None:
                self._motion.step(self)
                if self._motion.finished:
                    self._motion = None
            if self._can_freeze():
                self._frozen_step()
            else:
                self._step_physics()
            if self._recorder is not None:
                self._recorder.maybe_capture()
        if self._viewer is not None:
            self._viewer.sync()

    def _step_physics(self) -> None:
        self._frozen = False
        mujoco.mj_step(self.model, self.data)
        if self.plasticity is not None:
            self.plasticity.step(self.data)
        self.stats["steps"] += 1
        self._check_health()

    def _frozen_step(self) -> None:
        if not self._frozen:
            self.data.qvel[self.rope.dofs] = 0.0
            self._frozen = True
        self.tool.snap_to_command(self.data)
        self.data.time += self.dt
        self.stats["frozen_steps"] += 1

    def _can_freeze(self) -> bool:
        """Nothing can touch anything: rope at rest, not held, tool clear above it all."""
        if not self.freeze_enabled or self.attached_vertex is not None:
            return False
        if not self._frozen and self.rope.max_speed(self.data) > SETTLE_SPEED:
            return False
        tool_z = min(self.tool.position(self.data)[2], self.tool.commanded(self.data)[0][2])
        rope_top = float(self.rope.positions(self.data)[:, 2].max()) + self.params.rope.radius
        floor = max(rope_top, self.channel.height) + FREEZE_CLEARANCE
        if tool_z < floor:
            return False
        # A held rope hangs from the jaws: physics must run whenever they touch it.
        return self._frozen or not self.tool.touches_rope(self.data)

    def _check_health(self) -> None:
        d = self.data
        bad = int(d.warning[mujoco.mjtWarning.mjWARN_BADQACC].number)
        reason = None
        if bad > self._bad_qacc:
            reason = "MuJoCo reported a bad acceleration and reset the state"
        elif not (np.all(np.isfinite(d.qpos)) and np.all(np.isfinite(d.qvel))):
            reason = "NaN in the state"
        elif float(np.abs(d.qvel[self._linear_dofs]).max(initial=0.0)) > MAX_SPEED:
            reason = f"a body moved faster than {MAX_SPEED} m/s"
        elif float(np.abs(d.qvel).max(initial=0.0)) > MAX_SPIN:
            reason = f"a joint spun faster than {MAX_SPIN} rad/s"
        if reason:
            self._broken = f"twin diverged at t={d.time:.3f} s: {reason}; the state is unusable"
            self._motion = None
            raise SimulationDivergedError(self._broken)

    # --- idealised attachment (grasp="attach") ---------------------------------------------

    def attach_nearest(self) -> bool:
        """Connect the hand to the rope vertex between the jaws, if one is there."""
        pos = self.tool.position(self.data)
        yaw = self.tool.yaw(self.data)
        c, s = math.cos(yaw), math.sin(yaw)
        rel = self.rope.positions(self.data) - pos
        along_jaws = rel[:, 0] * c + rel[:, 1] * s
        across = -rel[:, 0] * s + rel[:, 1] * c
        g = self.params.gripper
        inside = (
            (np.abs(along_jaws) < g.open_width / 2)
            & (np.abs(across) < g.pad_half[1] + self.params.rope.radius)
            & (rel[:, 2] > -self.params.rope.radius)
            & (rel[:, 2] < g.tip_height + 2 * g.pad_half[2])
        )
        if not np.any(inside):
            return False
        dist = np.linalg.norm(rel, axis=1)
        vertex = int(np.flatnonzero(inside)[np.argmin(dist[inside])])
        eq = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_EQUALITY, "attach")
        self._update_kinematics()
        hand_rot = self.data.xmat[self.tool.hand_body].reshape(3, 3)
        self.model.eq_obj2id[eq] = int(self.rope.vertex_bodies[vertex])
        self.model.eq_data[eq, 0:3] = hand_rot.T @ (self.rope.positions(self.data)[vertex] - pos)
        self.model.eq_data[eq, 3:6] = 0.0
        self.data.eq_active[eq] = 1
        self.attached_vertex = vertex
        return True

    def detach(self) -> None:
        if self.attached_vertex is None:
            return
        eq = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_EQUALITY, "attach")
        self.data.eq_active[eq] = 0
        self.attached_vertex = None

    # --- protocol --------------------------------------------------------------------------

    def start(self, motion: Motion) -> MotionHandle:
        if self._broken:
            raise SimulationDivergedError(self._broken)
        if self._motion is not None:
            self._motion.cancel("superseded by a new motion")
        controller = motions.make_controller(self, motion)
        self._motion = controller
        return controller.handle

    def stop(self) -> None:
        if self._motion is not None:
            self._motion.cancel("stopped")
            self._motion = None
        pos = self.tool.position(self.data)
        self.tool.command(self.data, pos, self.tool.yaw(self.data))

    def tcp_pose(self) -> Pose:
        p = self.tool.position(self.data)
        return Pose(float(p[0]), float(p[1]), float(p[2]), self.tool.yaw(self.data))

    def tool_force_exceeds(self, limit: float) -> bool:
        """Cheap check for the protective stop: skipped while frozen (nothing touches)."""
        return not self._frozen and self.data.ncon > 0 and self.tcp_force() > limit

    def tcp_force(self) -> float:
        return float(np.linalg.norm(self.tool.force(self.data)))

    def capture(self, camera: str = "overhead") -> Frame:
        self._update_kinematics()
        try:
            return self.cameras.capture(self.data, camera)
        except ValueError as exc:
            raise ConfigError(str(exc)) from None

    def _update_kinematics(self) -> None:
        """Positions for rendering from the current qpos. After mj_step they lag one step,
        and a full mj_forward would touch the solver's warm start; this touches neither."""
        mujoco.mj_kinematics(self.model, self.data)
        mujoco.mj_camlight(self.model, self.data)
        mujoco.mj_flex(self.model, self.data)

    def truth(self) -> Truth:
        return Truth(self.rope.positions(self.data), self.channel, self.channel_pose,
                     self.params.rope.radius)

    def summary(self) -> dict[str, object]:
        t = self.truth()
        return dict(metrics.outcome(t.vertices, t.channel, t.pose, t.rope_radius).as_dict())

    def close(self) -> None:
        if self._recorder is not None:
            self._recorder.close()
            self._recorder = None
        if self._viewer is not None:
            self._viewer.close()
            self._viewer = None
        self.cameras.close()

    def __enter__(self) -> MujocoBackend:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
