"""Perception on the twin's overhead renders, against the twin's ground truth.

Scenes come from the twin itself (a few seeds; the accuracy over hundreds of scenes is
`bt-gasket bench perception`), plus two committed renders so the CLI is also checked on files.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import py_trees
import pytest

from bt_gasket.backends.base import MoveTo, Pose, Status
from bt_gasket.backends.mujoco import MujocoBackend
from bt_gasket.cli import main
from bt_gasket.errors import SimulationDivergedError
from bt_gasket.geometry import Pose2D, channel_def
from bt_gasket.perception import perceive_scene

pytestmark = pytest.mark.twin
FIXTURES = Path(__file__).parent / "fixtures" / "perception"


def twin(kind: str, seed: int, **kwargs: Any) -> MujocoBackend:
    """A settled twin scene; the next seed when one diverges while settling."""
    for s in range(seed, seed + 10):
        try:
            return MujocoBackend(kind, s, **kwargs)
        except SimulationDivergedError:
            continue
    raise AssertionError(f"no {kind} scene settled from seed {seed}")


def distance_to_polyline(points: np.ndarray, line: np.ndarray) -> np.ndarray:
    a, b = line[:-1], line[1:]
    ab = b - a
    t = np.einsum("pkj,kj->pk", points[:, None] - a[None], ab) / np.einsum("kj,kj->k", ab, ab)
    nearest = a[None] + np.clip(t, 0, 1)[..., None] * ab[None]
    return np.linalg.norm(points[:, None] - nearest, axis=2).min(axis=1)


@pytest.mark.parametrize("kind", ["straight", "curved", "trapezoid"])
def test_twin_scene_meets_the_accuracy_goals(kind: str) -> None:
    with twin(kind, 21) as tw:
        frame, truth = tw.capture("overhead"), tw.truth()
    result = perceive_scene(frame)
    assert result.errors == ()
    ch, g = result.channel.estimate, result.gasket.estimate
    assert ch.kind == kind
    assert math.hypot(ch.pose.x - truth.pose.x, ch.pose.y - truth.pose.y) < 0.003
    period = math.pi if kind == "straight" else 2 * math.pi
    assert math.degrees(abs(math.remainder(ch.pose.yaw - truth.pose.yaw, period))) < 1.0
    d = distance_to_polyline(g.centreline, truth.vertices[:, :2])
    assert d.mean() < 0.003 and d.max() < 0.01
    ends = truth.vertices[[0, -1], :2]
    err = min(np.linalg.norm(g.endpoints - ends, axis=1).max(),
              np.linalg.norm(g.endpoints - ends[::-1], axis=1).max())
    assert err < 0.01


@pytest.mark.parametrize(("kind", "seated"), [("curved", True), ("trapezoid", False),
                                              ("trapezoid", True)])
def test_gasket_lying_in_the_channel_is_seen(kind: str, seated: bool) -> None:
    from bt_gasket.backends.mujoco.params import TwinParams
    from bt_gasket.backends.mujoco.sampling import along_channel

    rope = TwinParams().rope
    ch = channel_def(kind)
    pose = Pose2D(0.05, 0.0, 0.3)
    xy = along_channel(ch, pose, rope.vertices, rope.length)
    z = ch.floor_z + rope.radius if seated else ch.height + rope.radius  # in, or on the mouth
    with twin(kind, 0, channel_pose=pose, gasket_xy=xy, gasket_z=z) as tw:
        frame, truth = tw.capture("overhead"), tw.truth()
    result = perceive_scene(frame)
    est = result.channel.estimate
    assert math.hypot(est.pose.x - pose.x, est.pose.y - pose.y) < 0.003
    # closed and full, seated or on the mouth (the plastic rope keeps the laid loop there):
    # its ends meet, no ends to find
    if kind == "trapezoid":
        assert result.gasket is None and result.error.code == "gasket_loop"
    else:
        d = distance_to_polyline(result.gasket.estimate.centreline, truth.vertices[:, :2])
        assert d.mean() < 0.003


def test_the_gripper_over_the_gasket_is_reported_as_occlusion() -> None:
    with twin("straight", 5) as tw:
        mid = tw.truth().vertices[20]
        handle = tw.start(MoveTo(Pose(float(mid[0]), float(mid[1]), 0.04, 0.3), speed=0.5))
        for _ in range(1000):
            tw.advance(0.02)
            if handle.poll()[0] != Status.RUNNING:
                break
        frame = tw.capture("overhead")
    frame.in_view = ("gripper",)  # the caller moved the tool there, so it says so
    result = perceive_scene(frame)
    assert result.channel is not None and result.channel.estimate.kind == "straight"
    assert result.gasket is None
    assert result.error.code == "gasket_occluded" and "the gripper" in str(result.error)
    frame.in_view = ()  # nobody said a tool is in view: the occluder is not guessed
    unknown = perceive_scene(frame)
    assert unknown.error.code == "gasket_occluded" and "gripper" not in str(unknown.error)


def test_perceive_skill_writes_the_blackboard_in_a_tree(tmp_path: Path) -> None:
    from bt_gasket.executive import run_tree
    from bt_gasket.tree import load_tree_string

    root = load_tree_string("version: 1\nroot:\n  perceive: {what: both}\n")
    with twin("trapezoid", 3) as tw:
        result = run_tree(root, tw, time_limit=1.0)
        truth = tw.truth()
    assert result.status == "SUCCESS"
    storage = py_trees.blackboard.Blackboard.storage
    assert storage["/frame"].image.shape == (480, 640, 3)
    channel = storage["/channel"]
    assert channel.kind == "trapezoid" and len(channel.segments) == 4
    assert math.hypot(channel.pose.x - truth.pose.x, channel.pose.y - truth.pose.y) < 0.003
    assert storage["/gasket"].length == pytest.approx(0.673, rel=0.05)


def test_perceive_skill_fails_with_the_reason_and_code() -> None:
    from bt_gasket.executive import run_tree
    from bt_gasket.tree import load_tree_string

    root = load_tree_string("version: 1\nroot:\n  perceive: {}\n")
    with twin("curved", 5) as tw:
        mid = tw.truth().vertices[20]
        handle = tw.start(MoveTo(Pose(float(mid[0]), float(mid[1]), 0.04, 0.0), speed=0.5))
        for _ in range(1000):
            tw.advance(0.02)
            if handle.poll()[0] != Status.RUNNING:
                break
        result = run_tree(root, tw, time_limit=1.0)
    assert result.status == "FAILURE"
    failure = py_trees.blackboard.Blackboard.storage["/last_failure"]
    assert failure.code == "gasket_occluded" and "pieces" in failure.reason
    assert py_trees.blackboard.Blackboard.storage["/channel"].kind == "curved"


def test_perceive_command_on_a_twin_scene_and_on_its_saved_image(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    image, camera, overlay = tmp_path / "f.png", tmp_path / "c.yaml", tmp_path / "o.png"
    assert main(["perceive", "--twin", "curved", "--seed", "8", "--save-image", str(image),
                 "--save-camera", str(camera), "--json"]) == 0
    first = json.loads(capsys.readouterr().out)
    assert main(["perceive", str(image), "--camera", str(camera), "--overlay", str(overlay),
                 "--json"]) == 0
    second = json.loads(capsys.readouterr().out)
    assert second["channel"]["kind"] == "curved" and second["errors"] == []
    assert second["channel"]["pose"]["x"] == pytest.approx(first["channel"]["pose"]["x"],
                                                           abs=1e-4)
    import cv2

    drawn = cv2.imread(str(overlay))
    assert drawn.shape == (480, 640, 3)
    assert np.count_nonzero(np.abs(drawn.astype(int) - cv2.imread(str(image)).astype(int))) > 0


@pytest.mark.parametrize("name", ["trapezoid_seed7", "curved_seed11"])
def test_perceive_command_on_committed_renders(name: str, tmp_path: Path,
                                           capsys: pytest.CaptureFixture[str]) -> None:
    truth = json.loads((FIXTURES / f"{name}.truth.json").read_text())
    plan = tmp_path / "plan.json"
    plan.write_text(json.dumps({"strategy": "binary", "steps": [
        {"op": "pick_place", "gasket_s": 0.5, "channel_s": 0.5},
        {"op": "press", "channel_s": 0.25}, {"op": "slide", "from_s": 0.5, "to_s": 1.0}]}))
    rc = main(["perceive", str(FIXTURES / f"{name}.png"), "--camera",
               str(FIXTURES / f"{name}.camera.yaml"), "--plan", str(plan), "--overlay",
               str(tmp_path / "o.png"), "--json"])
    assert rc == 0
    doc = json.loads(capsys.readouterr().out)
    x, y, _ = truth["pose"]
    assert doc["channel"]["kind"] == truth["kind"]
    assert math.hypot(doc["channel"]["pose"]["x"] - x, doc["channel"]["pose"]["y"] - y) < 0.003
    d = distance_to_polyline(np.array(doc["gasket"]["centreline"]),
                             np.array(truth["gasket_vertices"])[:, :2])
    assert d.mean() < 0.003
    assert (tmp_path / "o.png").stat().st_size > 10_000


def test_perceive_command_fails_in_one_line_on_an_empty_table(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    import cv2

    image = tmp_path / "empty.png"
    cv2.imwrite(str(image), np.full((480, 640, 3), (45, 130, 40), np.uint8))  # BGR green
    rc = main(["perceive", str(image), "--camera",
               str(FIXTURES / "curved_seed11.camera.yaml"), "--json"])
    captured = capsys.readouterr()
    assert rc == 1
    doc = json.loads(captured.out)
    assert doc["channel"] is None and doc["gasket"] is None
    assert doc["codes"] == ["channel_not_found"]
    lines = captured.err.strip().splitlines()
    assert len(lines) == 2 and all(line.startswith("bt-gasket: ") for line in lines)
    assert "Traceback" not in captured.err
    small = tmp_path / "small.png"
    cv2.imwrite(str(small), np.zeros((100, 100, 3), np.uint8))
    assert main(["perceive", str(small), "--camera",
                 str(FIXTURES / "curved_seed11.camera.yaml")]) == 2
    assert "100x100" in capsys.readouterr().err


def test_bench_perception_reports_every_figure(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                               capsys: pytest.CaptureFixture[str]) -> None:
    monkeypatch.chdir(tmp_path)  # the render cache goes under ./results
    assert main(["bench", "perception", "-n", "1", "--seed", "3", "--json"]) == 0
    figures = json.loads(capsys.readouterr().out)
    clean = figures["hsv"]["clean"]["all"]
    assert clean["scenes"] == 3 and clean["classification_accuracy"] == 1.0
    assert clean["position_error_mm_max"] < 3.0 and clean["gasket_error_mm_mean"] < 3.0
    for condition in ("noise_sigma8", "brightness_+25%", "brightness_-25%", "distractor",
                      "dark_object_touching", "gripper_in_view", "jpeg40", "photo_like",
                      "side_light", "grey_channel"):
        assert figures["hsv"][condition]["all"]["gasket_wrong_answers"] == 0
        assert figures["hsv"][condition]["all"]["channel_wrong_answers"] == 0
    for move in ("raised", "shifted", "tilted"):
        stale = figures["hsv"][f"camera_{move}_stale_model"]["all"]
        assert stale["channel_found"] == 0.0 and stale["refusals"]["camera_mismatch"] == 3
        assert "camera_mismatch" not in figures["hsv"][f"camera_{move}_matching_model"][
            "all"].get("refusals", {})
    assert set(figures["shapes"]) >= {"clean", "jpeg40", "camera_tilted_stale_model"}
    assert figures["edges"]["clean"]["all"]["scenes"] == 3
    assert figures["ms_per_frame"]["cpu_mean"] > 0
    assert any((tmp_path / "results" / "perception_cache").rglob("*.npz"))


def test_segmentation_thresholds_are_settable_and_checked(tmp_path: Path,
                                                           capsys: pytest.CaptureFixture[str]
                                                           ) -> None:
    name = str(FIXTURES / "curved_seed11")
    strict = tmp_path / "strict.yaml"
    strict.write_text("gasket_min_v: 254\ngasket_max_s: 1\n")  # hardly any pixel is white now
    assert main(["perceive", f"{name}.png", "--camera", f"{name}.camera.yaml", "--json",
                 "--segmentation", str(strict)]) == 1
    assert json.loads(capsys.readouterr().out)["gasket"] is None
    bad = tmp_path / "bad.yaml"
    bad.write_text("blur: 4\n")
    assert main(["perceive", f"{name}.png", "--camera", f"{name}.camera.yaml",
                 "--segmentation", str(bad)]) == 2
    assert "odd kernel" in capsys.readouterr().err
