"""UR5 / UR5e kinematics: DH forward kinematics, the analytic 8-solution IK, limits, manipulability.

The DH parameters are Universal Robots' published table ("DH parameters for calculations of
kinematics and dynamics", universal-robots.com, article 45 of the support site), in the
standard (distal) convention: A_i = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i). The base frame
is the controller's base frame, the one ur_rtde's poses are in (at zero joints the flange
lies at (-0.817, -0.191, -0.005) m on a UR5). The inverse is the standard closed form for
arms with three parallel middle axes (K. P. Hawkins, "Analytic Inverse Kinematics for the
Universal Robots UR-5/UR-10 Arms", Georgia Tech, 2013), written from its equations.
Joint speeds are the data sheets' (UR5 CB3 and UR5e technical specifications: 180 deg/s on
every joint); every joint turns +-360 degrees but the elbow, which turns +-180 degrees: past
that its forearm would fold onto its upper arm (Universal Robots' ur_description limits the
elbow joint to +-pi for this reason). An elbow angle is so never shifted by a whole turn, and
a branch of the IK is only unwrapped within each joint's range (`shift_within`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np

TWO_PI = 2 * math.pi
# Yoshikawa's manipulability sqrt(det(J J^T)) of the 6x6 geometric Jacobian (m^3, with the
# angular rows in rad). Over the default table at channel height it stays above 0.01;
# it falls below 0.002 within about 2 cm of the wrist (theta5 = 0), elbow (theta3 = 0) or
# shoulder (wrist centre on the base axis) singularities, where the joint speeds for a
# small tool motion grow without bound.
MANIPULABILITY_MIN = 0.002


@dataclass(frozen=True)
class ArmModel:
    """One UR arm: DH lengths (m), link masses (kg), joint limits (rad) and speeds (rad/s)."""

    name: str
    d: tuple[float, float, float, float, float, float]
    a: tuple[float, float, float, float, float, float]
    alpha: tuple[float, float, float, float, float, float]
    masses: tuple[float, float, float, float, float, float]
    reach: float  # the data sheet's reach, m
    # the upper arm's and the forearm's sideways offsets along the joint axes, m (the links'
    # geometry, not in the DH table: Universal Robots' ur_description kinematics files)
    shoulder_offset: float = 0.13585
    elbow_offset: float = 0.01615
    joint_limit: float = TWO_PI
    elbow_limit: float = math.pi  # the elbow's own range is +-this (see the module docstring)
    max_joint_speed: tuple[float, ...] = (math.pi,) * 6

    @property
    def ranges(self) -> tuple[tuple[float, float], ...]:
        """Each joint's own [min, max] range (rad), base to wrist 3."""
        full = (-self.joint_limit, self.joint_limit)
        return (full, full, (-self.elbow_limit, self.elbow_limit), full, full, full)

    def dh(self, i: int, theta: float) -> np.ndarray:
        if math.isfinite(theta):
            ct, st = math.cos(theta), math.sin(theta)
        else:  # a non-finite joint (a config built without validation) gives NaN, not a raise
            ct = st = math.nan
        ca, sa = math.cos(self.alpha[i]), math.sin(self.alpha[i])
        return np.array([[ct, -st * ca, st * sa, self.a[i] * ct],
                         [st, ct * ca, -ct * sa, self.a[i] * st],
                         [0.0, sa, ca, self.d[i]],
                         [0.0, 0.0, 0.0, 1.0]])


_ALPHA = (math.pi / 2, 0.0, 0.0, math.pi / 2, -math.pi / 2, 0.0)
# Universal Robots' DH table (see the module docstring); masses from the same table.
UR5 = ArmModel("ur5", d=(0.089159, 0.0, 0.0, 0.10915, 0.09465, 0.0823),
               a=(0.0, -0.425, -0.39225, 0.0, 0.0, 0.0), alpha=_ALPHA,
               masses=(3.7, 8.393, 2.275, 1.219, 1.219, 0.1879), reach=0.85)
