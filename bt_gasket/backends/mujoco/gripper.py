"""The tool: a hand welded to a mocap target, two position-controlled jaws, and the wrist
force a UR5's F/T sensor would report.

MuJoCo's force sensors skip flex contacts, so the force is summed from the
contacts themselves: every contact on a pad or tip, turned into the world frame. The jaws'
squeeze on a held rope cancels in that sum, as it does in a real wrist sensor.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from bt_gasket.backends.mujoco.params import GripperParams

TOOL_GEOMS = ("pad_left", "tip_left", "pad_right", "tip_right")
_NO_FORCES = np.zeros((0, 3))
_NO_FORCES.flags.writeable = False
_NO_ROPE = np.zeros(0, dtype=bool)
_NO_ROPE.flags.writeable = False


def yaw_quat(yaw: float) -> np.ndarray:
    return np.array([math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)])


def quat_yaw(q: np.ndarray) -> float:
    w, x, y, z = (float(v) for v in q)
    return math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))


class Tool:
    """Ids and state of the hand, jaws and the idealised attachment."""

    def __init__(self, model: mujoco.MjModel, params: GripperParams, rope_flex: int) -> None:
        self.model = model
        self.params = params
        self.rope_flex = rope_flex
        def body(name: str) -> int:
            return int(mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name))

        self.mocap = int(model.body_mocapid[body("hand_target")])
        hand_joint = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, "hand_free")
        self.hand_qpos = int(model.jnt_qposadr[hand_joint])
        self.hand_dof = int(model.jnt_dofadr[hand_joint])
        jaws = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, n)
                for n in ("jaw_left", "jaw_right")]
        self.jaw_qpos = np.array([model.jnt_qposadr[j] for j in jaws])
        self.jaw_dof = np.array([model.jnt_dofadr[j] for j in jaws])
        self.jaw_range = np.array(model.jnt_range[jaws[0]])
        self._jaw_lo, self._jaw_hi = (float(v) for v in self.jaw_range)
        self.actuators = np.array(
            [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, n)
             for n in ("jaw_left", "jaw_right")]
        )
        self._jaw_pairs = [(int(a), int(q)) for a, q in zip(self.actuators, self.jaw_qpos,
                                                            strict=True)]
        self.geoms = np.array(
            [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, n) for n in TOOL_GEOMS]
        )
        # Lookup table over geom ids, with a trailing False for the -1 of a flex side.
        self.is_tool = np.zeros(model.ngeom + 1, dtype=bool)
        self.is_tool[self.geoms] = True
        self.hand_body = body("hand")
        self.weld = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_EQUALITY, "hand_weld")

    # --- command ---------------------------------------------------------------------------

    def command(self, data: mujoco.MjData, position: np.ndarray, yaw: float) -> None:
        data.mocap_pos[self.mocap] = position
        data.mocap_quat[self.mocap] = yaw_quat(yaw)

    def commanded(self, data: mujoco.MjData) -> tuple[np.ndarray, float]:
        return data.mocap_pos[self.mocap].copy(), quat_yaw(data.mocap_quat[self.mocap])

    def set_jaws(self, data: mujoco.MjData, half_opening: float) -> None:
        """Position target of each jaw's inner face from the centre (negative: overtravel)."""
        data.ctrl[self.actuators] = half_opening

    def close_target(self) -> float:
        return -self.params.close_overtravel

    # --- state -----------------------------------------------------------------------------

    def position(self, data: mujoco.MjData) -> np.ndarray:
        """TCP position from qpos (the hand origin is the TCP); valid without a forward pass."""
        return data.qpos[self.hand_qpos:self.hand_qpos + 3].copy()

    def yaw(self, data: mujoco.MjData) -> float:
        return quat_yaw(data.qpos[self.hand_qpos + 3:self.hand_qpos + 7])

    def gap(self, data: mujoco.MjData) -> float:
        """Distance between the jaws' inner faces, m."""
        return float(data.qpos[self.jaw_qpos].sum())

    def jaw_speed(self, data: mujoco.MjData) -> float:
        return float(np.abs(data.qvel[self.jaw_dof]).max())

    def snap_to_command(self, data: mujoco.MjData) -> None:
        """Put the hand exactly on its mocap target at rest, and the jaws on their targets
        (used while the rope is frozen and nothing can touch the tool)."""
        # Every frozen step calls this: each buffer is looked up once, and the two jaw targets
        # are clipped as plain floats (np.clip's result, bit for bit, without its overhead).
        qpos, qvel, ctrl = data.qpos, data.qvel, data.ctrl
        h = self.hand_qpos
        qpos[h:h + 3] = data.mocap_pos[self.mocap]
        qpos[h + 3:h + 7] = data.mocap_quat[self.mocap]
        qvel[self.hand_dof:self.hand_dof + 6] = 0.0
        lo, hi = self._jaw_lo, self._jaw_hi
        for actuator, adr in self._jaw_pairs:
            qpos[adr] = min(max(float(ctrl[actuator]), lo), hi)
        qvel[self.jaw_dof] = 0.0

    # --- contact -----------------------------------------------------------------------------

    def contacts(self, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
        """World force on the tool of each of its contacts (K,3), and which touch the rope."""
        # This runs every physics step of a press or slide: each field of the contact list
        # is read once (the list is already ncon long), and the tool's contacts are picked
        # by index; the arithmetic on them is unchanged, so the force is the same bit for bit.
        con = data.contact
        geom = con.geom
        if not len(geom):
            return _NO_FORCES, _NO_ROPE
        tool = self.is_tool[geom]
        if not tool.any():
            return _NO_FORCES, _NO_ROPE
        first, second = tool[:, 0], tool[:, 1]
        adr = con.efc_address
        sel = np.flatnonzero((first ^ second) & (adr >= 0))
        if not len(sel):
            return _NO_FORCES, _NO_ROPE
        adr = adr[sel]
        dim = con.dim[sel]
        frame = con.frame[sel].reshape(-1, 3, 3)
        efc = data.efc_force
        local = np.zeros((len(adr), 3))
        local[:, 0] = efc[adr]
        tangential = dim >= 3
        local[tangential, 1] = efc[adr[tangential] + 1]
        local[tangential, 2] = efc[adr[tangential] + 2]
        world = np.einsum("nij,ni->nj", frame, local)
        # The contact force acts on the second object along the normal (first -> second).
        on_second = second[sel]
        sign = np.where(on_second, 1.0, -1.0)
        flex = con.flex[sel]
        other_flex = np.where(on_second, flex[:, 0], flex[:, 1])
        return world * sign[:, None], other_flex == self.rope_flex

    def force(self, data: mujoco.MjData) -> np.ndarray:
        """Net contact force on the tool (3,), world frame, N."""
        f, _ = self.contacts(data)
        return f.sum(axis=0) if len(f) else np.zeros(3)

    def in_contact(self, data: mujoco.MjData) -> bool:
        """Whether any contact of the last physics step involves a tool geom."""
        geom = data.contact.geom
        return bool(len(geom)) and bool(self.is_tool[geom].any())

    def touches_rope(self, data: mujoco.MjData) -> bool:
        _, rope = self.contacts(data)
        return bool(np.any(rope))
