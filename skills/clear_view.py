"""Clear view: the nearest pose from which neither tool nor arm hides what the next look reads.

Perception reads only the channel and the gasket, so a look needs those clear in the overhead
image, not the whole image: a trip to Home (about 0.5 m each way) after every step is most of
that step's travel. This skill lifts the tool and moves it to the nearest pose, at a safe
height, from which the tool and the arm (the UR5's links, from its kinematics) cast no shadow
through the camera's centre onto the region: the channel and the gasket's last estimate,
dilated by a margin. The arm is the one of the backend it runs on (its `arm_cell`: the UR5's
mount from robot.yaml, the twin's arm; None, the twin's floating hand, hides nothing but the
gripper); a backend that names none gets the default cell's. Without a channel estimate (the
first look), a camera model (no frame yet) or such a pose, it goes Home.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from typing import ClassVar

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from bt_gasket import blackboard as bb
from bt_gasket.backends.arm import cell as arm_cell
from bt_gasket.backends.arm import kinematics as kin
from bt_gasket.backends.base import Home, Motion, MoveTo, Pose
from bt_gasket.geometry.camera import CameraModel
from bt_gasket.geometry.visibility import (
    GRIPPER_BODY_MARGIN,
    GRIPPER_DEPTH,
    GRIPPER_HEIGHT,
    JawTool,
    capsules_clear,
    shadow_on,
)
from bt_gasket.geometry.workspace import REACHABLE, WORKSPACE
from bt_gasket.planning import speeds
from bt_gasket.skill import MotionSkill

__all__ = ["DEFAULT_CELL", "ClearView", "look_pose", "region_of", "view_capsules"]

# The default cell's arm (examples/robot.yaml's mount), for a backend that names no arm
DEFAULT_CELL = arm_cell.CellModel(
    kin.UR5, arm_cell.base_in_world(*arm_cell.DEFAULT_WORLD_IN_BASE), arm_cell.DEFAULT_TCP, ())
_TOOL_DOWN = np.diag([1.0, -1.0, -1.0])
_RADII = np.array([r for _, r in arm_cell.LINKS])


def view_capsules(tcp: Pose, tool: JawTool, arm: bool = True,
                  cell: arm_cell.CellModel = DEFAULT_CELL) -> np.ndarray | None:
    """The solids that may hide the table from the camera with the tool at tcp (K, 7: axis
    ends and radius): the gripper, and (arm) the links of the cell's arm on its mount, from
    its inverse kinematics (the solution nearest the home joints, the branch the arm works
    in). None: the arm cannot reach tcp there, or only near a singularity."""
    caps, q = _capsules(tcp, tool, arm, cell)
    if caps is None or (q is not None and not _well_conditioned(q, cell)):
        return None
    return caps


def _gripper_radius(tool: JawTool) -> float:
    across = tool.jaw_stroke + 2 * tool.pad_thickness + GRIPPER_BODY_MARGIN
    return math.hypot(across, GRIPPER_DEPTH) / 2


def _well_conditioned(q: list[float], cell: arm_cell.CellModel) -> bool:
    return kin.manipulability(cell.arm, q) >= 2 * kin.MANIPULABILITY_MIN


def _capsules(tcp: Pose, tool: JawTool, arm: bool, cell: arm_cell.CellModel
              ) -> tuple[np.ndarray | None, list[float] | None]:
    """view_capsules without its singularity test, and the arm's joints (None without arm):
    the pose search tests the shadows first and the Jacobian only for a pose they clear."""
    base = np.array([tcp.x, tcp.y, tcp.z])
    caps = np.empty((1 + len(_RADII) if arm else 1, 7))  # rows: axis ends a, b and radius
    caps[0, :3], caps[0, 3:6] = base, base + np.array([0.0, 0.0, GRIPPER_HEIGHT])
    caps[0, 6] = _gripper_radius(tool)
    if not arm:
        return caps, None
    c, s = math.cos(tcp.yaw), math.sin(tcp.yaw)
    world = np.eye(4)
    world[:3, :3] = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]) @ _TOOL_DOWN
    world[:3, 3] = base
    target = (kin.rigid_inverse(cell.base_in_world) @ world
              @ kin.rigid_inverse(kin.pose_matrix(cell.tcp)))
    home = arm_cell.DEFAULT_HOME_JOINTS
    q = kin.nearest(kin.inverse_all(cell.arm, target, q6_free=home[5]), home)
    if q is None:
        return None, None
    for k, (a, b) in enumerate(cell.segments(q), start=1):
        caps[k, :3], caps[k, 3:6] = a, b
    caps[1:, 6] = _RADII
    return caps, q


def _gripper_may_clear(camera: CameraModel, xy: np.ndarray, height: float, tool: JawTool,
                       region: np.ndarray, z: float, margin: float) -> np.ndarray:
    """For each candidate (G, 2) at `height`, False where the gripper's capsule alone surely
    hides a region point: capsules_clear's test for that capsule, for all candidates in one
    pass, with 1e-9 m of slack, so a candidate it drops fails the exact test too (that test
    includes the gripper) and the search returns what it returned without it."""
    pts = np.asarray(region, float).reshape(-1, 2)
    if len(xy) == 0 or len(pts) == 0:
        return np.ones(len(xy), bool)
    centre = np.asarray(camera.cam_to_world, float)[:3, 3]
    ends = [np.c_[xy, np.full(len(xy), h)] for h in (height, height + GRIPPER_HEIGHT)]
    (a, fa), (b, fb) = (shadow_on(centre, e, z) for e in ends)
    reach = _gripper_radius(tool) * np.maximum(fa, fb) + margin
    if not np.all(np.isfinite(reach)):
        return np.asarray(np.isfinite(reach))
    ab = b - a
    d = pts[None, :, :] - a[:, None, :]
    t = np.clip((d @ ab[:, :, None])[:, :, 0] / np.maximum(
        np.einsum("gd,gd->g", ab, ab), 1e-12)[:, None], 0.0, 1.0)
    gap = np.hypot(d[:, :, 0] - t * ab[:, None, 0], d[:, :, 1] - t * ab[:, None, 1])
    return np.asarray(gap.min(axis=1) >= reach - 1e-9)


def region_of(channel: bb.ChannelEstimate, gasket: bb.GasketEstimate | None) -> np.ndarray:
    """The table points a look reads (N, 2): the channel's centreline and the gasket's."""
    parts = [np.asarray(channel.centreline, float)[:, :2]]
    if gasket is not None:
        parts.append(np.asarray(gasket.centreline, float)[:, :2])
    return np.vstack(parts)


def look_pose(camera: CameraModel, region: np.ndarray, tcp: Pose, tool: JawTool, *,
              z: float = 0.0, height: float = 0.12, margin: float = 0.05, step: float = 0.02,
              arm: bool = True, cell: arm_cell.CellModel = DEFAULT_CELL) -> Pose | None:
    """The pose nearest tcp (tcp itself when it is at `height` or above; else in the
    horizontal, at `height`, the tool's yaw kept) from which
    neither tool nor arm hides any region point (on the plane at z) within margin; None when
    no reachable pose on a grid of `step` clears it, or the camera model has no centre above
    the tool (a cell calibrated by a table homography alone: it cannot say what hides what).
    The arm is cell's (arm false: the tool alone)."""
    if float(np.asarray(camera.cam_to_world)[2, 3]) <= height + GRIPPER_HEIGHT:
        return None
    if tcp.z >= height - 1e-3:  # already up and out of the way (at home, say): stay
        caps = view_capsules(tcp, tool, arm, cell)
        if caps is not None and capsules_clear(camera, caps, region, z, margin):
            return tcp
    xs = np.arange(WORKSPACE.xmin, WORKSPACE.xmax + 1e-9, step)
    ys = np.arange(WORKSPACE.ymin, WORKSPACE.ymax + 1e-9, step)
    grid = np.stack(np.meshgrid(xs, ys), axis=-1).reshape(-1, 2)
    here = np.array([[tcp.x, tcp.y]])
    grid = np.vstack([here, grid])
    r = np.linalg.norm(grid - np.asarray(REACHABLE.base_xy), axis=1)
    grid = grid[(r >= REACHABLE.reach_min) & (r <= REACHABLE.reach_max)]
    order = np.argsort(np.linalg.norm(grid - here, axis=1), kind="stable")
    grid = grid[order]
    # the same candidates in the same order; those the gripper alone hides skip the arm's IK
    may = _gripper_may_clear(camera, grid, height, tool, region, z, margin)
    for (x, y), ok in zip(grid, may, strict=True):
        if not ok or not WORKSPACE.contains(float(x), float(y), height):
            continue
        pose = Pose(float(x), float(y), height, tcp.yaw)
        caps, q = _capsules(pose, tool, arm, cell)
        if (caps is not None and capsules_clear(camera, caps, region, z, margin)
                and (q is None or _well_conditioned(q, cell))):
            return pose
    return None


class ClearView(MotionSkill):
    """Move to the nearest pose that leaves the channel and the gasket clear in the overhead
    camera (else Home)."""

    class Params(BaseModel):
        model_config = ConfigDict(extra="forbid")
        height: float = Field(0.12, gt=0.05, le=0.4, description="m: the look height, above "
                              "any rope or channel (lower hides less: nearer the table, the "
                              "tool's shadow in the image is smaller)")
        margin: float = Field(0.05, ge=0.0, description="m kept clear around the channel and "
                              "the gasket's last estimate (the step may have moved the rope)")
        step: float = Field(0.02, gt=0.0, description="m: the grid the pose is sought on")
        speed: float = Field(speeds.TRAVEL, gt=0, le=1.0, description="m/s: the moves")
        home_speed: float = Field(speeds.HOME, gt=0, le=1.0,
                                  description="m/s: the fall-back to Home")

    params: Params

    READS: ClassVar[dict[str, str]] = {
        bb.FRAME: "the camera model of the last look",
        bb.CHANNEL: "the channel (the region to keep clear)",
        bb.GASKET: "the gasket's last estimate (kept clear too)",
    }

    def motions(self) -> Iterator[Motion]:
        p = self.params
        backend = self.require_backend()
        frame, channel = self.read(bb.FRAME), self.read(bb.CHANNEL)
        tcp, pose = backend.tcp_pose(), None
        if frame is not None and channel is not None:
            region = region_of(channel, self.read(bb.GASKET))
            cell = getattr(backend, "arm_cell", DEFAULT_CELL)  # the arm it runs on, if named
            pose = look_pose(frame.camera, region, tcp, backend.tool, z=channel.rim_height,
                             height=p.height, margin=p.margin, step=p.step,
                             arm=cell is not None, cell=cell or DEFAULT_CELL)
        if pose is None:
            self.feedback_message = "no clear pose nearby: home"
            yield Home(speed=p.home_speed)
            return
        self.feedback_message = f"looking from ({pose.x:.2f}, {pose.y:.2f}, {pose.z:.2f})"
        if pose == tcp:
            return
        clear = min(pose.z, channel.rim_height + speeds.CLEAR_ABOVE_RIM)
        if tcp.z < clear - 1e-3:  # straight up first: a sideways move low sweeps the channel
            yield MoveTo(Pose(tcp.x, tcp.y, clear, tcp.yaw), p.speed)
        yield MoveTo(pose, p.speed, joint_ok=True)  # up and across on one line (or a joint move)
