"""A whole path's joint-space check in one numpy pass: every sample solved, limited and cleared.

The per-sample check (checks.py: one IK, one Jacobian, one collision query at a time) costs
about 1.5 ms a sample, 80 ms for a 47 cm MoveTo; done here for all samples of a line at once
it costs a few ms. The arm stays on the IK branch (shoulder, wrist, elbow signs) it starts
on, as the robot's moveL does; from the first sample where another branch would lie nearer
the previous joints than its own, the branch jumps more than `MAX_STEP_RAD`, or a check
fails, the per-sample check takes the path over (the samples before it are the ones it
would have solved), and words the reason; a line whose joints would jump between two
samples (a change of branch) it refuses too. So this pass never refuses a path on its own
terms. Every joint stays within its range: the elbow in (-pi, pi) (kinematics.py).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import cv2
import numpy as np

from bt_gasket.backends.arm.cell import (
    GROUNDED,
    LINKS,
    SELF_PAIRS,
    CellModel,
    segment_distances,
)
from bt_gasket.backends.arm.kinematics import TWO_PI, ArmModel, pose_matrix

MAX_STEP_RAD = 0.5  # a joint turning more than this between two samples: not a smooth path
_RADII = np.array([r for _, r in LINKS])
_GROUNDED = np.array([n in GROUNDED for n, _ in LINKS])
_PAIR_I = np.array([i for i, _ in SELF_PAIRS])
_PAIR_J = np.array([j for _, j in SELF_PAIRS])
_SIGNS = [(s1, s5, s3) for s1 in (1, -1) for s5 in (1, -1) for s3 in (1, -1)]


def dh_batch(arm: ArmModel, i: int, theta: np.ndarray) -> np.ndarray:
    """(N,4,4) DH transforms of joint i at angles theta (N,)."""
    ct, st = np.cos(theta), np.sin(theta)
    ca, sa = math.cos(arm.alpha[i]), math.sin(arm.alpha[i])
    out = np.zeros((len(theta), 4, 4))
    out[:, 0, 0], out[:, 0, 1], out[:, 0, 2], out[:, 0, 3] = ct, -st * ca, st * sa, arm.a[i] * ct
    out[:, 1, 0], out[:, 1, 1], out[:, 1, 2], out[:, 1, 3] = st, ct * ca, -ct * sa, arm.a[i] * st
    out[:, 2, 1], out[:, 2, 2], out[:, 2, 3] = sa, ca, arm.d[i]
    out[:, 3, 3] = 1.0
    return out


def rigid_inverse_batch(t: np.ndarray) -> np.ndarray:
    out = np.zeros_like(t)
    rt = np.swapaxes(t[:, :3, :3], 1, 2)
    out[:, :3, :3] = rt
    out[:, :3, 3] = -np.einsum("nij,nj->ni", rt, t[:, :3, 3])
    out[:, 3, 3] = 1.0
    return out


def frames_batch(arm: ArmModel, q: np.ndarray) -> np.ndarray:
    """(N,7,4,4): the frames T_0^0 .. T_0^6 at each row of joints q (N,6)."""
    out = np.zeros((len(q), 7, 4, 4))
    out[:, 0] = np.eye(4)
    for i in range(6):
        out[:, i + 1] = out[:, i] @ dh_batch(arm, i, q[:, i])
    return out


def manipulability_batch(arm: ArmModel, fs: np.ndarray) -> np.ndarray:
    """Yoshikawa's measure at the flange for each row of frames (kinematics.manipulability)."""
    z, o = fs[:, :6, :3, 2], fs[:, :6, :3, 3]
    jac = np.zeros((len(fs), 6, 6))
    jac[:, :3, :] = np.swapaxes(np.cross(z, fs[:, 6:7, :3, 3] - o), 1, 2)
    jac[:, 3:, :] = np.swapaxes(z, 1, 2)
    return np.asarray(np.abs(np.linalg.det(jac)))


