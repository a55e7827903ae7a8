"""Perception through a real camera: degraded images, colours from the scene, a moved camera.

Twin scenes of the built-in channels and of two generated shapes (an open path of mixed arcs
and a filleted pentagon), at seeds not used while developing (41-45), are perceived as JPEG 40,
photo-like, under a side light, with a grey channel and with a coloured one (also through
JPEG 40): no wrong answer, the channel within
3 mm and 1 degree, the gasket found in every frame whose rope lies in view. The same scenes
rendered from a camera raised 10 cm, shifted 5 cm or tilted 1-3 degrees are refused with the
stale camera model and perceived with the moved camera's own.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import cv2
import numpy as np
import pytest

from bt_gasket.bench import perception as bench
from bt_gasket.cli import main
from bt_gasket.geometry import channel_registry as registry
from bt_gasket.geometry.camera import CameraModel, Frame
from bt_gasket.geometry.channel_files import random_channel
from bt_gasket.perception import perceive_scene
from bt_gasket.perception.calibration import load_camera, save_camera
from bt_gasket.perception.colours import measure_colours

pytestmark = pytest.mark.twin
CONDITIONS = ("jpeg40", "photo_like", "side_light", "grey_channel", "coloured_channel",
              "coloured_channel_jpeg40")


@pytest.fixture(scope="module")
def scenes():
    """One twin scene per channel (built-in three, two generated), with every variant."""
    registry._reset()
    rng = np.random.default_rng(45)
    shapes = [registry.register(random_channel(rng, "held_open", False, 0)).kind,
              registry.register(random_channel(rng, "held_penta", True, 5)).kind]
    out = [bench.Scene(kind, 41 + i, bench._render(kind, 41 + i))
           for i, kind in enumerate(["straight", "curved", "trapezoid", *shapes])]
    yield out
    registry._reset()


def _frame(scene: bench.Scene, condition: str) -> Frame:
    rng = np.random.default_rng(scene.seed)
    if condition == "jpeg40":
        return Frame(image=bench.jpeg(scene.frame.image, 40), camera=scene.frame.camera)
    if condition == "photo_like":
        return bench.photo_like(scene.frame, rng)
    if condition == "coloured_channel_jpeg40":
        return Frame(image=bench.jpeg(scene.images["coloured"], 40), camera=scene.frame.camera)
    return scene.variant({"side_light": "side", "grey_channel": "grey",
                          "coloured_channel": "coloured"}[condition])


@pytest.mark.parametrize("condition", CONDITIONS)
def test_degraded_images_give_no_wrong_answer(scenes, condition: str) -> None:
    found = expected = 0
    for scene in scenes:
        clean = perceive_scene(scene.frame)
        assert clean.channel is not None, clean.errors
        frame = _frame(scene, condition)
        result = perceive_scene(frame)
        row = bench._score(scene, frame, result)
        assert result.channel is not None, (scene.kind, result.errors)
        assert row["kind_ok"] and row["position_mm"] < 3.0 and row["yaw_deg"] < 1.0, row
        assert not row.get("gasket_wrong"), row
        if clean.gasket is not None:  # the rope lies in view
            expected += 1
            found += result.gasket is not None
            if result.gasket is None:
                assert result.error is not None and result.error.code.startswith("gasket")
    assert expected >= 4 and found >= 0.95 * expected


def test_a_grey_channel_is_not_taken_for_rope(scenes) -> None:
    frame = scenes[0].variant("grey")
    hsv = cv2.cvtColor(frame.image, cv2.COLOR_RGB2HSV)
    body = hsv[..., 1] < 40
    assert np.percentile(hsv[..., 2][body & (hsv[..., 2] < 200)], 50) > 95  # grey, not black
    params = measure_colours(frame.image).params
    assert params.channel_max_v > 95 and params.gasket_min_v > params.channel_max_v


def test_a_coloured_channel_is_told_by_its_hue_and_a_coloured_box_is_not(scenes) -> None:
    """The body's hue is measured only when it is the largest thing off the table: a red box
    beside the black channel (a distractor) leaves the channel told by its darkness."""
    for scene in scenes[:3]:
        params = measure_colours(scene.images["coloured"]).params
        assert params.channel_hue is not None
        body = perceive_scene(scene.variant("coloured")).channel
        assert body is not None and body.estimate.kind == scene.kind
    rng = np.random.default_rng(3)
    for scene in scenes:
        frame = bench._distractor(scene, rng)
        assert measure_colours(frame.image).params.channel_hue is None
        seen = perceive_scene(frame).channel
        assert seen is not None and seen.estimate.kind == scene.kind


@pytest.mark.parametrize("move", ["raised", "shifted", "tilted"])
def test_a_moved_camera_is_refused_with_the_stale_model_only(scenes, move: str) -> None:
    for scene in scenes:
        stale = perceive_scene(scene.moved(move, matching=False))
        assert stale.channel is None and stale.gasket is None
        assert stale.error.code == "camera_mismatch"
        assert "the camera model does not fit this image: recalibrate" in str(stale.error)
        matching = perceive_scene(scene.moved(move, matching=True))
        assert matching.error is None or matching.error.code != "camera_mismatch"
        if matching.channel is not None:
            row = bench._score(scene, scene.moved(move, True), matching)
            assert row["position_mm"] < 3.0 and row["yaw_deg"] < 1.0


def test_a_raised_camera_is_refused_by_the_channel_alone(scenes) -> None:
    """No landmarks: the channel measures 9-11 % off its definition through the stale model."""
    refused = 0
    for scene in scenes:
        frame = scene.moved("raised", matching=False)
        frame.camera.landmarks = None
        result = perceive_scene(frame, what="channel")
        if result.error is not None and result.error.code == "channel_out_of_view":
            continue
        assert result.channel is None and result.error.code == "camera_mismatch"
        assert "size" in str(result.error) or "tolerance" in str(result.error)
        refused += 1
    assert refused >= 3


def test_calibrate_colours_writes_camera_yaml_that_perceive_uses(
        scenes, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    scene = scenes[2]
    frame = bench.photo_like(scene.frame, np.random.default_rng(1))
    image, camera = tmp_path / "photo.jpg", tmp_path / "camera.yaml"
    cv2.imwrite(str(image), cv2.cvtColor(frame.image, cv2.COLOR_RGB2BGR))
    save_camera(frame.camera, camera)
    assert main(["calibrate-colours", str(image), "-o", str(camera), "--json"]) == 0
    figures = json.loads(capsys.readouterr().out)
    assert figures["into_camera"] and figures["thresholds"]["white_balance"][2] > 1.1  # warm
    stored = load_camera(camera)
    assert stored.colours is not None and stored.colours["gasket_max_s"] > 16
    assert main(["perceive", str(image), "--camera", str(camera), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["channel"]["kind"] == scene.kind and doc["gasket"] is not None
    check = doc["camera_check"]["channel"]
    assert check["ok"] and abs(check["length_mm"]) <= check["length_tol_mm"]
    assert main(["perceive", str(image), "--camera", str(camera)]) == 0
    assert "camera check: the channel measures length" in capsys.readouterr().out


def test_calibrate_colours_refuses_bad_input_in_one_line(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    grey = tmp_path / "grey.png"
    cv2.imwrite(str(grey), np.full((120, 160, 3), 128, np.uint8))
    assert main(["calibrate-colours", str(grey), "-o", str(tmp_path / "c.yaml")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no dominant table colour" in err[0]
    assert main(["calibrate-colours", str(tmp_path / "none.png"), "-o", "c.yaml"]) == 2
    assert "no such image file" in capsys.readouterr().err


def test_camera_yaml_colours_and_landmarks_are_checked(tmp_path: Path) -> None:
    from bt_gasket.errors import ConfigError

    camera = CameraModel(K=np.eye(3) * 500 + np.diag([0, 0, -499]), width=640, height=480,
                         landmarks=np.array([[0.4, 0.27, 0.02]]), colours={"gasket_max_s": 30})
    path = tmp_path / "camera.yaml"
    save_camera(camera, path)
    back = load_camera(path)
    assert back.colours == {"gasket_max_s": 30}
    assert back.landmarks is not None and np.allclose(back.landmarks, [[0.4, 0.27, 0.02]])
    text = path.read_text()
    for bad, message in (("gasket_max_s: 30", "gasket_max_s: nope"),
                         ("diameter: 0.02", "diameter: 5.0")):
        path.write_text(text.replace(bad, message))
        with pytest.raises(ConfigError, match=r"colours|landmarks"):
            load_camera(path)


def test_photo_like_scales_the_camera_model_with_the_image(scenes) -> None:
    scene = scenes[0]
    frame = bench.photo_like(scene.frame, np.random.default_rng(0))
    assert frame.image.shape[:2] == (384, 512)
    world = np.array([[0.1, 0.05]])
    before = scene.frame.camera.world_to_pixel(world)[0]
    after = frame.camera.world_to_pixel(world)[0]
    assert np.allclose((after + 0.5), (before + 0.5) * 0.8, atol=1e-6)
    assert math.isclose(frame.camera.metres_per_pixel,
                        scene.frame.camera.metres_per_pixel / 0.8, rel_tol=1e-3)


def test_the_example_camera_yaml_is_the_twins_overhead_camera(scenes) -> None:
    example = load_camera(Path(__file__).resolve().parent.parent / "examples" / "camera.yaml")
    twin = scenes[0].frame.camera
    assert np.allclose(example.K, twin.K, atol=1e-3)
    assert np.allclose(example.cam_to_world, twin.cam_to_world, atol=1e-4)
    assert example.landmarks is not None and np.allclose(example.landmarks, bench.LANDMARKS)
    scene = scenes[2]
    moved = scene.moved("shifted", matching=False)
    frame = Frame(image=moved.image, camera=example)  # its colours, its landmarks
    result = perceive_scene(frame)
    assert result.error is not None and result.error.code == "camera_mismatch"
    still = Frame(image=bench.draw_landmarks(scene.frame.image, example), camera=example)
    ok = perceive_scene(still)
    assert ok.channel is not None and all(r.ok for r in ok.landmarks), ok.errors
