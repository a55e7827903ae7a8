"""The fifth stop's held-out wrong answers and false refusals, each as a regression case.

Twin scenes the fifth-stop bench got wrong (its held-out seeds, now development cases):
under a low side light the rope's white region was only its lit half, so the gasket ran
3.07 mm off; from a raised camera with its own model one rope end was traced 17 mm short;
and a rope lying against a landmark disc joined it to the rope's blended edge pixels, so a
matching camera was refused as moved.
"""

from __future__ import annotations

import pytest

from bt_gasket.bench import perception as bench
from bt_gasket.perception import perceive_scene

pytestmark = pytest.mark.twin


@pytest.fixture(scope="module")
def scenes() -> dict[str, bench.Scene]:
    return {f"{kind}_{seed}": bench.Scene(kind, seed, bench._render(kind, seed))
            for kind, seed in (("trapezoid", 201006), ("trapezoid", 201005),
                               ("straight", 1014))}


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