UR5E = ArmModel("ur5e", d=(0.1625, 0.0, 0.0, 0.1333, 0.0997, 0.0996),
                a=(0.0, -0.425, -0.3922, 0.0, 0.0, 0.0), alpha=_ALPHA,
                masses=(3.761, 8.058, 2.846, 1.37, 1.3, 0.365), reach=0.85,
                shoulder_offset=0.138, elbow_offset=0.007)
ARMS = {"ur5": UR5, "ur5e": UR5E}


class KinematicsError(ValueError):
    """A pose the arm cannot take: out of reach, past a limit, at a singularity."""


def pose_matrix(vec: Sequence[float] | np.ndarray) -> np.ndarray:
    """A ur_rtde pose [x, y, z, rx, ry, rz] (rotation vector) as a 4x4 transform."""
    t = np.eye(4)
    t[:3, :3] = cv2.Rodrigues(np.asarray(vec[3:6], dtype=float).reshape(3, 1))[0]
    t[:3, 3] = vec[:3]
    return t


def matrix_pose(t: np.ndarray) -> list[float]:
    rv = cv2.Rodrigues(np.ascontiguousarray(t[:3, :3]))[0].ravel()
    return [float(t[0, 3]), float(t[1, 3]), float(t[2, 3]), *map(float, rv)]


def interpolate_pose(a: np.ndarray, b: np.ndarray, u: float) -> np.ndarray:
    """The pose u of the way from a to b: position linear, rotation along the shortest arc
    (how moveL interpolates)."""
    out = np.eye(4)
    out[:3, 3] = (1 - u) * a[:3, 3] + u * b[:3, 3]
    rel = cv2.Rodrigues(np.ascontiguousarray(a[:3, :3].T @ b[:3, :3]))[0]
    out[:3, :3] = a[:3, :3] @ cv2.Rodrigues(rel * u)[0]
    return out


def frames(arm: ArmModel, q: Sequence[float] | np.ndarray) -> list[np.ndarray]:
    """The seven frames T_0^0 .. T_0^6 of the DH chain at joints q."""
    out = [np.eye(4)]
    for i in range(6):
        out.append(out[-1] @ arm.dh(i, float(q[i])))
    return out


def forward(arm: ArmModel, q: Sequence[float] | np.ndarray,
            tcp: Sequence[float] | np.ndarray | None = None) -> np.ndarray:
    """The flange (or, with tcp, the TCP) transform in the base frame."""
    t = frames(arm, q)[-1]
    return t @ pose_matrix(tcp) if tcp is not None else t


def rigid_inverse(t: np.ndarray) -> np.ndarray:
    out = np.eye(4)
    out[:3, :3] = t[:3, :3].T
    out[:3, 3] = -t[:3, :3].T @ t[:3, 3]
    return out


def _wrap(a: float) -> float:
    return (a + math.pi) % TWO_PI - math.pi


