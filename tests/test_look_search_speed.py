"""The look pose search's shortcut (the gripper's shadow tested for every candidate in one
pass, the arm's IK and Jacobian only where that shadow clears) finds the very pose the plain
search finds: every grid candidate in nearest-first order, `view_capsules` then
`capsules_clear`, the first that clears."""

from __future__ import annotations

import math

import numpy as np
import pytest

from bt_gasket import blackboard as bb
from bt_gasket.backends.base import ToolSpec
from bt_gasket.geometry import channel_def
from bt_gasket.geometry.camera import CameraModel
from bt_gasket.geometry.frames import Pose
from bt_gasket.geometry.visibility import capsules_clear
from bt_gasket.geometry.workspace import REACHABLE, WORKSPACE
from bt_gasket.skills.clear_view import look_pose, region_of, view_capsules


def overhead(z: float = 0.971) -> CameraModel:
    f = 240 / math.tan(math.radians(43.0) / 2)
    K = np.array([[f, 0.0, 319.5], [0.0, f, 239.5], [0.0, 0.0, 1.0]])
    cam_to_world = np.diag([1.0, -1.0, -1.0, 1.0])
    cam_to_world[2, 3] = z
    return CameraModel(K=K, width=640, height=480, cam_to_world=cam_to_world)


def plain_search(camera: CameraModel, region: np.ndarray, tcp: Pose, z: float,
                 height: float = 0.12, margin: float = 0.05, step: float = 0.02,
                 arm: bool = True) -> Pose | None:
    """Every candidate, nearest first, through the public checks alone."""
    tool = ToolSpec()
    xs = np.arange(WORKSPACE.xmin, WORKSPACE.xmax + 1e-9, step)
    ys = np.arange(WORKSPACE.ymin, WORKSPACE.ymax + 1e-9, step)
    grid = np.vstack([[[tcp.x, tcp.y]], np.stack(np.meshgrid(xs, ys), axis=-1).reshape(-1, 2)])
    r = np.linalg.norm(grid - np.asarray(REACHABLE.base_xy), axis=1)
    grid = grid[(r >= REACHABLE.reach_min) & (r <= REACHABLE.reach_max)]
    for x, y in grid[np.argsort(np.linalg.norm(grid - grid[0], axis=1), kind="stable")]:
        if not WORKSPACE.contains(float(x), float(y), height):
            continue
        pose = Pose(float(x), float(y), height, tcp.yaw)
        caps = view_capsules(pose, tool, arm)
        if caps is not None and capsules_clear(camera, caps, region, z, margin):
            return pose
    return None


def region(kind: str, shift: tuple[float, float], gasket_offset: float) -> tuple[
        np.ndarray, float]:
    spec = channel_def(kind)
    pts = spec.sample(81) + np.asarray(shift)
    channel = bb.ChannelEstimate(kind=kind, pose=bb.ChannelPose(x=shift[0], y=shift[1], yaw=0),
                                 centreline=pts, length=spec.length, closed=spec.closed,
                                 rim_height=spec.height, endpoints=pts[[0, -1]])
    g = pts + np.array([0.0, gasket_offset])
    gasket = bb.GasketEstimate(centreline=g, endpoints=g[[0, -1]], length=spec.length)
    return region_of(channel, gasket), spec.height


@pytest.mark.parametrize("kind", ["straight", "curved", "trapezoid"])
def test_the_search_finds_the_plain_searchs_pose(kind: str) -> None:
    rng = np.random.default_rng(7)
    found = 0
    for _ in range(6):
        shift = (float(rng.uniform(-0.1, 0.1)), float(rng.uniform(-0.05, 0.1)))
        pts, rim = region(kind, shift, float(rng.uniform(-0.08, 0.08)))
        s = int(rng.integers(len(pts)))
        tcp = Pose(float(pts[s, 0]), float(pts[s, 1]), rim + 0.025, float(rng.uniform(-3, 3)))
        for margin in (0.0, 0.05):
            want = plain_search(overhead(), pts, tcp, rim, margin=margin)
            got = look_pose(overhead(), pts, tcp, ToolSpec(), z=rim, margin=margin)
            assert got == want
            found += got is not None
    assert found > 0  # the comparison covered poses found, not only searches that fail


def test_without_the_arm_and_under_a_low_camera_it_agrees_too() -> None:
    pts, rim = region("straight", (0.0, 0.0), 0.06)
    tcp = Pose(0.05, 0.0, rim + 0.025, 0.4)
    for camera in (overhead(), overhead(0.5)):
        want = plain_search(camera, pts, tcp, rim, arm=False)
        assert look_pose(camera, pts, tcp, ToolSpec(), z=rim, arm=False) == want
    assert plain_search(overhead(), pts, tcp, rim, arm=False) is not None
