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
        self._check = _YieldCheck(rope)

    @property
    def skip_resting(self) -> bool:
        """Whether a check the resting-rope bound decides is skipped (exact; on by default)."""
        return self._check.skip_resting

    @skip_resting.setter
    def skip_resting(self, on: bool) -> None:
        self._check.skip_resting = bool(on)
        self._check._ref = None

    @property
    def skipped(self) -> int:
        """Checks the resting-rope bound decided (no yield) without the full check."""
        return self._check.skipped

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
        check = self._check
        if not check.excess_over(data, self.yield_bend):
            return False
        size, psi = check.size, check.psi  # copies, in the (N, 3) layout
        over = size > self.yield_bend
        psi[over] += check.excess[over] * (1 - self.yield_bend / size[over])[:, None]
        self._set_rest(data, check.x, check.t, psi)
        self.yields += 1
        return True

    def _set_rest(self, data: mujoco.MjData, x: np.ndarray, t: np.ndarray,
                  psi: np.ndarray) -> None:
        """Rebuild the rest polyline from its bends (given in the current vertex frames),
        align it to the rope, and shift qpos so the rope stays where it is."""
        turned = _rotate(psi, t[:-1])  # each next rest edge, in the current frame
        edge = np.empty_like(t)
        edge[0] = t[0]
        # Carry each step over to the rest's own frame: the minimal rotation t[i] -> edge[i]
        # (a recurrence, so one hinge at a time, in floats: _min_rotate's arithmetic).
        _carry(t[:-1].tolist(), turned.tolist(), edge)
        lengths = np.linalg.norm(np.diff(self.rope.rest, axis=0), axis=1)[:, None]
        new = np.vstack([np.zeros(3), np.cumsum(edge * lengths, axis=0)])
        new = _align(new, x)
        self.model.body_pos[self.rope.vertex_bodies] = new
        self.rope.rest[:] = new
        self.rope.set_positions_keep_velocity(data, x)


def _carry(t: list[list[float]], turned: list[list[float]], edge: np.ndarray) -> None:
    """edge[i + 1] = _min_rotate(t[i], edge[i], turned[i]) for each hinge i, in order: the same
    operations in the same order as the numpy version (np.einsum adds three products as
    (first + last) + middle), so the same bits."""
    b0, b1, b2 = (float(v) for v in edge[0])
    rows = []
    for (a0, a1, a2), (p0, p1, p2) in zip(t, turned, strict=True):
        k0, k1, k2 = a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0
        sin = math.sqrt(k0 * k0 + k1 * k1 + k2 * k2)
        cos = (a0 * b0 + a2 * b2) + a1 * b1  # np.einsum's order over three terms
        m = 1e-15 if sin < 1e-15 else sin  # np.maximum: NaN stays NaN
        k0, k1, k2 = k0 / m, k1 / m, k2 / m
        kp, om = (k0 * p0 + k2 * p2) + k1 * p1, 1 - cos
        c0, c1, c2 = k1 * p2 - k2 * p1, k2 * p0 - k0 * p2, k0 * p1 - k1 * p0
        b0 = p0 * cos + c0 * sin + k0 * kp * om
        b1 = p1 * cos + c1 * sin + k1 * kp * om
        b2 = p2 * cos + c2 * sin + k2 * kp * om
        rows.append((b0, b1, b2))
    edge[1:] = rows


