"""The rope: its flexcomp, where its vertices' joints live, how to lay it in a shape, and
how to draw the paper's random "dropped" shapes.

The flexcomp is built `direct` (explicit points and edges), since the `grid` type refuses a
spacing at or below the rope's diameter; it compiles straight along x, and each vertex is a
body with three slide joints, so a shape is set as qpos = target - compiled position, which
keeps the rest shape straight (plasticity.py moves the rest shape where the rope yields).
"""

from __future__ import annotations

import dataclasses
import math

import mujoco
import numpy as np

from bt_gasket.backends.mujoco.params import TwinParams
from bt_gasket.backends.mujoco.walls import groove_centreline
from bt_gasket.geometry.channels import ChannelDef, Pose2D
from bt_gasket.geometry.paths import (
    at_distances,
    cumulative_length,
    resample,  # noqa: F401  (defined here before)
)

ROPE_NAME = "rope"


def flexcomp_xml(params: TwinParams, z: float, rgba: str) -> str:
    """The rope's <flexcomp>: straight along x, centred on (0, 0, z)."""
    rope, sol = params.rope, params.solver
    spacing = rope.length / (rope.vertices - 1)
    points = " ".join(f"{(i - (rope.vertices - 1) / 2) * spacing:.7g} 0 0"
                      for i in range(rope.vertices))
    edges = " ".join(f"{i} {i + 1}" for i in range(rope.vertices - 1))
    contact = f'solref="{_f(sol.solref)}" solimp="{_f(sol.solimp)}"'
    return f"""<flexcomp name="{ROPE_NAME}" type="direct" dim="1" point="{points}"
              element="{edges}" pos="0 0 {z}" radius="{rope.radius}" mass="{rope.mass}"
              rgba="{rgba}">
      <edge equality="true" solref="{_f(sol.solref)}" solimp="{_f(sol.solimp)}"/>
      <elasticity young="{rope.young}" poisson="{rope.poisson}" damping="{rope.damping}"/>
      <contact condim="3" friction="{rope.friction} 0.005 0.0001" selfcollide="none"
               {contact}/>
    </flexcomp>"""


def droop(params: TwinParams, overhang: float = 0.2) -> float:
    """Sag (m) of the tip of a level-clamped overhang under its own weight (the droop test).

    The overhang is rounded to whole segments; two clamped vertices set the slope at the edge.
    """
    rope = params.rope
    spacing = rope.length / (rope.vertices - 1)
    n = round(overhang / spacing) + 2
    piece = dataclasses.replace(rope, vertices=n, mass=rope.mass * (n - 1) * spacing / rope.length,
                                length=(n - 1) * spacing)
    flex = flexcomp_xml(dataclasses.replace(params, rope=piece), 1.0, "1 1 1 1")
    flex = flex.replace("</flexcomp>", '<pin id="0 1"/></flexcomp>')
    flex = flex.replace('<contact condim="3"', '<contact contype="0" conaffinity="0" condim="3"')
    xml = f"""<mujoco><option timestep="{params.solver.timestep}" integrator="discrete"/>
      <worldbody>{flex}</worldbody></mujoco>"""
    model = mujoco.MjModel.from_xml_string(xml)
    data = mujoco.MjData(model)
    mujoco.mj_step(model, data, nstep=int(6.0 / model.opt.timestep))
    return float(data.flexvert_xpos[1, 2] - data.flexvert_xpos[-1, 2])


def _f(values: tuple[float, ...]) -> str:
    return " ".join(f"{v:.6g}" for v in values)


