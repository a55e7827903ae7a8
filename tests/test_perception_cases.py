"""The fifth stop's held-out wrong answers and false refusals, each as a regression case.

Twin scenes the fifth-stop bench got wrong (its held-out seeds, now development cases):
under a low side light the rope's white region was only its lit half, so the gasket ran
3.07 mm off; from a raised camera with its own model one rope end was traced 17 mm short;
a rope lying against a landmark disc joined it to the rope's blended edge pixels, so a
matching camera was refused as moved; the generated triangle of `--seed 1000` in blue was
fitted a third of a turn out (refused as a camera mismatch), and its rope ending beside a
disc was refused as hidden.
"""

from __future__ import annotations

import numpy as np
import pytest

from bt_gasket.bench import perception as bench
from bt_gasket.geometry import channel_registry as registry
from bt_gasket.geometry.channel_files import random_channel
from bt_gasket.perception import perceive_scene

pytestmark = pytest.mark.twin


@pytest.fixture(scope="module")
def scenes() -> dict[str, bench.Scene]:
    return {f"{kind}_{seed}": bench.Scene(kind, seed, bench._render(kind, seed))
            for kind, seed in (("trapezoid", 201006), ("trapezoid", 201005),
                               ("straight", 1014), ("trapezoid", 200001))}


def test_a_half_shaded_rope_is_found_along_its_middle(scenes) -> None:
    scene = scenes["trapezoid_201006"]
    frame = scene.variant("side")
    result = perceive_scene(frame)
    row = bench._score(scene, frame, result)
    assert result.errors == ()
    assert row["gasket_mean_mm"] < 2.0 and row["endpoint_mm"] < 5.0, row
    assert not row["gasket_wrong"] and not row["channel_wrong"]


def test_a_rope_end_near_45_degrees_is_traced_to_its_tip(scenes) -> None:
    scene = scenes["trapezoid_201005"]
    for frame in (scene.frame, scene.moved("raised", True)):
        result = perceive_scene(frame)
        row = bench._score(scene, frame, result)
        assert result.errors == ()
        assert row["endpoint_mm"] < 5.0 and 0.98 < row["gasket_length_ratio"] < 1.02, row


@pytest.mark.parametrize("move", ["raised", "shifted", "tilted"])
def test_a_rope_against_a_landmark_does_not_move_the_camera(scenes, move: str) -> None:
    scene = scenes["straight_1014"]
    matching = perceive_scene(scene.moved(move, True))
    assert all(r.ok for r in matching.landmarks), [r.summary() for r in matching.landmarks]
    assert matching.channel is not None, matching.errors
    row = bench._score(scene, scene.moved(move, True), matching)
    assert row["position_mm"] < 3.0 and row["yaw_deg"] < 1.0
    stale = perceive_scene(scene.moved(move, False))
    assert stale.error is not None and stale.error.code == "camera_mismatch"


def test_a_black_box_against_the_body_gives_no_wrong_answer(scenes) -> None:
    """Dark on dark, 2 mm over the body's edge (beyond the issue): what robust_refine's
    margins leave of the box pulled the second draw's trapezoid 3.5 mm off; the box's blob
    is now left out of one more refinement."""
    scene = scenes["trapezoid_200001"]
    rng = np.random.default_rng(200001)
    found = 0
    for _ in range(3):
        frame = bench._touching(scene, rng)
        result = perceive_scene(frame, what="channel")
        row = bench._score(scene, frame, result)
        if result.channel is not None:
            found += 1
            assert not row["channel_wrong"], row
    assert found == 3


@pytest.fixture(scope="module")
def triangle() -> dict[int, bench.Scene]:
    """The bench's generated shapes of --seed 1000, all registered; the triangle's scenes."""
    registry._reset()
    rng = np.random.default_rng(1000 + 18)
    for name, closed, sides in bench.SHAPES:
        registry.register(random_channel(rng, name, closed, sides))
    yield {seed: bench.Scene("gen_tri", seed, bench._render("gen_tri", seed))
           for seed in (201000, 201001)}
    registry._reset()


def test_a_coloured_near_equilateral_triangle_is_not_fitted_a_third_out(triangle) -> None:
    scene = triangle[201001]
    frame = scene.variant("coloured")
    result = perceive_scene(frame)
    assert result.errors == ()
    row = bench._score(scene, frame, result)
    assert row["kind_ok"] and row["position_mm"] < 1.5 and row["yaw_deg"] < 0.5, row


@pytest.mark.parametrize("move", ["raised", "shifted"])
def test_a_rope_end_beside_a_landmark_is_not_hidden(triangle, move: str) -> None:
    scene = triangle[201000]
    frame = scene.moved(move, True)
    result = perceive_scene(frame)
    assert result.errors == ()
    row = bench._score(scene, frame, result)
    assert not row["gasket_wrong"] and row["endpoint_mm"] < 5.0, row
