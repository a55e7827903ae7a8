"""Bend hysteresis of the rope: an ideal elasto-plastic bending law on MuJoCo's elastic rod.

A braid keeps part of a bend (its fibres slip against each other under friction: a
Grosberg-type frictional couple), which MuJoCo 4's 1D flex cannot express (a flex `yield`
needs a 2D or 3D flex). But the rod reads its rest shape at run time from the vertex bodies'
`body_pos` once each hinge record of `flex_bending` has its curved-reference flag (entry 6)
set, with no recompile. So after each physics step, at every interior vertex, the rest bend
follows the current bend wherever the two differ by more than the yield bend
kappa_y * spacing (ideal plasticity: the excess becomes permanent), and qpos is shifted by the
change of rest position so no vertex moves. kappa_y = 0 means purely elastic (no object).

Bends are compared in each vertex's own frame (the rest's incoming edge rotated minimally onto
the current one), so carrying or turning the whole rope yields nothing.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from bt_gasket.backends.mujoco.rope import RopeState

HINGE_RECORD = 10  # entries per interior vertex in flex_bending (after one count entry)
CURVED_FLAG = 6  # the entry that makes the rod read its rest shape from body_pos


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.maximum(np.linalg.norm(v, axis=-1, keepdims=True), 1e-15)


def _turns(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit edge directions (N-1,3) and turning vectors (N-2,3): axis times angle."""
    t = _unit(np.diff(points, axis=0))
    cross = np.cross(t[:-1], t[1:])
    sin = np.linalg.norm(cross, axis=1)
    cos = np.einsum("ij,ij->i", t[:-1], t[1:])
    angle = np.arctan2(sin, cos)
    return t, cross * (angle / np.maximum(sin, 1e-15))[:, None]


def _min_rotate(a: np.ndarray, b: np.ndarray, p: np.ndarray) -> np.ndarray:
    """p rotated by the smallest rotations taking unit vectors a onto b (row-wise)."""
    k = np.cross(a, b)
    sin = np.linalg.norm(k, axis=-1, keepdims=True)
    cos = np.einsum("...j,...j->...", a, b)[..., None]
    k = k / np.maximum(sin, 1e-15)
    return (p * cos + np.cross(k, p) * sin
            + k * np.einsum("...j,...j->...", k, p)[..., None] * (1 - cos))


def _rotate(axis_angle: np.ndarray, p: np.ndarray) -> np.ndarray:
    """p rotated by axis-angle vectors (row-wise, Rodrigues)."""
    angle = np.linalg.norm(axis_angle, axis=-1, keepdims=True)
    k = axis_angle / np.maximum(angle, 1e-15)
    return (p * np.cos(angle) + np.cross(k, p) * np.sin(angle)
            + k * np.einsum("...j,...j->...", k, p)[..., None] * (1 - np.cos(angle)))


class BendPlasticity:
    """Moves the rope's rest shape where its bend exceeds the yield bend."""

    def __init__(self, model: mujoco.MjModel, rope: RopeState, yield_curvature: float) -> None:
        if yield_curvature <= 0:
            raise ValueError("yield_curvature must be > 0 for a plastic rope (0 is elastic)")
        self.model = model
        self.rope = rope
        adr = int(model.flex_bendingadr[rope.flex_id])
        count = int(model.flex_bending[adr])
        if count != rope.count - 2:
            raise ValueError(f"expected {rope.count - 2} hinge records, found {count}")
        flags = adr + 1 + CURVED_FLAG + HINGE_RECORD * np.arange(count)
        model.flex_bending[flags] = 1.0
        rest = rope.rest
        self.spacing = float(np.linalg.norm(np.diff(rest, axis=0), axis=1).mean())
        self.yield_bend = yield_curvature * self.spacing
        self.yields = 0  # steps on which some vertex yielded

    def rest_curvature(self) -> np.ndarray:
        """|rest curvature| (1/m) at each interior vertex."""
        _, psi = _turns(self.rope.rest)
        return np.linalg.norm(psi, axis=1) / self.spacing

    def lay(self, data: mujoco.MjData) -> None:
        """Yield the rest shape to a freshly laid rope, as if it had been bent into its shape
        slowly: call it after placing the rope, before the first step. Left to the first
        step instead, the rod feels the laid bends against its straight rest for one step;
        on a rope laid with kinks (a sharp polyline's 74 degree corner) that impulse spun the
        twist hinges up to 8600 rad/s and diverged within 0.06 s."""
        self.step(data)

    def relax(self, data: mujoco.MjData) -> None:
        """Take the current shape as the rest shape: a braid left in a shape for a while
        (pressed into a groove, coiled) creeps into it, so it holds it with no bend stress."""
        x = self.rope.positions(data)
        self.model.body_pos[self.rope.vertex_bodies] = x
        self.rope.rest[:] = x
        self.rope.set_positions_keep_velocity(data, x)

    def step(self, data: mujoco.MjData) -> bool:
        """After mj_step: yield where needed; True when the rest shape moved."""
        rest = self.rope.rest
        x = self.rope.positions(data)
        t, phi = _turns(x)
        tr, psi = _turns(rest)
        psi = _min_rotate(tr[:-1], t[:-1], psi)  # the rest bend in the current vertex frame
        excess = phi - psi
        size = np.linalg.norm(excess, axis=1)
        over = size > self.yield_bend
        if not np.any(over):
            return False
        psi[over] += excess[over] * (1 - self.yield_bend / size[over])[:, None]
        self._set_rest(data, x, t, psi)
        self.yields += 1
        return True

    def _set_rest(self, data: mujoco.MjData, x: np.ndarray, t: np.ndarray,
                  psi: np.ndarray) -> None:
        """Rebuild the rest polyline from its bends (given in the current vertex frames),
        align it to the rope, and shift qpos so the rope stays where it is."""
        turned = _rotate(psi, t[:-1])  # each next rest edge, in the current frame
        edge = np.empty_like(t)
        edge[0] = t[0]
        # Carry each step over to the rest's own frame: the minimal rotation t[i] -> edge[i].
        for i in range(len(psi)):
            edge[i + 1] = _min_rotate(t[i], edge[i], turned[i])
        lengths = np.linalg.norm(np.diff(self.rope.rest, axis=0), axis=1)[:, None]
        new = np.vstack([np.zeros(3), np.cumsum(edge * lengths, axis=0)])
        new = _align(new, x)
        self.model.body_pos[self.rope.vertex_bodies] = new
        self.rope.rest[:] = new
        self.rope.set_positions_keep_velocity(data, x)


def _align(points: np.ndarray, target: np.ndarray) -> np.ndarray:
    """points moved rigidly onto target in the least-squares sense (Kabsch)."""
    pc, tc = points.mean(axis=0), target.mean(axis=0)
    h = (points - pc).T @ (target - tc)
    u, _, vt = np.linalg.svd(h)
    d = math.copysign(1.0, float(np.linalg.det(vt.T @ u.T)))
    rot = vt.T @ np.diag([1.0, 1.0, d]) @ u.T
    return (points - pc) @ rot.T + tc


def bend_plasticity(model: mujoco.MjModel, rope: RopeState,
                    yield_curvature: float) -> BendPlasticity | None:
    """The plasticity of a rope with this yield curvature, or None for an elastic rope."""
    return BendPlasticity(model, rope, yield_curvature) if yield_curvature > 0 else None
