"""The twin's scenes: randomised poses and drops, cameras and their models, options."""

from __future__ import annotations

import argparse
import math

import numpy as np
import pytest

from bt_gasket.backends import add_backend_arguments, create_backend
from bt_gasket.backends.base import Backend, Home, MoveTo, Pose
from bt_gasket.backends.mujoco import MujocoBackend
from bt_gasket.backends.mujoco.sampling import CHANNEL_CLEARANCE, channel_clearance
from bt_gasket.bench.scripted import run_motion
from bt_gasket.errors import ConfigError
from bt_gasket.evaluation.truth import judge
from bt_gasket.geometry.channels import CHANNEL_KINDS, Pose2D
from bt_gasket.geometry.workspace import REACHABLE

pytestmark = pytest.mark.twin


@pytest.fixture(scope="module")
def scenes() -> dict[tuple[str, int], MujocoBackend]:
    built = {(kind, seed): MujocoBackend(kind, seed=seed) for kind in CHANNEL_KINDS
             for seed in (0, 1, 2)}
    yield built
    for twin in built.values():
        twin.close()


def test_random_scenes_follow_the_papers_protocol(scenes: dict) -> None:
    for (kind, _seed), twin in scenes.items():
        truth = twin.truth()
        assert truth.channel.kind == kind
        assert abs(truth.pose.yaw) <= math.radians(45)
        assert REACHABLE.contains_all(truth.channel.outline(truth.pose)[0])
        xy = truth.vertices[:, :2]
        assert REACHABLE.contains_all(xy)
        # dropped clear of the channel and settled flat on the table
        assert channel_clearance(xy, truth.channel, truth.pose).min() > CHANNEL_CLEARANCE * 0.5
        assert np.all(np.abs(truth.vertices[:, 2] - truth.rope_radius) < 0.002)
        assert judge(twin)["alignment"] == 0.0
    poses = {(round(t.truth().pose.x, 6), round(t.truth().pose.yaw, 6)) for t in scenes.values()}
    assert len(poses) >= 3  # seeds give different poses


def test_the_twin_implements_the_backend_protocol(scenes: dict) -> None:
    twin = scenes[("straight", 0)]
    assert isinstance(twin, Backend)
    assert twin.name == "mujoco"


def test_overhead_image_shows_the_cell_in_its_real_colours(scenes: dict) -> None:
    twin = scenes[("trapezoid", 1)]
    frame = twin.capture("overhead")
    assert frame.image.shape == (480, 640, 3) and frame.image.dtype == np.uint8
    cam = frame.camera
    # 97.1 cm above the workspace centre, looking down (OpenCV z forward = world -z)
    assert cam.cam_to_world[:3, 3] == pytest.approx([0.0, 0.0, 0.971])
    assert cam.cam_to_world[:3, 2] == pytest.approx([0.0, 0.0, -1.0])
    truth = twin.truth()
    img = frame.image.astype(int)
    rope_px = np.round(cam.world_to_pixel(truth.vertices[3:-3])).astype(int)
    rope = img[rope_px[:, 1], rope_px[:, 0]]
    assert np.all(rope.min(axis=1) > 200), "gasket vertices do not project onto white pixels"
    chan_px = np.round(cam.world_to_pixel(truth.channel.sample(50, truth.pose))).astype(int)
    chan = img[chan_px[:, 1], chan_px[:, 0]]
    assert np.all(chan.max(axis=1) < 60), "channel centreline is not on black pixels"
    corner = img[5, 5]
    assert corner[1] > corner[0] + 40 and corner[1] > corner[2] + 40, "table is not green"
    # the model maps pixels back to the table
    back = cam.pixel_to_table(cam.world_to_pixel(truth.vertices), z=truth.rope_radius)
    assert np.abs(back - truth.vertices[:, :2]).max() < 1e-4
    assert 0.001 < cam.metres_per_pixel < 0.002


def test_home_clears_the_overhead_view(scenes: dict) -> None:
    twin = scenes[("straight", 2)]
    empty = twin.capture("overhead").image
    run_motion(twin, MoveTo(Pose(0.0, 0.0, 0.1, 0.0)))
    assert not np.array_equal(twin.capture("overhead").image, empty)  # the tool is seen
    run_motion(twin, Home())
    assert np.array_equal(twin.capture("overhead").image, empty)


def test_front_camera_renders(scenes: dict) -> None:
    frame = scenes[("curved", 0)].capture("front")
    assert frame.image.shape == (480, 640, 3)
    assert frame.camera.cam_to_world[1, 3] > REACHABLE.ymax  # on the far side of the table
    with pytest.raises(ConfigError, match="unknown camera"):
        scenes[("curved", 0)].capture("ceiling")


def test_fixed_channel_pose_is_kept() -> None:
    twin = MujocoBackend("curved", seed=4, channel_pose=(0.05, -0.02, 0.3))
    assert twin.truth().pose == Pose2D(0.05, -0.02, 0.3)


def _args(*argv: str) -> argparse.Namespace:
    parser = argparse.ArgumentParser()
    add_backend_arguments(parser)
    return parser.parse_args(list(argv))


def test_cli_flags_build_the_twin() -> None:
    twin = create_backend(_args("--channel", "trapezoid", "--seed", "3",
                                "--twin-param", "rope.young=1e5"))
    assert twin.truth().channel.kind == "trapezoid"
    assert twin.params.rope.young == 1e5
    same = create_backend(_args("--channel", "trapezoid", "--seed", "3"))
    assert np.array_equal(same.truth().pose.x, twin.truth().pose.x)


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (("--twin-param", "rope.youngs=1"), "unknown twin parameter"),
        (("--twin-param", "rope.young"), "KEY=VALUE"),
        (("--twin-param", "rope.young=stiff"), "not a number"),
        (("--record", "run.avi"), ".mp4 or .gif"),
        (("--record", "/no/such/dir/run.mp4"), "does not exist"),
    ],
)
def test_bad_twin_flags_give_one_line_errors(argv: tuple[str, ...], message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        create_backend(_args(*argv))


def test_viewer_without_a_display_is_a_clear_error(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    with pytest.raises(ConfigError, match="needs a display"):
        create_backend(_args("--viewer"))


def test_record_writes_a_video_of_the_run(tmp_path) -> None:
    out = tmp_path / "run.gif"
    twin = create_backend(_args("--record", str(out), "--seed", "1"))
    run_motion(twin, MoveTo(Pose(0.0, 0.0, 0.1, 0.0), speed=0.25))
    twin.close()
    import imageio.v3 as iio

    frames = iio.imread(out, index=None)
    assert len(frames) >= 10  # 10 frames per simulated second over about 2 s
    assert frames[0].shape[-1] in (3, 4)