def inverse_all(arm: ArmModel, target: np.ndarray, q6_free: float = 0.0) -> list[list[float]]:
    """Every joint solution (up to 8, angles in [-pi, pi)) putting the flange at target.

    q6_free is used for theta6 at a wrist singularity (sin theta5 = 0), where any theta6 does.
    """
    d4, d6 = arm.d[3], arm.d[5]
    a2, a3 = arm.a[1], arm.a[2]
    r, p = target[:3, :3], target[:3, 3]
    p05 = p - d6 * r[:, 2]  # the wrist centre (frame 5's origin)
    rho = math.hypot(p05[0], p05[1])
    if rho < abs(d4) or rho < 1e-12:
        return []  # the wrist centre is within d4 of the base axis: no shoulder angle
    out: list[list[float]] = []
    phi = math.atan2(p05[1], p05[0])
    psi = math.acos(d4 / rho)
    for s1 in (1, -1):
        t1 = phi + s1 * psi + math.pi / 2
        c1, n1 = math.cos(t1), math.sin(t1)
        c5 = (p[0] * n1 - p[1] * c1 - d4) / d6
        if abs(c5) > 1 + 1e-9:
            continue
        for s5 in (1, -1):
            t5 = s5 * math.acos(max(-1.0, min(1.0, c5)))
            n5 = math.sin(t5)
            if abs(n5) < 1e-9:
                t6 = q6_free
            else:
                # frame 0's x and y axes seen from frame 6 are the rows of r
                xx, xy = r[0, 0], r[0, 1]
                yx, yy = r[1, 0], r[1, 1]
                t6 = math.atan2((-xy * n1 + yy * c1) / n5, (xx * n1 - yx * c1) / n5)
            t01 = arm.dh(0, t1)
            t45 = arm.dh(4, t5) @ arm.dh(5, t6)
            t14 = rigid_inverse(t01) @ target @ rigid_inverse(t45)
            # t14 = A2 A3 A4: the planar 2-link problem in frame 1's x-y plane
            px, py = t14[0, 3], t14[1, 3]
            dist2 = px * px + py * py
            c3 = (dist2 - a2 * a2 - a3 * a3) / (2 * a2 * a3)
            if abs(c3) > 1 + 1e-9:
                continue
            for s3 in (1, -1):
                t3 = s3 * math.acos(max(-1.0, min(1.0, c3)))
                t2 = math.atan2(py, px) - math.atan2(a3 * math.sin(t3), a2 + a3 * math.cos(t3))
                t34 = rigid_inverse(arm.dh(1, t2) @ arm.dh(2, t3)) @ t14
                t4 = math.atan2(t34[1, 0], t34[0, 0])
                out.append([_wrap(t) for t in (t1, t2, t3, t4, t5, t6)])
    return out


def shift_within(sol: Sequence[float], current: Sequence[float],
                 ranges: Sequence[tuple[float, float]] | None = None) -> list[float] | None:
    """sol with each joint shifted by whole turns to the angle nearest current's that lies
    within that joint's range (the way a motion from current turns); None when a joint has no
    such angle. Without ranges every joint is shifted to its nearest angle."""
    out: list[float] = []
    for i, (a, c) in enumerate(zip(sol, current, strict=True)):
        q = a + round((c - a) / TWO_PI) * TWO_PI
        if ranges is not None:
            lo, hi = ranges[i]
            if q > hi:
                q -= TWO_PI
            elif q < lo:
                q += TWO_PI
            if not lo <= q <= hi:
                return None
        out.append(q)
    return out


def nearest(solutions: Sequence[Sequence[float]], current: Sequence[float],
            ranges: Sequence[tuple[float, float]] | None = None) -> list[float] | None:
    """The solution nearest current, each joint shifted by whole turns (shift_within, within
    `ranges` when given); None when none fits. The caller checks the configured limits."""
    best: list[float] | None = None
    best_cost = math.inf
    for sol in solutions:
        q = shift_within(sol, current, ranges)
        if q is None:
            continue
        cost = max(abs(x - c) for x, c in zip(q, current, strict=True))
        if cost < best_cost:
            best, best_cost = q, cost
    return best


def on_branch(solutions: Sequence[Sequence[float]], current: Sequence[float],
              ranges: Sequence[tuple[float, float]]) -> list[list[float]]:
    """The solutions shifted within ranges (shift_within), nearest current first on the first
    five joints: wrist 3 only turns the tool about its axis (the twin's symmetric jaws fold a
    yaw at 90 degrees by half a turn), which is no change of branch. Ties keep their order."""
    ranked: list[tuple[float, list[float]]] = []
    for sol in solutions:
        q = shift_within(sol, current, ranges)
        if q is not None:
            ranked.append((max(abs(x - c) for x, c in zip(q[:5], current[:5], strict=True)), q))
    ranked.sort(key=lambda item: item[0])
    return [q for _, q in ranked]


