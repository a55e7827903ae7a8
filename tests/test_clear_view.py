"""Looks with no trip home: the look pose leaves the channel and the gasket clear of the tool
and the arm, on the UR5 (mocked ur_rtde) and in the twin, where perception then finds the
gasket with the gripper in the image."""

from __future__ import annotations

import math

import cv2
import numpy as np
import py_trees
import pytest
from py_trees.common import Status

from bt_gasket import blackboard as bb
from bt_gasket.backends.base import ToolSpec
from bt_gasket.geometry import GasketSpec, channel_def
from bt_gasket.geometry.camera import CameraModel, Frame
from bt_gasket.geometry.frames import Pose
from bt_gasket.geometry.visibility import (
    GRIPPER_BODY_MARGIN,
    GRIPPER_DEPTH,
    GRIPPER_HEIGHT,
    capsules_clear,
    tool_corners,
)
from bt_gasket.geometry.workspace import HOME
from bt_gasket.skills.clear_view import look_pose, region_of, view_capsules
from bt_gasket.tree import load_tree_string

CAMERA_Z = 0.971


def overhead() -> CameraModel:
    """The twin's overhead camera: 640x480, 43 degrees tall, 0.971 m above the origin."""
    f = 240 / math.tan(math.radians(43.0) / 2)
    K = np.array([[f, 0.0, 319.5], [0.0, f, 239.5], [0.0, 0.0, 1.0]])
    cam_to_world = np.diag([1.0, -1.0, -1.0, 1.0])
    cam_to_world[2, 3] = CAMERA_Z
    return CameraModel(K=K, width=640, height=480, cam_to_world=cam_to_world)


def scene() -> tuple[bb.ChannelEstimate, bb.GasketEstimate]:
    spec = channel_def("straight")
    pts = spec.sample(101)
    channel = bb.ChannelEstimate(kind="straight", pose=bb.ChannelPose(x=0, y=0, yaw=0),
                                 centreline=pts, length=spec.length, closed=False,
                                 rim_height=spec.height, endpoints=pts[[0, -1]])
    g = pts + np.array([0.0, 0.06])  # the gasket lies beside the channel, on the far side
    return channel, bb.GasketEstimate(centreline=g, endpoints=g[[0, -1]], length=spec.length)


def pixels(camera: CameraModel, points: np.ndarray) -> np.ndarray:
    world_to_cam = np.linalg.inv(camera.cam_to_world)
    cam = points @ world_to_cam[:3, :3].T + world_to_cam[:3, 3]
    uv = cam @ camera.K.T
    return uv[:, :2] / uv[:, 2:3]


def test_a_solid_hides_the_table_along_the_rays_through_it_only() -> None:
    camera = overhead()
    post = np.array([[0.2, 0.0, 0.1, 0.2, 0.0, 0.4, 0.02]])  # a vertical rod, 2 cm thick
    # from 0.971 m, its top (0.4 m up) hides the table 0.2 * 0.971 / 0.571 m out
    behind = [[0.2 * CAMERA_Z / (CAMERA_Z - 0.4), 0.0]]
    assert not capsules_clear(camera, post, np.array(behind), 0.0, 0.0)
    assert not capsules_clear(camera, post, np.array([[0.2, 0.0]]), 0.0, 0.0)
    assert capsules_clear(camera, post, np.array([[-0.2, 0.0], [0.2, 0.1]]), 0.0, 0.0)
    assert not capsules_clear(camera, post, np.array([[0.2, 0.1]]), 0.0, 0.1)  # the margin


def test_the_look_pose_is_near_the_tool_and_its_shadow_leaves_the_region_clear() -> None:
    camera, tool = overhead(), ToolSpec()
    channel, gasket = scene()
    region = region_of(channel, gasket)
    tcp = Pose(0.1, 0.0, channel.rim_height + 0.025, 0.3)  # just pressed on the channel
    assert not capsules_clear(camera, view_capsules(tcp, tool), region, 0.0, 0.05)
    pose = look_pose(camera, region, tcp, tool, z=channel.rim_height)
    assert pose is not None and pose.z == pytest.approx(0.12) and pose.yaw == tcp.yaw
    dist = math.dist((pose.x, pose.y), (tcp.x, tcp.y))
    assert dist < 0.5 * math.dist((HOME.x, HOME.y), (tcp.x, tcp.y))
    # the gripper projected into the image covers no pixel within 5 cm of the region
    across = tool.jaw_stroke + 2 * tool.pad_thickness + GRIPPER_BODY_MARGIN
    box = tool_corners(pose, across, GRIPPER_DEPTH, GRIPPER_HEIGHT)
    hull = cv2.convexHull(pixels(camera, box).astype(np.float32)).reshape(-1, 2)
    mask = np.zeros((camera.height, camera.width), np.uint8)
    cv2.fillConvexPoly(mask, np.round(hull).astype(np.int32), 1)
    px_per_m = camera.K[0, 0] / (CAMERA_Z - channel.rim_height)
    grown = cv2.dilate(mask, np.ones((2 * round(0.05 * px_per_m) + 1,) * 2, np.uint8))
    table = np.c_[region, np.full(len(region), channel.rim_height)]
    uv = np.round(pixels(camera, table)).astype(int)
    inside = (uv[:, 0] >= 0) & (uv[:, 0] < 640) & (uv[:, 1] >= 0) & (uv[:, 1] < 480)
    assert inside.all() and not grown[uv[:, 1], uv[:, 0]].any()
    # and the arm stays behind it: the pose is on the robot's side of the region
    assert pose.y < float(region[:, 1].min())