def inverse_branches(arm: ArmModel, target: np.ndarray, q6_free: float) -> np.ndarray:
    """(8,N,6): kinematics.inverse_all's solutions for each flange target (N,4,4), one row per
    branch in its order (shoulder, wrist, elbow signs); NaN where a branch has none."""
    d4, d6, a2, a3 = arm.d[3], arm.d[5], arm.a[1], arm.a[2]
    r, p = target[:, :3, :3], target[:, :3, 3]
    p05 = p - d6 * r[:, :, 2]
    rho = np.hypot(p05[:, 0], p05[:, 1])
    with np.errstate(invalid="ignore", divide="ignore"):
        ok0 = (rho >= abs(d4)) & (rho >= 1e-12)
        phi = np.arctan2(p05[:, 1], p05[:, 0])
        psi = np.arccos(np.clip(d4 / np.where(ok0, rho, 1.0), -1.0, 1.0))
        out = np.full((8, len(target), 6), np.nan)
        for b, (s1, s5, s3) in enumerate(_SIGNS):
            t1 = phi + s1 * psi + math.pi / 2
            c1, n1 = np.cos(t1), np.sin(t1)
            c5 = (p[:, 0] * n1 - p[:, 1] * c1 - d4) / d6
            ok = ok0 & (np.abs(c5) <= 1 + 1e-9)
            t5 = s5 * np.arccos(np.clip(c5, -1.0, 1.0))
            n5 = np.sin(t5)
            small = np.abs(n5) < 1e-9
            safe = np.where(small, 1.0, n5)
            t6 = np.where(small, q6_free,
                          np.arctan2((-r[:, 0, 1] * n1 + r[:, 1, 1] * c1) / safe,
                                     (r[:, 0, 0] * n1 - r[:, 1, 0] * c1) / safe))
            t45 = dh_batch(arm, 4, t5) @ dh_batch(arm, 5, t6)
            t14 = rigid_inverse_batch(dh_batch(arm, 0, t1)) @ target @ rigid_inverse_batch(t45)
            px, py = t14[:, 0, 3], t14[:, 1, 3]
            c3 = (px * px + py * py - a2 * a2 - a3 * a3) / (2 * a2 * a3)
            ok &= np.abs(c3) <= 1 + 1e-9
            t3 = s3 * np.arccos(np.clip(c3, -1.0, 1.0))
            t2 = np.arctan2(py, px) - np.arctan2(a3 * np.sin(t3), a2 + a3 * np.cos(t3))
            t34 = rigid_inverse_batch(dh_batch(arm, 1, t2) @ dh_batch(arm, 2, t3)) @ t14
            t4 = np.arctan2(t34[:, 1, 0], t34[:, 0, 0])
            sol = np.stack([t1, t2, t3, t4, t5, t6], axis=1)
            sol = (sol + math.pi) % TWO_PI - math.pi
            out[b] = np.where(ok[:, None], sol, np.nan)
    return out


def line_targets(a: np.ndarray, b: np.ndarray, n: int) -> np.ndarray:
    """(n,4,4): the poses k/n of the way from a to b, k = 1..n, as moveL interpolates them
    (kinematics.interpolate_pose, all at once)."""
    u = np.arange(1, n + 1) / n
    rel = cv2.Rodrigues(np.ascontiguousarray(a[:3, :3].T @ b[:3, :3]))[0].ravel()
    angle = float(np.linalg.norm(rel))
    k = np.zeros((3, 3))
    if angle > 1e-12:
        x, y, z = rel / angle
        k = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
    th = angle * u
    turns = (np.eye(3)[None] + np.sin(th)[:, None, None] * k[None]
             + (1 - np.cos(th))[:, None, None] * (k @ k)[None])
    out = np.zeros((n, 4, 4))
    out[:, :3, :3] = a[:3, :3][None] @ turns
    out[:, :3, 3] = (1 - u)[:, None] * a[:3, 3] + u[:, None] * b[:3, 3]
    out[:, 3, 3] = 1.0
    return out


def follow_branch(sols: np.ndarray, current: Sequence[float], max_step: float = MAX_STEP_RAD,
                  ranges: Sequence[tuple[float, float]] | None = None
                  ) -> tuple[np.ndarray, int]:
    """The joints along the samples on the branch nearest `current` at the first sample (each
    joint shifted by whole turns toward the previous sample within its range, as
    kinematics.shift_within does), and how many samples that holds for: it stops at the first
    where the branch has no solution in range, jumps more than max_step or is not the nearest."""
    n = sols.shape[1]
    prev = np.asarray(current, dtype=float)
    lo, hi = (None, None) if ranges is None else np.asarray(ranges, dtype=float).T
    path = np.empty((n, 6))
    branch = -1
    for k in range(n):
        cand = sols[:, k, :]
        shifted = cand + np.round((prev - cand) / TWO_PI) * TWO_PI
        if lo is not None and hi is not None:
            shifted = np.where(shifted > hi, shifted - TWO_PI,
                               np.where(shifted < lo, shifted + TWO_PI, shifted))
            shifted = np.where((shifted >= lo) & (shifted <= hi), shifted, np.nan)
        cost = np.max(np.abs(shifted - prev), axis=1)
        cost = np.where(np.isnan(cost), np.inf, cost)
        best = int(np.argmin(cost))
        if branch < 0:
            branch = best
        if best != branch or not (math.isfinite(cost[branch]) and cost[branch] <= max_step):
            return path[:k], k
        path[k] = prev = shifted[branch]
    return path, n


