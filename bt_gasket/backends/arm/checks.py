"""A target's joint-space check: IK from the current joints, then limits, singularity, collision.

One check for both backends: the robot's envelope (ur5/envelope.py) runs it on every target
and command, the twin's arm (mujoco/arm.py) before every motion. A refusal raises the
caller's error type (a SafetyLimitError) naming the joint, the value and the setting, with
`failure_code` set to the reason in a word (REACH, JOINT_LIMIT, SINGULARITY, COLLISION), the
FailureCode a skill records on /last_failure.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from bt_gasket.backends.arm import paths
from bt_gasket.backends.arm.cell import CellModel
from bt_gasket.backends.arm.kinematics import (
    ArmModel,
    KinematicsError,
    forward,
    interpolate_pose,
    inverse,
    inverse_all,
    manipulability,
    matrix_pose,
    nearest,
    on_branch,
    pose_matrix,
    rigid_inverse,
)
from bt_gasket.errors import SafetyLimitError

JOINT_NAMES = ("base", "shoulder", "elbow", "wrist 1", "wrist 2", "wrist 3")
LINE_STEP_M = 0.01  # a moveL's line is solved every this far (and at its end)
JOINT_STEP_RAD = 0.05  # paths are checked every this far on their widest joint (and moveL's 1 cm)
MAX_SAMPLES = 4000  # a line is never checked at more samples than this
# the reasons in a word (FailureCode values)
REACH, JOINT_LIMIT, SINGULARITY, COLLISION = "out_of_reach", "joint_limit", "singularity", \
    "collision"
# the refusals of a straight line that a joint move to the same target may not meet (the line
# passes the base axis or a singularity, or folds the arm onto itself on the way)
JOINT_MOVE_CODES = (REACH, SINGULARITY, COLLISION)


def refusal(error: type[SafetyLimitError], message: str, code: str) -> SafetyLimitError:
    """error(message) carrying its reason's code."""
    exc = error(message)
    exc.failure_code = code  # type: ignore[attr-defined]
    return exc


