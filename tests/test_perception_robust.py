"""Perception of channels the project does not ship: random definitions rendered by the twin.

Open paths of mixed arcs and closed polygons of 3 to 6 filleted sides are drawn from random
definitions, registered, built by the twin and rendered by its overhead camera; perception
must classify each among the whole registered set and locate it within 3 mm and 1 degree, and
refuse, naming why, when the shape in view is not among the templates it is given.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from bt_gasket.backends.mujoco import MujocoBackend
from bt_gasket.errors import PerceptionError
from bt_gasket.geometry import channel_registry as registry
from bt_gasket.geometry.channel_files import random_channel
from bt_gasket.perception import detect_channel, perceive_scene
from bt_gasket.perception.templates import template_of

pytestmark = pytest.mark.twin
SHAPES = [("open_a", False, 0), ("open_b", False, 0), ("tri", True, 3), ("quad", True, 4),
          ("penta", True, 5), ("hexa", True, 6)]


@pytest.fixture(scope="module")
def scenes():
    """Each generated shape registered (all at once: classification sees every one) and its
    overhead frame and truth, from a twin that builds the definition."""
    registry._reset()
    rng = np.random.default_rng(18)
    defs = [registry.register(random_channel(rng, name, closed, n))
            for name, closed, n in SHAPES]
    out = {}
    for seed, d in enumerate(defs):
        with MujocoBackend(d.kind, seed=seed, settle=False) as twin:
            out[d.kind] = (twin.capture("overhead"), twin.truth())
    yield out
    registry._reset()


@pytest.mark.parametrize("name", [s[0] for s in SHAPES])
def test_generated_shapes_are_classified_and_located(scenes, name: str) -> None:
    frame, truth = scenes[name]
    assert truth.channel.kind == name
    result = perceive_scene(frame, what="channel")
    assert result.errors == ()
    est = result.channel.estimate
    assert est.kind == name  # among the built-in three and all six generated shapes
    assert math.hypot(est.pose.x - truth.pose.x, est.pose.y - truth.pose.y) < 0.003
    assert math.degrees(abs(math.remainder(est.pose.yaw - truth.pose.yaw, 2 * math.pi))) < 1.0
    if truth.channel.closed:
        assert len(est.corners) == len(truth.channel.corners)
        true_corners = truth.channel.point_at(np.array(truth.channel.corner_fractions()),
                                              truth.pose)
        assert np.linalg.norm(est.corners - true_corners, axis=1).max() < 0.004


def test_a_shape_outside_the_templates_is_refused_with_the_reason(scenes) -> None:
    frame, _ = scenes["penta"]
    with pytest.raises(PerceptionError, match="no channel matched a template"):
        detect_channel(frame, templates=[template_of("straight"), template_of("open_a")])


@pytest.mark.parametrize("name", [s[0] for s in SHAPES])
def test_the_whole_gasket_cut_for_a_generated_shape_is_found(scenes, name: str) -> None:
    """The gasket is cut to the channel's length (a filleted triangle's is 18 % shorter than
    the paper's 26.5 in): read against the paper's, a whole rope was refused as hidden."""
    frame, truth = scenes[name]
    result = perceive_scene(frame)
    assert result.errors == ()
    est = result.gasket.estimate
    rope = truth.vertices[:, :2]
    true_length = float(np.linalg.norm(np.diff(rope, axis=0), axis=1).sum())
    assert abs(est.length - true_length) < 0.03 * true_length
    ends = rope[[0, -1]]
    assert min(np.linalg.norm(est.endpoints - ends, axis=1).max(),
               np.linalg.norm(est.endpoints - ends[::-1], axis=1).max()) < 0.015


def test_a_nearly_symmetric_s_bend_is_not_fitted_half_turned() -> None:
    """examples/my_channel.yaml's S-bend ends in straights of 150 and 156.6 mm: turned half
    round it overlaps its image as well as the right way (0.890 against 0.888) and is 4 mm
    off, so both ways are fitted and the pixels where they differ decide."""
    path = str(Path(__file__).resolve().parent.parent / "examples" / "my_channel.yaml")
    assert template_of(registry.get(path).kind).half_turn_near
    for seed in range(6):
        with MujocoBackend(path, seed=seed, settle=False) as twin:
            frame, truth = twin.capture("overhead"), twin.truth()
        est = perceive_scene(frame, what="channel").channel.estimate
        assert math.hypot(est.pose.x - truth.pose.x, est.pose.y - truth.pose.y) < 0.0015, seed
        assert math.degrees(abs(math.remainder(est.pose.yaw - truth.pose.yaw, 2 * math.pi))) < 1
    registry._reset()


def test_a_photo_like_s_bend_is_fitted_the_right_way_round() -> None:
    """Blurred, noisy, warm, vignetted, 80 % size and JPEG 40: on the mask the two half
    turns' difference (one to two pixels at each end) drowned, and 16 of 40 such frames of
    twin seeds 0-7 were fitted half turned (3.5 mm, 180 degrees off). The grey levels where
    the turns differ decide it; here three draws of seeds 0, 2 and 4 (each was wrong before)."""
    from bt_gasket.bench.perception import photo_like

    path = str(Path(__file__).resolve().parent.parent / "examples" / "my_channel.yaml")
    kind = registry.get(path).kind
    for seed in (0, 2, 4):
        with MujocoBackend(path, seed=seed, settle=False) as twin:
            frame, truth = twin.capture("overhead"), twin.truth()
        for draw in range(3):
            result = perceive_scene(photo_like(frame, np.random.default_rng(1000 * seed + draw)),
                                    what="channel")
            assert result.errors == (), (seed, draw)
            est = result.channel.estimate
            assert est.kind == kind
            assert math.hypot(est.pose.x - truth.pose.x, est.pose.y - truth.pose.y) < 0.0015
            assert math.degrees(abs(math.remainder(est.pose.yaw - truth.pose.yaw,
                                                   2 * math.pi))) < 1
    registry._reset()


def test_a_coloured_s_bend_through_jpeg_keeps_its_edge_evidence() -> None:
    """A blue, red or orange body through JPEG 40: chroma subsampling turns its whole edge
    into "other" pixels, and masked out as occluders they left 62 of some 4000 pixels where
    the two half turns differ, and twin seed 12 was fitted half turned. An opening keeps the
    thin blended band in (as the self-check does); too little evidence is refused."""
    from bt_gasket.bench import perception as bench

    path = str(Path(__file__).resolve().parent.parent / "examples" / "my_channel.yaml")
    kind = registry.get(path).kind
    scene = bench.Scene(kind, 12, bench._render(path, 12))
    frame = bench._with_image(scene.frame, bench.jpeg(scene.images["coloured"], 40))
    result = perceive_scene(frame, what="channel")
    assert result.errors == ()
    row = bench._score(scene, frame, result)
    assert not row["channel_wrong"] and row["position_mm"] < 1.0, row
    registry._reset()


def test_a_half_turned_symmetric_shape_is_the_same_channel() -> None:
    """A rounded rectangle turned half round about its middle covers the same ground, so the
    bench scores it against the nearer of the two poses; the S-bend turned half round is
    3.3 mm off at its ends and is scored against its own pose only."""
    from bt_gasket.bench.perception import pose_error
    from bt_gasket.geometry import Pose2D

    root = Path(__file__).resolve().parent.parent / "examples"
    truth = Pose2D(0.02, -0.03, 0.4)
    rect = template_of(registry.get(str(root / "rounded_rectangle.yaml")).kind)
    s_bend = template_of(registry.get(str(root / "my_channel.yaml")).kind)
    assert rect.half_turn_symmetric and not s_bend.half_turn_symmetric
    turned = rect.half_turned(truth)
    outline = rect.rings(truth)[0]
    moved = rect.rings(turned)[0]
    gap = np.min(np.linalg.norm(moved[:, None] - outline[None], axis=2), axis=1)
    assert gap.max() < 0.002  # the same ground, to the outline's sampling
    assert pose_error(rect, turned, truth) == pytest.approx((0.0, 0.0), abs=1e-6)
    _, yaw = pose_error(s_bend, s_bend.half_turned(truth), truth)
    assert yaw == pytest.approx(180.0, abs=1e-6)
    registry._reset()


def test_a_nearly_square_footprint_is_turned_wider_than_its_box() -> None:
    """A near-equilateral triangle's footprint box is nearly square (214 x 208 mm), so the
    observed box may lie along another side than the template's: the box's quarter turns
    were a third of a turn out (overlap 0.66) and the frame was refused as a camera mismatch.
    The definitions are the bench's generated shapes of --seed 999, triangle at twin seed
    200999."""
    registry._reset()
    rng = np.random.default_rng(999 + 18)
    defs = [registry.register(random_channel(rng, f"wide_{name}", closed, n))
            for name, closed, n in SHAPES]
    tri = defs[2]
    assert template_of(tri.kind).width / template_of(tri.kind).length > 0.95
    with MujocoBackend(tri.kind, seed=200_999, settle=False) as twin:
        frame, truth = twin.capture("overhead"), twin.truth()
    result = perceive_scene(frame, what="channel")
    registry._reset()
    assert result.errors == ()
    est = result.channel.estimate
    assert est.kind == tri.kind
    assert math.hypot(est.pose.x - truth.pose.x, est.pose.y - truth.pose.y) < 0.003
    assert math.degrees(abs(math.remainder(est.pose.yaw - truth.pose.yaw, 2 * math.pi))) < 1.0