def test_no_pose_clears_a_region_that_fills_the_view() -> None:
    camera = overhead()
    xs, ys = np.meshgrid(np.linspace(-0.5, 0.5, 30), np.linspace(-0.37, 0.37, 20))
    everywhere = np.c_[xs.ravel(), ys.ravel()]
    assert look_pose(camera, everywhere, Pose(0.0, 0.0, 0.1), ToolSpec()) is None


def put(key: str, value: object) -> None:
    py_trees.blackboard.Blackboard.set(key, value)


def tick(root: py_trees.behaviour.Behaviour, backend: object, limit: int = 3000) -> None:
    for _ in range(limit):
        root.tick_once()
        if root.status != Status.RUNNING:
            return
        backend.advance(0.02)  # type: ignore[attr-defined]
    raise AssertionError("still running")


def test_on_the_ur5_a_look_pose_is_one_move_l_and_no_trip_home() -> None:
    pytest.importorskip("rtde_control")
    from test_ur5_backend import make_backend

    backend, ifaces = make_backend()
    root = load_tree_string("version: 1\nroot:\n  clear_view: {}\n", file="<test>")
    root.setup(backend=backend)
    py_trees.blackboard.Blackboard.clear()
    tick(root, backend)  # nothing perceived yet: home, as before
    assert root.status == Status.SUCCESS
    assert ifaces.control.moveJ.call_count == 1
    channel, gasket = scene()
    put(bb.CHANNEL, channel)
    put(bb.GASKET, gasket)
    put(bb.FRAME, Frame(image=np.zeros((480, 640, 3), np.uint8), camera=overhead()))
    from test_ur5_backend import run_motion

    from bt_gasket.backends.base import MoveTo
    pressed = Pose(0.1, 0.0, channel.rim_height + 0.025, 0.0)
    assert run_motion(backend, MoveTo(pressed, 0.25))[0] == Status.SUCCESS
    moves = ifaces.control.moveL.call_count
    tick(root, backend)
    assert root.status == Status.SUCCESS, root.feedback_message
    assert ifaces.control.moveJ.call_count == 1  # no second Home
    assert ifaces.control.moveL.call_count == moves + 1  # up and across on one line
    want = look_pose(overhead(), region_of(channel, gasket), pressed, backend.tool,
                     z=channel.rim_height)
    reached = backend.tcp_pose()
    assert want is not None
    assert (reached.x, reached.y, reached.z) == pytest.approx((want.x, want.y, want.z), abs=1e-3)


@pytest.mark.parametrize("channel, seed", [("straight", 3), ("curved", 2)])
def test_in_the_twin_a_look_after_a_pick_place_stays_near_and_sees_the_gasket(
        channel: str, seed: int) -> None:
    from bt_gasket.backends.configs import MujocoConfig
    from bt_gasket.backends.factory import make_backend
    from bt_gasket.executive import run_tree

    backend = make_backend(MujocoConfig(channel=channel, seed=seed, arm="ur5"))
    root = load_tree_string("""
version: 1
include: [common.yaml]
root:
  sequence:
    children:
      - look_all: {}
      - pick_place: {gasket_s: 0.5, channel_s: 0.5}
      - look: {}
""", file="<test>", base="trees")
    try:
        result = run_tree(root, backend, time_limit=120)
        assert result.status == "SUCCESS", result.reason
        ran = {n.name: n.status for n in root.iterate()}
        assert ran["perceive gasket nearby"] == Status.SUCCESS
        assert ran["look from home"] == Status.INVALID  # never went home for this look
        tcp = backend.tcp_pose()
        assert math.dist(tcp.position, HOME.position) > 0.1
        frame = py_trees.blackboard.Blackboard.get(bb.FRAME)
        assert frame.in_view == ("gripper",)
        # the estimate seen past the gripper and the arm is where the rope truly lies
        est = py_trees.blackboard.Blackboard.get(bb.GASKET)
        truth = backend.truth().vertices[:, :2]
        gaps = np.linalg.norm(est.centreline[:, None, :] - truth[None, :, :], axis=2).min(axis=1)
        assert float(gaps.mean()) < 0.004 and float(gaps.max()) < 0.015
        cut = channel_def(channel).gasket_length or GasketSpec().length
        assert est.length == pytest.approx(cut, rel=0.05)
    finally:
        backend.close()
