"""TwinPhysics: the compiled cell's state and the one place it is stepped.

As dm_control's Physics: the model and data, named accessors (tool, rope, cameras), one
`step()` per physics step, the divergence check after it (a failed step is redone finer
from the states kept before it, see `_redo`), and the idealised attachment.
Motion controllers (motions.py), the recorder (record.py) and the Backend adapter
(backend.py) take this object; none of them steps MuJoCo itself.

While the rope is at rest and the tool is clear above everything, `step()` skips physics and
moves the tool kinematically ("frozen rope"): nothing can touch anything then, so the outcome
is the same and free-space transit runs far faster than real time.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from bt_gasket.backends.base import Frame, Pose, Workspace
from bt_gasket.backends.mujoco.cameras import Cameras, CameraSpec
from bt_gasket.backends.mujoco.gripper import Tool
from bt_gasket.backends.mujoco.params import TwinParams, twin_tool
from bt_gasket.backends.mujoco.plasticity import bend_plasticity
from bt_gasket.backends.mujoco.rope import RopeState
from bt_gasket.errors import SimulationDivergedError
from bt_gasket.geometry.channels import ChannelDef

SETTLE_MAX = 3.0  # s of settling at most
SETTLE_SPEED = 2e-3  # m/s: the rope counts as at rest below this vertex speed
MAX_SPEED = 20.0  # m/s: a rope vertex or the hand faster than this means the step diverged
MAX_SPIN = 1e5  # rad/s for the rope's twist hinges: they spin fast harmlessly, but not this
TWIST_ARMATURE = 1e-7  # kg m^2 added to each twist hinge, 3x a segment's own 3.4e-8
FREEZE_CLEARANCE = 0.012  # m of air the tool keeps above rope and rim while frozen
# A step that fails the health check is redone: the last `back` physics steps replayed from
# the state before them, with the same controls, as n substeps of dt / n each, one try after
# another, before the twin gives up (see _redo).
REDO_WINDOW = 64  # physics steps kept (0.256 s at 4 ms): a snap-through rings for ~50 ms
REDO_TRIES = ((1, 4), (1, 16), (REDO_WINDOW, 4), (REDO_WINDOW, 16))  # (back, n)
_STATE = mujoco.mjtState
_PHYSICS_STATE = _STATE.mjSTATE_FULLPHYSICS | _STATE.mjSTATE_WARMSTART  # what mj_step changes
_INPUT_STATE = _STATE.mjSTATE_USER  # what the controllers set before a step (ctrl, mocap)
# MuJoCo's warnings for a state it found unusable and reset to the model's initial one.
_RESETS = ((mujoco.mjtWarning.mjWARN_BADQPOS, "a bad position (NaN, inf or huge)"),
           (mujoco.mjtWarning.mjWARN_BADQVEL, "a bad velocity (NaN, inf or huge)"),
           (mujoco.mjtWarning.mjWARN_BADQACC, "a bad acceleration"))


class SimClock:
    """Backend time of the twin: simulated seconds."""

    def __init__(self, data: mujoco.MjData) -> None:
        self._data = data

    def now(self) -> float:
        return float(self._data.time)


class TwinPhysics:
    """Model, data and named parts of one compiled cell (see the module docstring)."""

    def __init__(self, xml: str, params: TwinParams, channel: ChannelDef,
                 cameras: tuple[CameraSpec, ...], *, workspace: Workspace, home: Pose,
                 grasp_mode: str = "friction", freeze: bool = True, sleep: bool = False) -> None:
        self.params = params
        self.tool_spec = twin_tool(params.gripper)
        self.channel = channel
        self.workspace = workspace
        self.home_pose = home
        self.grasp_mode = grasp_mode
        self.freeze_enabled = freeze
        self.model = mujoco.MjModel.from_xml_string(xml)
        if sleep:  # MuJoCo's sleeping islands: a resting rope costs a fraction of a step
            self.model.opt.enableflags |= int(mujoco.mjtEnableBit.mjENBL_SLEEP)
        self.sleep = sleep
        self.data = mujoco.MjData(self.model)
        self.clock = SimClock(self.data)
        self.rope = RopeState(self.model)
        self.plasticity = bend_plasticity(self.model, self.rope, params.rope.yield_curvature)
        # The twist hinges carry only a thin segment's polar inertia and can spin up to
        # thousands of rad/s at a sharp bend; a little armature (the braid's rotary inertia
        # and internal friction) calms them without touching the statics.
        twist = np.setdiff1d(self.rope.dofs, (self.rope.qvel_adr[:, None] + np.arange(3)).ravel())
        self.model.dof_armature[twist] += TWIST_ARMATURE
        self.tool = Tool(self.model, params.gripper, self.rope.flex_id)
        self.cameras = Cameras(self.model, cameras)
        self.dt = float(self.model.opt.timestep)
        self._linear_dofs = np.concatenate([
            (self.rope.qvel_adr[:, None] + np.arange(3)).ravel(),
            np.arange(self.tool.hand_dof, self.tool.hand_dof + 3),
        ])
        self.frozen = False
        self.broken: str | None = None
        self.attached_vertex: int | None = None
        self.stats = {"steps": 0, "frozen_steps": 0}
        # Views into MjData, whose buffers live as long as it does: the per-step checks read
        # them without a pybind attribute lookup each time.
        self._qpos = self.data.qpos
        self._qvel = self.data.qvel
        self._warnings = self.data.warning.number
        # MuJoCo's reset warnings: any count means a reset (a redo zeroes them before each
        # replayed step, and a run that keeps one fails)
        self._resets = [int(w) for w, _ in _RESETS]
        self._hand_z = self.tool.hand_qpos + 2
        self._mocap = self.tool.mocap
        self._mocap_pos = self.data.mocap_pos
        # The freeze floor (rope top or rim, plus the clearance) while the rope has not moved,
        # and the lowest it can be (the rim plus the clearance), which needs no rope at all.
        self._floor: float | None = None
        self._lowest_floor = channel.height + FREEZE_CLEARANCE
        # With sleep on, the rope's qpos and rest shape at the last plasticity check that
        # yielded nothing: a rope that has not moved since (asleep) cannot yield, so the check
        # is skipped (bit for bit: its inputs are the same).
        self._unyielded: tuple[np.ndarray, np.ndarray] | None = None
        self._rope_q = (self.rope.qpos_adr[:, None] + np.arange(3)).ravel()
        # The states before the last REDO_WINDOW physics steps and the controls each ran with:
        # a ring whose newest entry is slot `_slot - 1`, `_kept` of them replayable.
        self._ring_physics = np.empty((REDO_WINDOW,
                                       mujoco.mj_stateSize(self.model, _PHYSICS_STATE)))
        self._ring_input = np.empty((REDO_WINDOW, mujoco.mj_stateSize(self.model, _INPUT_STATE)))
        self._ring_rest = np.empty((REDO_WINDOW, *self.rope.rest.shape))
        self._ring_substeps = np.ones(REDO_WINDOW, dtype=int)  # n of the step from each slot
        self._slot = 0
        self._kept = 0
        self.stats["redone_steps"] = 0

    @property
    def time(self) -> float:
        return float(self.data.time)

    # --- state -----------------------------------------------------------------------------

    def place(self, rope_points: np.ndarray, tool_pose: Pose, half_opening: float) -> None:
        """Lay the rope at rope_points (N,3) and put the tool at rest at tool_pose."""
        self.rope.set_positions(self.data, rope_points)
        if self.plasticity is not None:
            self.plasticity.lay(self.data)
        self.tool.command(self.data, tool_pose.position, tool_pose.yaw)
        self.tool.set_jaws(self.data, half_opening)
        self.tool.snap_to_command(self.data)
        mujoco.mj_forward(self.model, self.data)
        self._floor = None
        self._unyielded = None
        self._kept = 0

    def state_written(self) -> None:
        """Call after writing qpos from outside (a restored snapshot): drops what the freeze
        check keeps while the rope does not move."""
        self._floor = None
        self._unyielded = None
        self._kept = 0

    def tcp_pose(self) -> Pose:
        p = self.tool.position(self.data)
        return Pose(float(p[0]), float(p[1]), float(p[2]), self.tool.yaw(self.data))

    def tcp_force(self) -> float:
        return float(np.linalg.norm(self.tool.force(self.data)))

    def tool_force_exceeds(self, limit: float) -> bool:
        """Cheap check for the protective stop: skipped while frozen (nothing touches), and
        the force is only summed when some contact involves the tool."""
        return not self.frozen and self.tool_in_contact() and self.tcp_force() > limit

    def tool_in_contact(self) -> bool:
        """Whether any contact of the last physics step involves a tool geom."""
        return self.tool.in_contact(self.data)

    def rope_points(self) -> np.ndarray:
        return self.rope.positions(self.data)

    # --- stepping --------------------------------------------------------------------------

    def step(self) -> None:
        """One physics step of dt: MuJoCo's, or a kinematic one while nothing can touch."""
        if self._can_freeze():
            self._frozen_step()
        else:
            self._step_physics()

    def settle(self, max_time: float = SETTLE_MAX) -> float:
        """Let the rope fall and come to rest; returns the simulated time it took."""
        start = self.data.time
        min_time = 0.3
        while self.data.time - start < max_time:
            self._step_physics()
            if self.data.time - start > min_time and self.rope.max_speed(self.data) < SETTLE_SPEED:
                break
        return float(self.data.time - start)

    def check_usable(self) -> None:
        """Raise SimulationDivergedError once a step has left the state unusable."""
        if self.broken:
            raise SimulationDivergedError(self.broken)

    def _step_physics(self) -> None:
        self.frozen = False
        self._floor = None
        self._keep(self._slot, inputs=True)
        self._ring_substeps[self._slot] = 1
        self._slot = (self._slot + 1) % REDO_WINDOW
        self._kept = min(self._kept + 1, REDO_WINDOW)
        mujoco.mj_step(self.model, self.data)  # the one dt step of a running twin
        if self.plasticity is not None:
            self._plastic_step()
        self.stats["steps"] += 1
        # The one-pass health check: every |qvel| under MAX_SPEED (NaN fails it) and a finite
        # qpos sum (NaN or inf fails it) clear all four checks at once; else the full check.
        w, r = self._warnings, self._resets
        if (w[r[0]] + w[r[1]] + w[r[2]] > 0
                or not float(np.abs(self._qvel).max()) < MAX_SPEED
                or not math.isfinite(float(self._qpos.sum()))):
            reason = self._unhealthy()
            if reason is not None:
                # the step's own time (a MuJoCo reset has set data.time to 0)
                failed_at = float(self._ring_physics[(self._slot - 1) % REDO_WINDOW][0]) + self.dt
                if not self._redo():
                    self._fail(reason, failed_at)

    def _keep(self, slot: int, *, inputs: bool) -> None:
        """Keep the state before a step (and the controls it runs with) in a ring slot."""
        mujoco.mj_getState(self.model, self.data, self._ring_physics[slot], _PHYSICS_STATE)
        if inputs:
            mujoco.mj_getState(self.model, self.data, self._ring_input[slot], _INPUT_STATE)
        if self.plasticity is not None:
            np.copyto(self._ring_rest[slot], self.rope.rest)

    def _redo(self) -> bool:
        """Redo the steps before a divergence finer; True once a try passes the check.

        A rope vertex squeezed hard (into the soft wall layer, or between a jaw and the
        groove) can snap through: its twist hinges spin up to 1500 rad/s in one 4 ms step and
        the segment rings for tens of milliseconds until a step throws a vertex past
        MAX_SPEED. Redoing the last step finer, or failing that the last quarter second (the
        snap included) with the same controls, passes through it. Only steps that would end
        the run take this path, so every run that did not diverge is unchanged, bit for bit.
        A longer try starts no further back than the ring's unbroken run (_unbroken, found
        before any long try rewrites the slots after its start)."""
        chain: int | None = None
        for back, n in REDO_TRIES:
            if back > 1:
                if chain is None:
                    chain = self._unbroken()
                back = min(back, chain)
                if back <= 1:
                    continue
            if self._replay(back, n):
                self.stats["redone_steps"] += back
                return True
        return False

    def _substeps(self, n: int) -> None:
        """One step of dt as n MuJoCo steps of dt / n (n = 1: a plain step), each followed
        by the plasticity's; time ends on the dt grid (mj_step's own sum t + dt)."""
        m, d = self.model, self.data
        t_next = float(d.time) + self.dt
        m.opt.timestep = self.dt / n
        try:
            for _ in range(n):
                mujoco.mj_step(m, d)
                if self.plasticity is not None:
                    self.plasticity.step(d)
        finally:
            m.opt.timestep = self.dt
        d.time = t_next

    def _unbroken(self) -> int:
        """How many of the ring's newest slots form one unbroken run: each re-stepped (dt, its
        controls) gives the next bit for bit, so nothing wrote the state between them (a test
        that sets qvel, a restored snapshot); a slot an earlier redo replayed is re-stepped
        as that redo stepped it. Replays start no further back. Costs one step per slot, on a
        divergence only."""
        m, d, rope = self.model, self.data, self.rope
        got = np.empty(self._ring_physics.shape[1])
        yields = self.plasticity.yields if self.plasticity is not None else 0
        count = 1
        while count < self._kept:
            prev = (self._slot - count - 1) % REDO_WINDOW
            nxt = (prev + 1) % REDO_WINDOW
            mujoco.mj_setState(m, d, self._ring_physics[prev], _PHYSICS_STATE)
            mujoco.mj_setState(m, d, self._ring_input[prev], _INPUT_STATE)
            if self.plasticity is not None:
                m.body_pos[rope.vertex_bodies] = self._ring_rest[prev]
                rope.rest[:] = self._ring_rest[prev]
            self._substeps(int(self._ring_substeps[prev]))
            mujoco.mj_getState(m, d, got, _PHYSICS_STATE)
            if not (np.array_equal(got, self._ring_physics[nxt])
                    and (self.plasticity is None
                         or np.array_equal(rope.rest, self._ring_rest[nxt]))):
                break
            count += 1
        if self.plasticity is not None:
            self.plasticity.yields = yields
        return count

    def _replay(self, back: int, n: int) -> bool:
        """Replay the ring's last `back` steps as n substeps of dt / n each, keeping the
        states they pass through in their slots; False at the first unhealthy step."""
        m, d, rope = self.model, self.data, self.rope
        first = (self._slot - back) % REDO_WINDOW
        mujoco.mj_setState(m, d, self._ring_physics[first], _PHYSICS_STATE)
        if self.plasticity is not None:
            m.body_pos[rope.vertex_bodies] = self._ring_rest[first]
            rope.rest[:] = self._ring_rest[first]
        self._unyielded = None
        for k in range(back):
            slot = (first + k) % REDO_WINDOW
            mujoco.mj_setState(m, d, self._ring_input[slot], _INPUT_STATE)
            self._keep(slot, inputs=False)
            self._ring_substeps[slot] = n
            self._clear_resets()
            self._substeps(n)
            if self._unhealthy() is not None:
                return False
        return True

    def _plastic_step(self) -> None:
        assert self.plasticity is not None
        if not self.sleep:  # an awake rope moves every step: nothing to skip
            self.plasticity.step(self.data)
            return
        q = self._qpos[self._rope_q]
        last = self._unyielded
        if (last is not None and np.array_equal(q, last[0])
                and np.array_equal(self.rope.rest, last[1])):
            return
        yielded = self.plasticity.step(self.data)
        self._unyielded = None if yielded else (q, self.rope.rest.copy())

    def _frozen_step(self) -> None:
        if not self.frozen:
            self.data.qvel[self.rope.dofs] = 0.0
            self.frozen = True
            self._kept = 0  # the ring replays physics steps only
        self.tool.snap_to_command(self.data)
        self.data.time += self.dt
        self.stats["frozen_steps"] += 1

    def _can_freeze(self) -> bool:
        """Nothing can touch anything: rope at rest, not held, tool clear above it all."""
        if not self.freeze_enabled or self.attached_vertex is not None:
            return False
        tool_z = min(self._qpos[self._hand_z], self._mocap_pos[self._mocap, 2])
        if tool_z < self._lowest_floor:  # in contact work: decided without touching the rope
            return False
        if not self.frozen and self.rope.max_speed(self.data) > SETTLE_SPEED:
            return False
        if self._floor is None:  # the rope moves only in physics steps (and place())
            rope_top = float(self.rope.positions(self.data)[:, 2].max()) + self.params.rope.radius
            self._floor = max(rope_top, self.channel.height) + FREEZE_CLEARANCE
        if tool_z < self._floor:
            return False
        # A held rope hangs from the jaws: physics must run whenever they touch it.
        return self.frozen or not self.tool.touches_rope(self.data)

    def _check_health(self) -> None:
        """Raise SimulationDivergedError when the current state is unusable."""
        reason = self._unhealthy()
        if reason:
            self._fail(reason)

    def _clear_resets(self) -> None:
        """Zero MuJoCo's reset warnings before a replayed step: a reset zeroes them itself and
        then counts one, so only a count from zero tells a new reset from an old one."""
        for w in self._resets:
            self.data.warning[w].number = 0

    def _fail(self, reason: str, at: float | None = None) -> None:
        t = self.data.time if at is None else at
        self.broken = f"twin diverged at t={t:.3f} s: {reason}; the state is unusable"
        raise SimulationDivergedError(self.broken)

    def _unhealthy(self) -> str | None:
        """Why the current state is unusable, or None when it is usable."""
        d = self.data
        for warning, what in _RESETS:
            if int(d.warning[warning].number) > 0:
                return f"MuJoCo reported {what} and reset the state"
        if not (np.all(np.isfinite(d.qpos)) and np.all(np.isfinite(d.qvel))):
            return "NaN in the state"
        if float(np.abs(d.qvel[self._linear_dofs]).max(initial=0.0)) > MAX_SPEED:
            return f"a body moved faster than {MAX_SPEED} m/s"
        if float(np.abs(d.qvel).max(initial=0.0)) > MAX_SPIN:
            return f"a joint spun faster than {MAX_SPIN} rad/s"
        return None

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
        self.update_kinematics()
        hand_rot = self.data.xmat[self.tool.hand_body].reshape(3, 3)
        self.model.eq_obj2id[eq] = int(self.rope.vertex_bodies[vertex])
        self.model.eq_data[eq, 0:3] = hand_rot.T @ (self.rope.positions(self.data)[vertex] - pos)
        self.model.eq_data[eq, 3:6] = 0.0
        self.data.eq_active[eq] = 1
        self.attached_vertex = vertex
        self._kept = 0  # the model changed: older steps cannot be replayed on it
        return True

    def detach(self) -> None:
        if self.attached_vertex is None:
            return
        eq = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_EQUALITY, "attach")
        self.data.eq_active[eq] = 0
        self.attached_vertex = None
        self._kept = 0

    # --- rendering -------------------------------------------------------------------------

    def render(self, camera: str = "overhead") -> Frame:
        """A frame from a named camera (ValueError naming the cameras for an unknown one)."""
        self.update_kinematics()
        return self.cameras.capture(self.data, camera)

    def update_kinematics(self) -> None:
        """Positions for rendering from the current qpos. After mj_step they lag one step,
        and a full mj_forward would touch the solver's warm start; this touches neither."""
        mujoco.mj_kinematics(self.model, self.data)
        mujoco.mj_camlight(self.model, self.data)
        mujoco.mj_flex(self.model, self.data)

    def close(self) -> None:
        self.cameras.close()