class _YieldCheck:
    """The per-step part of BendPlasticity.step, over all hinges at once.

    The same operations in the same order as _turns and _min_rotate, so the same bits, but
    without the per-call overhead of np.cross and np.linalg.norm: vectors are stored by
    component ((3, n), each row contiguous) in preallocated buffers, and twice over
    ([v0 v1 v2 v0 v1 v2]), so a cross product is rows 1:4 times rows 2:5 minus rows 2:5 times
    rows 1:4, three array operations. The rest shape's edges and bends are kept until the
    rest shape changes.
    """

    def __init__(self, rope: RopeState) -> None:
        self.rope = rope
        n = rope.count
        e, h = max(n - 1, 0), max(n - 2, 0)
        q = rope.qpos_adr
        # The rope's qpos is one block when the vertex joints follow each other (the twin).
        self._block = (slice(int(q[0]), int(q[0]) + 3 * n)
                       if n > 1 and bool((np.diff(q) == 3).all()) else None)
        self._x = np.empty((3, n))
        self._d = np.empty((3, e))
        self._dd = np.empty((3, e))
        self._len = np.empty(e)
        self._t6 = np.empty((6, e))
        self._c = np.empty((3, h))
        self._tmp = np.empty((3, h))
        self._s = np.empty(h)
        self._s2 = np.empty(h)
        self._cos = np.empty(h)
        self._angle = np.empty(h)
        self._phi = np.empty((3, h))
        self._k6 = np.empty((6, h))
        self._kn = np.empty(h)
        self._kcos = np.empty(h)
        self._kp = np.empty(h)
        self._om = np.empty(h)
        self._a = np.empty((3, h))
        self._psi = np.empty((3, h))
        self._excess = np.empty((3, h))
        self._size = np.empty(h)
        self._over = np.empty(h, dtype=bool)
        self._rest_seen = b""
        self._tr6 = np.empty((6, e))
        self._psi6 = np.empty((6, h))
        # The last full check that yielded nothing, for the resting-rope bound (resting()).
        self.skip_resting = True
        self._ref_q = np.empty(3 * n)
        self._ref_dq = np.empty(3 * n)
        self._ref: tuple[float, float, float, float] | None = None
        self._psi_max = 0.0
        self._theta_max = 0.0
        self.skipped = 0  # checks decided by the bound

    # What step() reads after a yield, in the (N, 3) layout of the rest of the module.
    @property
    def x(self) -> np.ndarray:
        return self._x.T.copy()

    @property
    def t(self) -> np.ndarray:
        return self._t6[:3].T.copy()

    @property
    def psi(self) -> np.ndarray:
        return self._psi.T.copy()

    @property
    def excess(self) -> np.ndarray:
        return self._excess.T.copy()

    @property
    def size(self) -> np.ndarray:
        return self._size.copy()

    def _rest_frame(self) -> None:
        rest = self.rope.rest
        seen = rest.tobytes()  # the rest shape is also written from outside (relax, restore)
        if seen == self._rest_seen:
            return
        self._turns_into(np.ascontiguousarray(rest.T), self._tr6, self._psi6[:3])
        self._psi6[3:] = self._psi6[:3]
        self._rest_seen = seen
        self._ref = None
        p = self._psi6[:3]
        self._psi_max = float(np.sqrt((p * p).sum(axis=0)).max(initial=0.0))

    def _turns_into(self, x: np.ndarray, t6: np.ndarray, phi: np.ndarray) -> None:
        """_turns(x.T): unit edges into t6 (twice over), turning vectors into phi."""
        d, lng = self._d, self._len
        np.subtract(x[:, 1:], x[:, :-1], out=d)
        _norm(d, self._dd, lng)
        np.maximum(lng, 1e-15, out=lng)
        np.divide(d, lng, out=t6[:3])
        t6[3:] = t6[:3]
        c, tmp, s = self._c, self._tmp, self._s
        _cross(t6[:, :-1], t6[:, 1:], c, tmp)
        _norm(c, tmp, s)
        _dot(t6[:3, :-1], t6[:3, 1:], tmp, self._cos)
        angle = np.arctan2(s, self._cos, out=self._angle)
        self._theta_max = float(angle.max(initial=0.0))
        np.divide(angle, np.maximum(s, 1e-15, out=self._s2), out=angle)
        np.multiply(c, angle, out=phi)

    def excess_over(self, data: mujoco.MjData, yield_bend: float) -> bool:
        """Whether some hinge's bend excess exceeds the yield bend (then x, t, psi, excess
        and size hold what step() needs)."""
        self._rest_frame()
        if self._ref is not None and self.skip_resting and self._resting(data, yield_bend):
            self.skipped += 1
            return False
        rest, x = self.rope.rest, self._x
        if self._block is not None:
            np.add(rest.T, data.qpos[self._block].reshape(-1, 3).T, out=x)
        else:
            x[:] = self.rope.positions(data).T
        t6 = self._t6
        self._turns_into(x, t6, self._phi)
        tmp = self._tmp
        # _min_rotate(tr[:-1], t[:-1], rest bends): the rest bends in the current frames
        tr6, p6, k6, kn = self._tr6, self._psi6, self._k6, self._kn
        k, p = k6[:3], p6[:3]
        _cross(tr6[:, :-1], t6[:, :-1], k, tmp)
        _norm(k, tmp, kn)
        kcos = _dot(tr6[:3, :-1], t6[:3, :-1], tmp, self._kcos)
        np.divide(k, np.maximum(kn, 1e-15, out=self._s2), out=k)
        k6[3:] = k
        psi, a = self._psi, self._a
        np.multiply(p, kcos, out=psi)
        _cross(k6, p6, a, tmp)
        np.multiply(a, kn, out=a)
        np.add(psi, a, out=psi)
        kp = _dot(k, p, tmp, self._kp)
        om = np.subtract(1, kcos, out=self._om)
        np.multiply(k, kp, out=a)
        np.multiply(a, om, out=a)
        np.add(psi, a, out=psi)
        np.subtract(self._phi, psi, out=self._excess)
        _norm(self._excess, a, self._size)
        over = bool(np.greater(self._size, yield_bend, out=self._over).any())
        if not over and self._block is not None and self.skip_resting:
            np.copyto(self._ref_q, data.qpos[self._block])
            cos_min = float(kcos.min(initial=1.0))
            self._ref = (float(self._size.max(initial=0.0)), float(self._len.min()),
                         self._theta_max, math.acos(max(-1.0, min(1.0, cos_min))))
        return over

    def _resting(self, data: mujoco.MjData, yield_bend: float) -> bool:
        """True when no hinge can exceed the yield bend, proven from how far the rope moved
        since the last full check that found none (same rest shape), so the full check would
        also say no (a check that yields nothing changes nothing: skipping it is exact).

        With every vertex within d of its place then (d: the largest qpos change times
        sqrt 3, plus rounding), each unit edge moves by at most D = 4 d / l_min (an edge's
        ends move by 2 d; |u(e') - u(e)| <= 2 |e' - e| / |e|). A bend phi = (a x b) g(theta),
        g = theta / sin theta, changes by at most pi (|da| + |db|) while theta <= pi / 2
        (|a' x b' - a x b| <= |da| + |db|, g <= pi / 2, g' <= 1, |d theta| <= pi / 2 (|da| +
        |db|)); the rest bend turned into the current frame, R(tr -> a) psi, by at most
        5 |psi| |da| while the angle tr -> a stays under pi / 2 (|dR| <= 5 |da| from R = I +
        [w]x + w w^T / (1 + c) - (1 - c) I). So each excess moves by at most
        (2 pi + 5 |psi|max) D; the conditions are kept with the same margin."""
        assert self._ref is not None and self._block is not None
        size_max, l_min, theta_max, phi_max = self._ref
        dq = self._ref_dq
        np.subtract(data.qpos[self._block], self._ref_q, out=dq)
        np.abs(dq, out=dq)
        d = (float(dq.max()) * math.sqrt(3.0) + 1e-12)
        turn = 4.0 * d / l_min
        limit = math.pi / 2 - 1e-6
        return bool((size_max + (2 * math.pi + 5 * self._psi_max) * turn
                     < yield_bend * (1 - 1e-9))
                    and theta_max + math.pi * turn <= limit
                    and phi_max + math.pi / 2 * turn <= limit)


