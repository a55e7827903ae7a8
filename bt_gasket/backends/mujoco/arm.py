"""The UR arm in the twin: its links drawn in the scene, set from IK of the hand, and its checks.

The hand stays the driven body (welded to its mocap target, as without the arm), so the
physics is unchanged: the arm is a kinematic puppet. Each link is a capsule of the cell's
collision model (backends/arm/cell.py, from the same DH table), drawn as a mocap body with
no contacts; before each render (and in the live view every FOLLOW_PERIOD) the joints are
solved from the hand's pose by the analytic IK, taking the solution nearest the joints the
last motion's check solved for the point of its path nearest the hand (the branch the arm is
on). Before a motion starts, `plan` solves its path for joints with the robot's own check
(backends/arm/checks.py: reach, joint limits, singularity, collision with the table, base
mount, channel and camera mount, self-collision; Home as the robot's moveJ to the home
joints, and a joint_ok MoveTo whose straight line it refuses as a moveJ too) and refuses
it with the reason and its FailureCode, so nothing moves; a MoveTo or Home it passes is
slowed to the time the UR would take (joint speeds and accelerations), so robot time in the
twin is the robot's.
The mount and the cell are robot.yaml's defaults (arm/cell.py, DEFAULT_*).
"""

from __future__ import annotations

import contextlib
import dataclasses
import itertools
import math
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from bt_gasket.backends.arm.cell import (
    DEFAULT_HOME_JOINTS,
    DEFAULT_JOINT_ACCELERATION,
    DEFAULT_MAX_JOINT_SPEED,
    DEFAULT_MOVE_ACCELERATION,
    DEFAULT_TCP,
    DEFAULT_WORLD_IN_BASE,
    LINKS,
    Box,
    CellModel,
    base_in_world,
    default_boxes,
)
from bt_gasket.backends.arm.checks import JOINT_MOVE_CODES, ArmChecks
from bt_gasket.backends.arm.kinematics import (
    ARMS,
    KinematicsError,
    frames,
    home_joint_speed,
    inverse,
    inverse_all,
    joint_motion_time,
    matrix_pose,
    on_branch,
    pose_matrix,
    rigid_inverse,
)
from bt_gasket.backends.base import Home, Motion, MoveTo, Pose, PressUntil, Servo, Slide
from bt_gasket.backends.mujoco.motions import cruise_speed
from bt_gasket.errors import SafetyLimitError
from bt_gasket.geometry.channels import ChannelDef, Pose2D
from bt_gasket.geometry.frames import wrap_angle
from bt_gasket.geometry.workspace import MOUNT_RADIUS

if TYPE_CHECKING:
    import mujoco

    from bt_gasket.backends.mujoco.physics import TwinPhysics

ARM_CHOICES = ("none", "ur5", "ur5e")
LINK_RGBA = "0.78 0.80 0.82 1"  # the UR's light grey tubes
JOINT_RGBA = "0.20 0.42 0.70 1"  # and its blue joint caps
FLANGE = "arm_flange"
FOLLOW_PERIOD = 0.1  # s of simulated time between two IK solves of the hand (renders: always)
LIFT_Z = 0.08  # the twin's and the robot's Home lift height (motions.py, ur5/motions.py)


def tool_matrix(x: float, y: float, z: float, yaw: float) -> np.ndarray:
    """The world transform of a TCP pointing down at yaw: Rz(yaw) Rx(pi)."""
    c, s = math.cos(yaw), math.sin(yaw)
    t = np.eye(4)
    t[:3, :3] = np.array([[c, s, 0.0], [s, -c, 0.0], [0.0, 0.0, -1.0]])
    t[:3, 3] = (x, y, z)
    return t


def fold_yaw(yaw: float) -> float:
    """yaw + k pi in [-pi/2, pi/2) (ur5/frames.py's CellFrames.fold_yaw with neutral 0)."""
    return (wrap_angle(yaw + math.pi / 2) % math.pi) - math.pi / 2


def channel_box(channel: ChannelDef, pose: Pose2D) -> Box:
    """The channel body as a box: its centreline's extent plus the body width, rim high."""
    v = np.asarray(channel.vertices, dtype=float)
    lo = v.min(axis=0) - channel.body_width / 2
    hi = v.max(axis=0) + channel.body_width / 2
    cx, cy = (lo + hi) / 2
    c, s = math.cos(pose.yaw), math.sin(pose.yaw)
    centre = (pose.x + c * cx - s * cy, pose.y + s * cx + c * cy, channel.height / 2)
    return Box("channel", centre, (float(hi[0] - lo[0]), float(hi[1] - lo[1]), channel.height),
               pose.yaw)