def inverse(arm: ArmModel, pose: Sequence[float], current: Sequence[float],
            tcp: Sequence[float] | None = None) -> list[float]:
    """Joints putting the TCP at a ur_rtde base-frame pose, nearest current; or KinematicsError."""
    target = pose_matrix(pose)
    if tcp is not None:
        target = target @ rigid_inverse(pose_matrix(tcp))
    sols = inverse_all(arm, target, q6_free=float(current[5]))
    if not sols:
        wrist = target[:3, 3] - arm.d[5] * target[:3, 2]
        rho, dist = math.hypot(wrist[0], wrist[1]), float(np.linalg.norm(pose[:3]))
        if rho < abs(arm.d[3]):
            raise KinematicsError(f"out of reach: the wrist centre lies {rho:.3f} m from the "
                                  f"base axis, nearer than the {arm.name}'s {arm.d[3]:.3f} m "
                                  "shoulder offset")
        raise KinematicsError(f"out of reach: the TCP lies {dist:.3f} m from the base and no "
                              f"{arm.name} joint solution puts the tool there")
    q = nearest(sols, current, arm.ranges)
    if q is None:  # only where the elbow would have to pass +-pi
        raise KinematicsError(f"out of the {arm.name}'s joint ranges: every joint solution "
                              "needs the elbow past +-pi")
    return q


def jacobian(arm: ArmModel, q: Sequence[float], tcp: Sequence[float] | None = None) -> np.ndarray:
    """The 6x6 geometric Jacobian (linear rows first) of the TCP in the base frame."""
    fs = frames(arm, q)
    end = fs[-1] @ pose_matrix(tcp) if tcp is not None else fs[-1]
    pe = end[:3, 3]
    jac = np.zeros((6, 6))
    for i in range(6):
        z, o = fs[i][:3, 2], fs[i][:3, 3]
        jac[:3, i] = np.cross(z, pe - o)
        jac[3:, i] = z
    return jac


def manipulability(arm: ArmModel, q: Sequence[float]) -> float:
    """Yoshikawa's measure sqrt(det(J J^T)) at the flange (0 at a singularity)."""
    return abs(float(np.linalg.det(jacobian(arm, q))))  # = sqrt(det(J J^T)) for square J


def joint_motion_time(arm: ArmModel, q0: Sequence[float] | np.ndarray,
                      q1: Sequence[float] | np.ndarray,
                      speed: float, acceleration: float) -> float:
    """moveJ's time: the slowest joint, trapezoidal at min(speed, its limit) and acceleration."""
    worst = 0.0
    for a, b, vmax in zip(q0, q1, arm.max_joint_speed, strict=True):
        dist = abs(b - a)
        v = min(speed, vmax)
        if dist <= v * v / acceleration:  # never reaches v: a triangle
            t = 2 * math.sqrt(dist / acceleration)
        else:
            t = dist / v + v / acceleration
        worst = max(worst, t)
    return worst


def cartesian_joint_speeds(arm: ArmModel, q: Sequence[float], twist: Sequence[float]) -> np.ndarray:
    """The joint speeds (rad/s) a flange twist [v, w] needs at q (least squares)."""
    return np.linalg.lstsq(jacobian(arm, q), np.asarray(twist, dtype=float), rcond=None)[0]


def home_joint_speed(speed: float, dist: float, dq: float, cap: float) -> float:
    """The moveJ joint speed (rad/s) of a Home at `speed` m/s of tool speed: the widest joint
    turns dq in the time the tool would take along the dist m straight line at that speed, so
    a Home takes the same robot time on both backends (capped at `cap`, the configured joint
    speed limit; a Home that only turns the joints takes the cap)."""
    if dist <= 1e-6 or dq <= 1e-9:
        return cap
    return min(cap, dq * speed / dist)