class RopeState:
    """Index bookkeeping for the rope vertices of a compiled model."""

    def __init__(self, model: mujoco.MjModel) -> None:
        flex_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_FLEX, ROPE_NAME)
        self.flex_id = flex_id
        start = int(model.flex_vertadr[flex_id])
        count = int(model.flex_vertnum[flex_id])
        self.vertex_bodies = np.asarray(model.flex_vertbodyid[start:start + count], dtype=int)
        self.count = count
        jnt = model.body_jntadr[self.vertex_bodies]
        self.qpos_adr = np.asarray(model.jnt_qposadr[jnt], dtype=int)
        self.qvel_adr = np.asarray(model.jnt_dofadr[jnt], dtype=int)
        self.rest = np.asarray(model.body_pos[self.vertex_bodies], dtype=float).copy()
        q = (self.qpos_adr[:, None] + np.arange(3)[None, :]).ravel()
        v = (self.qvel_adr[:, None] + np.arange(3)[None, :]).ravel()
        self._q = q
        self._v = v
        # Every dof of the rope (vertex slides and twist hinges): all bodies the flex created.
        bodies = [b for b in range(model.nbody) if model.body(b).name.startswith(ROPE_NAME + "_")]
        self.dofs = np.array(
            [dof for b in bodies
             for dof in range(model.body_dofadr[b], model.body_dofadr[b] + model.body_dofnum[b])],
            dtype=int,
        )

    def positions(self, data: mujoco.MjData) -> np.ndarray:
        """Vertex positions (N,3), world, from qpos (valid without a forward pass)."""
        return self.rest + data.qpos[self._q].reshape(-1, 3)

    def set_positions(self, data: mujoco.MjData, points: np.ndarray) -> None:
        pts = np.asarray(points, dtype=float).reshape(self.count, 3)
        data.qpos[self._q] = (pts - self.rest).ravel()
        data.qvel[self._v] = 0.0

    def set_positions_keep_velocity(self, data: mujoco.MjData, points: np.ndarray) -> None:
        """Vertex positions from qpos against the current rest (a moved rest shape)."""
        data.qpos[self._q] = (np.asarray(points, dtype=float) - self.rest).ravel()

    def max_speed(self, data: mujoco.MjData) -> float:
        return float(np.max(np.abs(data.qvel[self._v]))) if self.count else 0.0


def lay_along_groove(channel: ChannelDef, pose: Pose2D, n: int, length: float,
                     start_s: float = 0.0) -> np.ndarray:
    """Vertex xy (n,2) at equal spacing along the groove's own centreline (corners filleted,
    walls.py), from arc-length fraction start_s; past an open channel's end it runs straight
    on, and round a closed one it wraps."""
    line = groove_centreline(channel, pose)
    total = cumulative_length(np.vstack([line, line[:1]]) if channel.closed else line)[-1]
    return at_distances(line, start_s * total + np.linspace(0.0, length, n),
                        closed=channel.closed)


def smooth_curve(rng: np.random.Generator, length: float, n: int,
                 max_turn: float = 2.6) -> np.ndarray:
    """A random smooth planar curve of the given length, (n,2), centred on the origin.

    Heading is a sum of three low-frequency sinusoids, scaled so the total turning stays
    under max_turn (< 2 pi, so no loop closes); crossings are also checked by the caller.
    """
    s = np.linspace(0.0, 1.0, n)
    heading = np.zeros(n)
    for k in (1, 2, 3):
        heading += rng.normal(0.0, 1.0 / k) * np.sin(k * math.pi * s + rng.uniform(0, 2 * math.pi))
    span = float(np.ptp(heading))
    target = rng.uniform(0.6, max_turn)
    if span > 1e-9:
        heading *= target / span
    step = length / (n - 1)
    xy = np.zeros((n, 2))
    xy[1:] = np.cumsum(step * np.column_stack([np.cos(heading[:-1]), np.sin(heading[:-1])]),
                       axis=0)
    return xy - (xy.min(axis=0) + xy.max(axis=0)) / 2


def self_clearance(points: np.ndarray, skip: int = 2) -> float:
    """Smallest distance between vertices at least `skip` apart along the rope."""
    p = np.asarray(points, dtype=float)[:, :2]
    d = np.linalg.norm(p[:, None, :] - p[None, :, :], axis=2)
    idx = np.arange(len(p))
    d[np.abs(idx[:, None] - idx[None, :]) < skip] = np.inf
    return float(d.min())