def first_unclear(cell: CellModel, q: np.ndarray, limits: Sequence[tuple[float, float]],
                  min_manipulability: float | None) -> int | None:
    """The first row of q (N,6) outside the limits, (when given) under the manipulability
    threshold, or in collision with the cell's boxes or itself (cell.CellModel.collision);
    None when every row is clear."""
    n = len(q)
    if n == 0:
        return None
    lim = np.asarray(limits, dtype=float)
    bad = ~np.all((q >= lim[:, 0]) & (q <= lim[:, 1]), axis=1)  # NaN is never inside
    fs = frames_batch(cell.arm, q)
    if min_manipulability is not None:
        bad |= ~(manipulability_batch(cell.arm, fs) >= min_manipulability)
    a, b = _segments_batch(cell, fs)
    # a link whose middle is farther from a box than its half length and radius cannot touch
    # it (the distance changes no faster than the point moves): only the others are sampled
    mid, half = (a + b) / 2, np.linalg.norm(b - a, axis=2) / 2
    radii = np.broadcast_to(_RADII, (n, len(LINKS)))
    u = np.linspace(0.0, 1.0, cell.samples)[None, :, None]
    for box in cell.boxes:
        near = box.distance(mid.reshape(-1, 3)).reshape(n, -1) - half - radii < cell.clearance
        if box.name in ("table", "base_mount"):
            near &= ~_GROUNDED
        if not near.any():
            continue
        sa, sb = a[near], b[near]
        pts = (sa[:, None, :] + u * (sb - sa)[:, None, :]).reshape(-1, 3)
        gaps = box.distance(pts).reshape(len(sa), -1).min(axis=1) - radii[near]
        rows = np.nonzero(near)[0]
        bad[rows[gaps < cell.clearance]] = True
    gaps = segment_distances(a[:, _PAIR_I].reshape(-1, 3), b[:, _PAIR_I].reshape(-1, 3),
                             a[:, _PAIR_J].reshape(-1, 3), b[:, _PAIR_J].reshape(-1, 3))
    gaps = gaps.reshape(n, -1) - (_RADII[_PAIR_I] + _RADII[_PAIR_J])
    bad |= np.any(gaps < cell.clearance, axis=1)
    hits = np.flatnonzero(bad)
    return int(hits[0]) if len(hits) else None


def _segments_batch(cell: CellModel, fs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(N,9,3) start and end points of each link's capsule axis (cell.CellModel.segments)."""
    f = cell.base_in_world[None, None] @ fs
    o, z = f[:, :, :3, 3], f[:, :, :3, 2]
    so, eo = cell.arm.shoulder_offset, cell.arm.elbow_offset
    tool = (f[:, 6] @ pose_matrix(cell.tcp))[:, :3, 3]
    along = tool - o[:, 6]
    length = np.linalg.norm(along, axis=1)
    axis = along / np.maximum(length, 1e-9)[:, None]
    body = o[:, 6] + axis * np.maximum(length - cell.finger_length - LINKS[-1][1], 0.0)[:, None]
    s1, s2, e2, e3 = o[:, 1] + so * z[:, 1], o[:, 2] + so * z[:, 1], o[:, 2] + so * z[:, 2], \
        o[:, 2] + eo * z[:, 2]
    e3b = o[:, 3] + eo * z[:, 3]
    starts = np.stack([o[:, 0], o[:, 1], s1, e2, e3, e3b, o[:, 4], o[:, 5], o[:, 6]], axis=1)
    ends = np.stack([o[:, 1], s1, s2, e3, e3b, o[:, 4], o[:, 5], o[:, 6], body], axis=1)
    return starts, ends
