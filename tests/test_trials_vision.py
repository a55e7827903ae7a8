"""Camera-only scores on drawn scenes whose truth is exact: seated, raised, beside the channel."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from bt_gasket.evaluation.truth import judge
from bt_gasket.evaluation.vision import score_frames
from bt_gasket.geometry import Pose2D, channel_def
from bt_gasket.geometry.camera import CameraModel, Frame
from bt_gasket.perception.synthetic import draw_scene, overhead_camera
from bt_gasket.perception.templates import fill_prism

R = 0.00635  # rope radius


def front_camera(width: int = 640, height: int = 480) -> CameraModel:
    """Level with the table on the far side, looking back along -y, a little down."""
    eye = np.array([0.0, 0.95, 0.07])
    forward = np.array([0.0, -1.0, -0.09])
    forward /= np.linalg.norm(forward)
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    down = np.cross(forward, right)
    f = (height / 2) / math.tan(math.radians(36.0) / 2)
    K = np.array([[f, 0.0, width / 2], [0.0, f, height / 2], [0.0, 0.0, 1.0]])
    cam_to_world = np.eye(4)
    cam_to_world[:3, :3] = np.column_stack([right, down, forward])
    cam_to_world[:3, 3] = eye
    return CameraModel(K=K, width=width, height=height, cam_to_world=cam_to_world)


def draw_front(camera: CameraModel, channel, pose: Pose2D, rope: np.ndarray) -> Frame:
    """Painter's order for a view from just above the rim: rope, then the channel body over it,
    so only rope standing above the rim stays visible."""
    image = np.empty((camera.height, camera.width, 3), np.uint8)
    image[:] = (40, 130, 45)
    eye = camera.cam_to_world[:3, 3]
    for centre in rope:
        u, v = camera.world_to_pixel(centre[None])[0]
        radius = camera.K[0, 0] * R / np.linalg.norm(centre - eye)
        cv2.circle(image, (round(u * 16), round(v * 16)), max(1, round(radius * 16)),
                   (240, 240, 236), thickness=-1, shift=4)
    fill_prism(image, channel.outline(pose), camera, channel.height, (22, 22, 24))
    return Frame(image=image, camera=camera)


def scene(rope_z: np.ndarray | float, on_channel: slice | None = None, offset: float = 0.0):
    """Overhead and front frames of a straight channel with the rope along it at height rope_z
    (rope centre, per point or one value); points outside `on_channel` are moved `offset` m
    sideways onto the table."""
    ch = channel_def("straight")
    pose = Pose2D(0.02, -0.03, math.radians(20))
    xy = ch.sample(90, pose)
    z = np.broadcast_to(np.asarray(rope_z, float), (len(xy),)).copy()
    if on_channel is not None:
        normal = np.array([-math.sin(pose.yaw), math.cos(pose.yaw)])
        off = np.ones(len(xy), bool)
        off[on_channel] = False
        xy[off] += normal * offset
        z[off] = R
    rope = np.column_stack([xy, z])
    overhead = draw_scene(overhead_camera(), ch, pose, rope)
    return overhead, draw_front(front_camera(), ch, pose, rope), ch


def test_a_seated_gasket_scores_fully_aligned_and_inserted() -> None:
    ch = channel_def("straight")
    overhead, front, _ = scene(ch.floor_z + R)
    score = score_frames(overhead, front, "straight")
    assert score.alignment is not None and score.alignment > 0.9
    assert score.insertion is not None and score.insertion > 0.85
    assert score.insertion_bin == "75-100"
    assert score.iou is not None and score.iou > 0.5


def test_a_gasket_resting_on_the_mouth_is_aligned_but_not_inserted() -> None:
    ch = channel_def("straight")
    overhead, front, _ = scene(ch.height + R - 0.002)  # on the rim, 10 mm proud
    score = score_frames(overhead, front, "straight")
    assert score.alignment is not None and score.alignment > 0.9
    assert score.insertion is not None and score.insertion < 0.25


def test_half_raised_gasket_scores_about_half_inserted() -> None:
    ch = channel_def("straight")
    z = np.where(np.arange(90) < 45, ch.floor_z + R, ch.height + R - 0.002)
    overhead, front, _ = scene(z)
    score = score_frames(overhead, front, "straight")
    assert score.insertion is not None
    assert 0.3 < score.insertion < 0.7


def test_a_gasket_beside_the_channel_is_not_aligned() -> None:
    ch = channel_def("straight")
    overhead, front, _ = scene(ch.floor_z + R, on_channel=slice(0, 30), offset=0.12)
    score = score_frames(overhead, front, "straight")
    assert score.alignment == pytest.approx(1 / 3, abs=0.1)
    assert score.alignment_bin == "25-50"
    assert score.insertion is not None and score.insertion <= score.alignment + 1e-9


def test_overhead_alone_gives_alignment_and_no_insertion() -> None:
    ch = channel_def("straight")
    overhead, _, _ = scene(ch.floor_z + R)
    score = score_frames(overhead, None, "straight")
    assert score.alignment is not None and score.alignment > 0.9
    assert score.insertion is None and score.method == "overhead"


@pytest.mark.parametrize("kind", ["straight", "curved", "trapezoid"])
@pytest.mark.parametrize("seated", [True, False])
def test_vision_scores_agree_with_the_twins_ground_truth(kind: str, seated: bool) -> None:
    from bt_gasket.backends.mujoco import MujocoBackend
    from bt_gasket.backends.mujoco.params import TwinParams
    from bt_gasket.backends.mujoco.rope import lay_along_groove
    from bt_gasket.perception import perceive_channel

    rope = TwinParams().rope
    ch = channel_def(kind)
    pose = Pose2D(0.05, 0.0, 0.3)
    with MujocoBackend(kind, 0, channel_pose=pose) as before:  # the gasket still dropped
        estimate = perceive_channel(before.capture("overhead"))
    z = ch.floor_z + rope.radius if seated else ch.height + rope.radius  # in, or on the mouth
    # along the groove's own centreline: the sharp polyline cuts the filleted corners, and
    # the fine plastic rope laid on it no longer springs back into shape
    xy = lay_along_groove(ch, pose, rope.vertices, rope.length)
    with MujocoBackend(kind, 0, channel_pose=pose, gasket_xy=xy, gasket_z=z) as twin:
        truth = judge(twin)
        score = score_frames(twin.capture("overhead"), twin.capture("front"), kind, estimate)
    assert truth["insertion"] == (1.0 if seated else 0.0)
    assert score.alignment == pytest.approx(truth["alignment"], abs=0.1)
    assert score.insertion_bin == truth["insertion_bin"]
    assert score.insertion == pytest.approx(truth["insertion"], abs=0.1)
    assert score.alignment_bin == truth["alignment_bin"]
    assert score.insertion_bin == truth["insertion_bin"]