def _quat_z_to(direction: np.ndarray) -> np.ndarray:
    """The unit quaternion (w, x, y, z) turning +z onto direction."""
    d = direction / max(float(np.linalg.norm(direction)), 1e-12)
    w = 1.0 + float(d[2])
    if w < 1e-9:  # pointing straight down: half a turn about x
        return np.array([0.0, 1.0, 0.0, 0.0])
    q = np.array([w, -float(d[1]), float(d[0]), 0.0])
    return q / float(np.linalg.norm(q))


def _mat_quat(r: np.ndarray) -> np.ndarray:
    """The unit quaternion (w, x, y, z) of a rotation matrix (Shepperd's method)."""
    tr = float(np.trace(r))
    if tr > 0:
        s = math.sqrt(tr + 1.0) * 2
        q = [0.25 * s, (r[2, 1] - r[1, 2]) / s, (r[0, 2] - r[2, 0]) / s, (r[1, 0] - r[0, 1]) / s]
    elif r[0, 0] > r[1, 1] and r[0, 0] > r[2, 2]:
        s = math.sqrt(1.0 + r[0, 0] - r[1, 1] - r[2, 2]) * 2
        q = [(r[2, 1] - r[1, 2]) / s, 0.25 * s, (r[0, 1] + r[1, 0]) / s, (r[0, 2] + r[2, 0]) / s]
    elif r[1, 1] > r[2, 2]:
        s = math.sqrt(1.0 + r[1, 1] - r[0, 0] - r[2, 2]) * 2
        q = [(r[0, 2] - r[2, 0]) / s, (r[0, 1] + r[1, 0]) / s, 0.25 * s, (r[1, 2] + r[2, 1]) / s]
    else:
        s = math.sqrt(1.0 + r[2, 2] - r[0, 0] - r[1, 1]) * 2
        q = [(r[1, 0] - r[0, 1]) / s, (r[0, 2] + r[2, 0]) / s, (r[1, 2] + r[2, 1]) / s, 0.25 * s]
    out = np.array(q)
    return out / float(np.linalg.norm(out))