class ArmChecks:
    """The arm's own limits on a target. `tcp` is the flange-to-TCP pose (ur_rtde vector);
    poses are in the robot's base frame; `joint_limits` is six [min, max] ranges (rad), used
    within the arm's own ranges (ArmModel.ranges: the elbow within +-pi)."""

    def __init__(self, arm: ArmModel, tcp: Sequence[float], cell: CellModel,
                 joint_limits: Sequence[tuple[float, float]], min_manipulability: float,
                 error: type[SafetyLimitError] = SafetyLimitError) -> None:
        self.arm = arm
        self.tcp = list(tcp)
        self.cell = cell
        self.configured_limits = [(float(lo), float(hi)) for lo, hi in joint_limits]
        self.joint_limits = [(max(lo, alo), min(hi, ahi)) for (lo, hi), (alo, ahi)
                             in zip(self.configured_limits, arm.ranges, strict=True)]
        self.min_manipulability = min_manipulability
        self.error = error

    def check_joints(self, q: Sequence[float], what: str, cartesian: bool = True) -> None:
        """Joint limits, then (for a Cartesian motion) the singularity, then collision."""
        for i, (a, (lo, hi)) in enumerate(zip(q, self.joint_limits, strict=True)):
            if not lo <= a <= hi:
                own = (lo, hi) != self.configured_limits[i]
                setting = (f"the {self.arm.name}'s own range: its forearm would fold onto its "
                           "upper arm" if own and i == 2 else
                           f"the {self.arm.name}'s own range" if own else "limits.joint_limits")
                raise refusal(self.error, f"{what} needs the {JOINT_NAMES[i]} joint at {a:.3f} "
                              f"rad, past its limit [{lo:.3f}, {hi:.3f}] ({setting})",
                              JOINT_LIMIT)
        w = manipulability(self.arm, q) if cartesian else math.inf
        if w < self.min_manipulability:
            raise refusal(self.error, f"{what} is near a singularity: manipulability {w:.4f} "
                          f"under limits.min_manipulability = {self.min_manipulability:g}",
                          SINGULARITY)
        hit = self.cell.collision(q)
        if hit is not None:
            raise refusal(self.error, f"{what}: {hit}", COLLISION)

    def solve(self, pose: Sequence[float], current: Sequence[float], what: str) -> list[float]:
        """Joints for a base-frame TCP pose, nearest current, checked."""
        try:
            q = inverse(self.arm, list(pose), current, self.tcp)
        except KinematicsError as exc:
            raise refusal(self.error, f"{what} is {exc}", REACH) from None
        self.check_joints(q, what)
        return q

    def solve_any(self, pose: Sequence[float], what: str) -> list[float]:
        """The first of all IK solutions that passes every check (a configuration the arm can
        take, by some path); otherwise the refusal of the first one tried."""
        target = pose_matrix(pose) @ rigid_inverse(pose_matrix(self.tcp))
        sols = inverse_all(self.arm, target)
        if not sols:
            return self.solve(pose, [0.0] * 6, what)  # raises the reach reason
        first: SafetyLimitError | None = None
        for q in sols:
            try:
                self.check_joints(q, what)
                return q
            except SafetyLimitError as exc:
                first = first or exc
        assert first is not None
        raise first

    def line(self, start: Sequence[float], end: Sequence[float], current: Sequence[float],
             what: str) -> list[float]:
        """Solve points along moveL's straight line from start to end; the joints at end."""
        return self.line_joints(start, end, current, what)[-1]

    def line_joints(self, start: Sequence[float], end: Sequence[float],
                    current: Sequence[float], what: str) -> list[list[float]]:
        """The checked joints along moveL's line (current first), sampled every LINE_STEP_M
        and, where the joints turn faster than that, every JOINT_STEP_RAD on the widest joint.

        The samples are checked all at once (paths.py); from the first sample that pass does
        not clear, the line is walked sample by sample, which raises the reason there."""
        a, b = pose_matrix(start), pose_matrix(end)
        n = max(1, math.ceil(float(np.linalg.norm(b[:3, 3] - a[:3, 3])) / LINE_STEP_M))
        flange = rigid_inverse(pose_matrix(self.tcp))
        current = self._at_start(a, current)
        qs, good = self._branch_path(a, b, n, flange, current, math.inf)
        if good == n:  # sample as densely as the widest joint turns
            widest = float(np.max(np.abs(np.diff(np.vstack([current, qs]), axis=0))))
            if widest > JOINT_STEP_RAD:
                n = min(math.ceil(n * widest / JOINT_STEP_RAD), MAX_SAMPLES)
                qs, good = self._branch_path(a, b, n, flange, current, paths.MAX_STEP_RAD)
        unclear = paths.first_unclear(self.cell, qs, self.joint_limits, self.min_manipulability)
        if good == n and unclear is None:
            return [list(current), *qs.tolist()]
        known = good if unclear is None else unclear  # samples 1..known are clear
        return self._walk_line(a, b, n, [list(current), *qs[:known].tolist()], what)

    def _at_start(self, a: np.ndarray, current: Sequence[float]) -> list[float]:
        """current, or where its joints do not put the TCP at the line's start a, the joints
        of a on current's branch: the solution nearest it on the first five joints (wrist 3
        only turns the tool about its axis; the twin's symmetric jaws fold a yaw at 90
        degrees half a turn, which is no change of branch), so the first sample never jumps
        branch. On the robot the actual joints and pose agree and this never applies."""
        there = forward(self.arm, current, self.tcp)
        if (float(np.linalg.norm(there[:3, 3] - a[:3, 3])) < 1e-3
                and float(np.abs(there[:3, :3] - a[:3, :3]).max()) < 1e-2):
            return list(current)
        target = a @ rigid_inverse(pose_matrix(self.tcp))
        ranked = on_branch(inverse_all(self.arm, target, q6_free=float(current[5])), current,
                           self.joint_limits)
        return ranked[0] if ranked else list(current)  # none: the walk words the reason

    def _branch_path(self, a: np.ndarray, b: np.ndarray, n: int, flange: np.ndarray,
                     current: Sequence[float], max_step: float) -> tuple[np.ndarray, int]:
        targets = paths.line_targets(a, b, n) @ flange
        sols = paths.inverse_branches(self.arm, targets, float(current[5]))
        return paths.follow_branch(sols, current, max_step, self.joint_limits)

    def _walk_line(self, a: np.ndarray, b: np.ndarray, n: int, done: list[list[float]],
                   what: str) -> list[list[float]]:
        """The per-sample check of the n samples after those in `done` (current first, then
        the samples already checked): each solved nearest the last within the joints' ranges,
        then checked. A joint turning more than paths.MAX_STEP_RAD between two samples (at
        most 1 cm apart) is a change of branch, which moveL cannot make: refused, as past the
        limit when the joint's own continuation leaves its range, else as a branch change."""
        out = [list(q) for q in done]
        for k in range(len(out), n + 1):
            at = what if k == n else f"{what} (on the way, {k}/{n} of the line)"
            pose = matrix_pose(interpolate_pose(a, b, k / n))
            try:
                q = inverse(self.arm, list(pose), out[-1], self.tcp)
            except KinematicsError as exc:
                raise refusal(self.error, f"{at} is {exc}", REACH) from None
            step = [abs(x - y) for x, y in zip(q, out[-1], strict=True)]
            if max(step) > paths.MAX_STEP_RAD:  # before the checks: the jump is the reason
                self._branch_change(pose, out[-1], q, step, at)
            self.check_joints(q, at)
            out.append(q)
        return out

    def _branch_change(self, pose: Sequence[float], prev: Sequence[float], q: Sequence[float],
                       step: Sequence[float], what: str) -> None:
        """Raise why the line's joints jump from prev to q (see _walk_line)."""
        target = pose_matrix(pose) @ rigid_inverse(pose_matrix(self.tcp))
        free = nearest(inverse_all(self.arm, target, q6_free=float(prev[5])), prev)
        if free is not None and max(abs(x - y) for x, y in zip(free, prev, strict=True)) \
                <= paths.MAX_STEP_RAD:
            self.check_joints(free, what)  # its own continuation: past a limit
        i = int(np.argmax(step))
        raise refusal(self.error, f"{what} would switch the arm's branch: the "
                      f"{JOINT_NAMES[i]} joint jumps from {prev[i]:.3f} to {q[i]:.3f} rad "
                      f"between two samples (at most {paths.MAX_STEP_RAD:g} rad; a moveL "
                      "cannot change branch)", SINGULARITY)

    def joint_line(self, q0: Sequence[float], q1: Sequence[float], what: str) -> None:
        """moveJ interpolates joints: check points along the way for limits and collision
        (reach is not in question, and a singularity only troubles Cartesian motion)."""
        spread = max(abs(a - b) for a, b in zip(q0, q1, strict=True))
        n = max(1, math.ceil(spread / JOINT_STEP_RAD))
        u = np.arange(1, n + 1)[:, None] / n
        qs = np.asarray(q0, dtype=float) + u * (np.asarray(q1, dtype=float) - np.asarray(q0))
        first = paths.first_unclear(self.cell, qs, self.joint_limits, None)
        if first is None:
            return
        for k in range(first + 1, n + 1):  # the first unclear sample raises its reason
            q = [a + (b - a) * k / n for a, b in zip(q0, q1, strict=True)]
            self.check_joints(q, what if k == n else f"{what} (on the way)", cartesian=False)

    def joint_move(self, end: Sequence[float], current: Sequence[float], what: str,
                   line_refusal: SafetyLimitError) -> list[float]:
        """The joints of a moveJ to the base-frame pose end that replaces a refused moveL.

        The IK solutions within the joint ranges are tried nearest current first (on the
        first five joints: wrist 3 only turns the symmetric jaws), so the arm keeps its branch
        where it can: the first whose joints pass the check there and whose joint line passes
        Home's check (limits, collision with itself, the table and the cell's boxes). None:
        refused, naming the line's reason and the nearest solution's, with the latter's code."""
        target = pose_matrix(end) @ rigid_inverse(pose_matrix(self.tcp))
        ranked = on_branch(inverse_all(self.arm, target, q6_free=float(current[5])), current,
                           self.joint_limits)
        first: SafetyLimitError | None = None
        try:
            if not ranked:
                self.solve(end, current, what)  # raises the reach or limit reason
            for q in ranked:
                try:
                    self.check_joints(q, what)
                    self.joint_line(current, q, what)
                    return q
                except SafetyLimitError as exc:
                    first = first or exc
            assert first is not None
            raise first
        except SafetyLimitError as exc:
            raise refusal(self.error, f"{line_refusal}; as a joint move: {exc}",
                          getattr(exc, "failure_code", COLLISION)) from None

    def tcp_pose(self, q: Sequence[float]) -> list[float]:
        return matrix_pose(forward(self.arm, q, self.tcp))