def _cross(a6: np.ndarray, b6: np.ndarray, out: np.ndarray, tmp: np.ndarray) -> None:
    """np.cross of the columns of a and b, each stored twice over by component:
    (a1 b2 - a2 b1, a2 b0 - a0 b2, a0 b1 - a1 b0), formed as np.cross forms them."""
    np.multiply(a6[1:4], b6[2:5], out=out)
    np.multiply(a6[2:5], b6[1:4], out=tmp)
    np.subtract(out, tmp, out=out)


def _norm(v: np.ndarray, tmp: np.ndarray, out: np.ndarray) -> np.ndarray:
    """np.linalg.norm(v.T, axis=-1): (v0^2 + v1^2) + v2^2 (add.reduce's order), then sqrt."""
    np.multiply(v, v, out=tmp)
    np.add(tmp[0], tmp[1], out=out)
    np.add(out, tmp[2], out=out)
    return np.sqrt(out, out=out)


def _dot(a: np.ndarray, b: np.ndarray, tmp: np.ndarray, out: np.ndarray) -> np.ndarray:
    """np.einsum("ij,ij->i", a.T, b.T): einsum adds three products as (first + last) + middle."""
    np.multiply(a, b, out=tmp)
    np.add(tmp[0], tmp[2], out=out)
    return np.add(out, tmp[1], out=out)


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