class TwinArm:
    """One UR arm on the default mount, following the twin's hand (see the module docstring)."""

    def __init__(self, name: str, channel: ChannelDef, channel_pose: Pose2D,
                 home: Pose) -> None:
        if name not in ARMS:
            raise ValueError(f"unknown arm {name!r}; expected one of {', '.join(ARM_CHOICES)}")
        self.model = ARMS[name]
        self.tcp = list(DEFAULT_TCP)
        self.base = base_in_world(*DEFAULT_WORLD_IN_BASE)  # the base frame in the world
        self.world_to_base = np.linalg.inv(self.base)
        boxes = (*default_boxes(), channel_box(channel, channel_pose))
        self.cell = CellModel(self.model, self.base, tuple(self.tcp), boxes)
        self.checks = ArmChecks(self.model, self.tcp, self.cell, [(-2 * math.pi, 2 * math.pi)] * 6,
                                0.002)
        self.q = self.solve(home, list(DEFAULT_HOME_JOINTS))
        self.home_q = list(self.q)
        self.refusals = 0
        segs = self.cell.segments(self.q)
        self.half_lengths = [max(float(np.linalg.norm(b - a)) / 2, 1e-4) for a, b in segs]
        self._mocap: np.ndarray | None = None
        self._flange: int | None = None
        self._solved_at = -math.inf
        self._solved_pose: tuple[float, float, float, float] | None = None
        # the last accepted motion's checked path: world TCP points (n,3) and their joints
        self._path: tuple[np.ndarray, np.ndarray] | None = None
        self._pieces: list[tuple[np.ndarray, np.ndarray]] = []

    # --- the scene ---------------------------------------------------------------------------

    def mjcf(self) -> str:
        """The arm's bodies for the worldbody: the mount, one mocap capsule per link, the flange.

        The mount and the base housing (the link below joint 1, which turns about its own
        axis, so it never moves) are solid: a rope dragged against the robot stops at its
        side, as on a real table, instead of sliding under it out of the camera's sight.
        The moving links stay visual (kinematic puppets posed only for renders)."""
        bx, by, bz = self.base[:3, 3]
        base_r = LINKS[0][1]
        housing = float(self.model.d[0]) / 2  # half the base housing's height: mount to joint 2
        parts = [f'<geom name="arm_mount" type="cylinder" '
                 f'pos="{bx:.4f} {by:.4f} {bz / 2:.4f}" size="{MOUNT_RADIUS} '
                 f'{max(bz / 2, 1e-3):.4f}" rgba="{JOINT_RGBA}"/>',
                 f'<geom name="arm_base_housing" type="cylinder" group="3" rgba="0 0 0 0" '
                 f'pos="{bx:.4f} {by:.4f} {bz + housing:.4f}" size="{base_r:.4f} '
                 f'{housing:.4f}"/>']
        for i, ((name, radius), half) in enumerate(zip(LINKS, self.half_lengths, strict=True)):
            rgba = JOINT_RGBA if name in ("shoulder", "elbow", "wrist 1", "wrist 2") else LINK_RGBA
            geom = "arm_" + name.replace(" ", "_")
            parts.append(f'<body name="arm_link{i}" mocap="true"><geom name="{geom}" '
                         f'class="visual" type="capsule" size="{radius:.4f} {half:.4f}" '
                         f'rgba="{rgba}"/></body>')
        parts.append(f'<body name="{FLANGE}" mocap="true">'
                     f'<site name="{FLANGE}" size="0.004"/></body>')
        return "\n    ".join(parts)

    def bind(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        """Find the arm's mocap bodies in the compiled model and pose them."""
        import mujoco as mj

        def mocap(name: str) -> int:
            return int(model.body_mocapid[mj.mj_name2id(model, mj.mjtObj.mjOBJ_BODY, name)])

        self._mocap = np.array([mocap(f"arm_link{i}") for i in range(len(LINKS))])
        self._flange = mocap(FLANGE)
        self.pose_bodies(data)

    def pose_bodies(self, data: mujoco.MjData) -> None:
        """Write the link capsules and the flange for the current joints."""
        if self._mocap is None or self._flange is None:
            return
        for k, (a, b) in zip(self._mocap, self.cell.segments(self.q), strict=True):
            data.mocap_pos[k] = (a + b) / 2
            data.mocap_quat[k] = _quat_z_to(b - a)
        flange = self.base @ frames(self.model, self.q)[-1]
        data.mocap_pos[self._flange] = flange[:3, 3]
        data.mocap_quat[self._flange] = _mat_quat(flange[:3, :3])

    def follow(self, physics: TwinPhysics, render: bool = False) -> None:
        """Joints from the hand's pose, on the branch nearest the last; the bodies posed.

        The arm only shows in renders (and the live view, whose backend calls this every
        control period: then it is solved every FOLLOW_PERIOD of simulated time), and a
        render solves it at once, never for a hand that has not moved. The branch comes from
        the joints the motion's check solved for the point of its path nearest the hand, so
        no solve between renders is needed to stay on it."""
        now = physics.time
        if not render and now - self._solved_at < FOLLOW_PERIOD:
            return
        self._solved_at = now
        p = physics.tool.position(physics.data)
        pose = (float(p[0]), float(p[1]), float(p[2]), physics.tool.yaw(physics.data))
        if pose == self._solved_pose:
            return
        self._solved_pose = pose
        # a pose the arm cannot take (refused motions never lead there) keeps the last joints
        with contextlib.suppress(KinematicsError):
            self.q = self.solve(Pose(*pose), self._reference(p))
        self.pose_bodies(physics.data)

    def _reference(self, tcp: np.ndarray) -> list[float]:
        """The joints to pick the branch by: those of the checked path's sample nearest the
        hand (the hand moves along the path the check solved), else the last joints."""
        if self._path is None:
            return self.q
        points, qs = self._path
        k = int(np.argmin(np.linalg.norm(points - np.asarray(tcp)[None, :3], axis=1)))
        return list(qs[k])

    # --- kinematics in the world frame -------------------------------------------------------

    def base_pose(self, pose: Pose) -> list[float]:
        """A world TCP pose as the ur_rtde base-frame vector the checks take, its yaw folded
        as the robot folds it (the jaws are symmetric: yaw + k pi within 90 degrees of the
        neutral 0), so wrist 3 stays near home's angle however far the hand's yaw winds."""
        yaw = fold_yaw(pose.yaw)
        return matrix_pose(self.world_to_base @ tool_matrix(pose.x, pose.y, pose.z, yaw))

    def solve(self, pose: Pose, current: Sequence[float]) -> list[float]:
        """Joints for a world TCP pose on the branch of `current`. The branch is chosen on the
        first five joints: the fold turns wrist 3 by half a turn whenever the hand's yaw
        crosses 90 degrees, which must not count as a change of branch."""
        target = pose_matrix(self.base_pose(pose)) @ rigid_inverse(pose_matrix(self.tcp))
        sols = inverse_all(self.model, target, q6_free=float(current[5]))
        if not sols:  # the reach reason, worded as the robot's
            return inverse(self.model, self.base_pose(pose), current, self.tcp)
        ranked = on_branch(sols, current, self.checks.joint_limits)
        if not ranked:  # only where the elbow would pass +-pi: the robot's reason
            return inverse(self.model, self.base_pose(pose), current, self.tcp)
        return ranked[0]

    def flange_world(self, q: Sequence[float] | None = None) -> np.ndarray:
        return self.base @ frames(self.model, self.q if q is None else q)[-1]

    # --- checking and timing a motion --------------------------------------------------------

    def plan(self, motion: Motion, physics: TwinPhysics) -> Motion:
        """The motion as the twin should run it; SafetyLimitError (with a FailureCode) when the
        arm cannot take its path. A MoveTo or Home comes back slowed to the UR's time."""
        self._pieces = []
        try:
            planned = self._plan(motion, physics)
        except SafetyLimitError:
            self.refusals += 1
            raise
        if self._pieces:  # the path the hand now takes, for the branch of later solves
            self._path = (np.vstack([p for p, _ in self._pieces]),
                          np.vstack([q for _, q in self._pieces]))
        return planned

    def _plan(self, motion: Motion, physics: TwinPhysics) -> Motion:
        self.follow(physics, render=True)  # the joints the path starts from, solved now
        pos, yaw = physics.tool.commanded(physics.data)
        here = Pose(float(pos[0]), float(pos[1]), float(pos[2]), yaw)
        if isinstance(motion, MoveTo):
            dist = math.dist(here.position, motion.pose.position)
            try:
                qs = self._line(here, motion.pose, "MoveTo target")
            except SafetyLimitError as exc:
                if not motion.joint_ok or getattr(exc, "failure_code", None) \
                        not in JOINT_MOVE_CODES:
                    raise
                return _at_speed(motion, [dist], self._joint_move(motion, dist, exc))
            duration = self._line_time(qs, dist, motion.speed)
            return _at_speed(motion, [dist], duration)
        if isinstance(motion, Home):
            home = physics.home_pose
            start, lift_time, lift_dist = here, 0.0, 0.0
            if here.z < LIFT_Z:
                start = Pose(here.x, here.y, LIFT_Z, here.yaw)
                qs = self._line(here, start, "Home lift")
                lift_dist = LIFT_Z - here.z
                lift_time = self._line_time(qs, lift_dist, motion.speed)
                q0 = qs[-1]
            else:
                q0 = list(self.q)
            # then the robot's moveJ to the home joints, checked along its joint line as the
            # robot's envelope checks it (a straight line there may pass the base axis,
            # which moveJ never meets); the twin's hand goes straight, at lift height or above
            q1 = list(self.home_q)
            self.checks.joint_line(q0, q1, "Home (home joints)")
            self._joint_piece(q0, q1)
            dist = math.dist(start.position, home.position)
            dq = max(abs(a - b) for a, b in zip(q0, q1, strict=True))
            joint_speed = home_joint_speed(motion.speed, dist, dq, DEFAULT_MAX_JOINT_SPEED)
            duration = lift_time + joint_motion_time(self.model, q0, q1, joint_speed,
                                                     DEFAULT_JOINT_ACCELERATION)
            return _at_speed(motion, [lift_dist, dist], duration)
        if isinstance(motion, PressUntil):
            low = Pose(here.x, here.y, max(here.z - motion.max_travel, 0.0), here.yaw)
            self._line(here, low, "PressUntil lowest point")
        elif isinstance(motion, Slide):
            q = list(self.q)
            at = here
            for i, (x, y) in enumerate(motion.path):
                nxt = Pose(float(x), float(y), here.z, at.yaw)
                q = self._line(at, nxt, f"Slide path point {i}", q)[-1]
                at = nxt
        elif isinstance(motion, Servo):  # the hand heads for each target in turn, straight
            q = list(self.q)
            at = here
            for i, target in enumerate(motion.poses):
                q = self._line(at, target, f"Servo target {i}", q)[-1]
                at = target
        return motion

    def _line(self, a: Pose, b: Pose, what: str, q: Sequence[float] | None = None
              ) -> list[list[float]]:
        """The checked joints along the line from a to b from q (default the arm's). The
        hand's actual yaw (which the arm follows) and the commanded one of a can fold half
        a turn apart at 90 degrees of yaw: the check then starts from the joints of a on
        q's branch (checks.ArmChecks._at_start)."""
        current = list(self.q if q is None else q)
        qs = self.checks.line_joints(self.base_pose(a), self.base_pose(b), current, what)
        u = np.linspace(0.0, 1.0, len(qs))[:, None]
        points = (1 - u) * np.asarray(a.position) + u * np.asarray(b.position)
        self._pieces.append((points, np.asarray(qs)))
        return qs

    def _joint_move(self, motion: MoveTo, dist: float, refused: SafetyLimitError) -> float:
        """A joint_ok MoveTo whose line was refused, as the robot's moveJ (checks.joint_move):
        its robot time, the moveJ's at the joint speed Home's would take over dist m. The
        twin's hand still goes straight (well above everything, as Home's does); the arm's
        joints follow the joint line, whose samples pick the branch."""
        q0 = list(self.q)
        q1 = self.checks.joint_move(self.base_pose(motion.pose), q0,
                                    "MoveTo target (as a joint move)", refused)
        self._joint_piece(q0, q1)
        dq = max(abs(a - b) for a, b in zip(q0, q1, strict=True))
        joint_speed = home_joint_speed(motion.speed, dist, dq, DEFAULT_MAX_JOINT_SPEED)
        return joint_motion_time(self.model, q0, q1, joint_speed, DEFAULT_JOINT_ACCELERATION)

    def _joint_piece(self, q0: Sequence[float], q1: Sequence[float]) -> None:
        """A moveJ's joint line as a path piece: its samples and their world TCP points."""
        n = max(1, math.ceil(max(abs(a - b) for a, b in zip(q0, q1, strict=True)) / 0.05))
        qs = np.asarray(q0) + np.linspace(0.0, 1.0, n + 1)[:, None] * (np.asarray(q1)
                                                                        - np.asarray(q0))
        tcp = pose_matrix(self.tcp)
        points = np.array([(self.base @ frames(self.model, q)[-1] @ tcp)[:3, 3] for q in qs])
        self._pieces.append((points, qs))

    def _line_time(self, qs: list[list[float]], dist: float, speed: float) -> float:
        """moveL's time along the solved line: the tool's trapezoid at speed and the moveL
        acceleration, each 1 cm step no faster than its fastest joint allows."""
        step = dist / max(len(qs) - 1, 1)
        cruise = 0.0
        for q0, q1 in itertools.pairwise(qs):
            joints = max(abs(b - a) / v for a, b, v in
                         zip(q0, q1, self.model.max_joint_speed, strict=True))
            cruise += max(step / speed, joints)
        acc = DEFAULT_MOVE_ACCELERATION
        if dist >= speed * speed / acc:
            return cruise + speed / acc
        return max(cruise, 2 * math.sqrt(dist / acc)) if dist > 0 else cruise


def _at_speed(motion: MoveTo | Home, lengths: list[float], duration: float) -> MoveTo | Home:
    """The motion at the cruise speed at which the twin's Path (a moveL trapezoid at the
    same acceleration over each of its segments, lengths) takes duration, the UR's time."""
    speed = cruise_speed(lengths, duration, motion.speed, DEFAULT_MOVE_ACCELERATION)
    return motion if speed >= motion.speed else dataclasses.replace(motion, speed=speed)


def make_arm(name: str, channel: ChannelDef, channel_pose: Pose2D, home: Pose) -> TwinArm | None:
    """The twin's arm for `--arm NAME` (None for "none")."""
    return None if name == "none" else TwinArm(name, channel, channel_pose, home)
