"""The rim check on a curved channel whose far end runs away from the front camera (issue 16).

The fixture is the final look of Binary+ curved seed 419 (twin, UR5 arm): the twin's ground
truth has the rope seated all along (insertion 1.0, its top at most 0.4 mm above the rim),
yet main's check called s=0.86-0.89 proud. There the channel is foreshortened into a few
pixel rows, and the seated rope further along images above the near samples' rim probe. The
check must call nothing proud there, and must still find a stretch that does stand proud
(painted into the same front image where a rope 1-3 mm above the rim would show), reporting
the length it tested.
"""

from __future__ import annotations

import math
from pathlib import Path

import cv2
import numpy as np
import pytest

from bt_gasket.blackboard import ChannelEstimate
from bt_gasket.evaluation.vision import (
    MIN_SECTION,
    SAMPLES,
    ChannelLine,
    channel_length,
    channel_line,
    raised_samples,
    raised_sections,
    score_frames,
)
from bt_gasket.geometry import Pose2D, channel_def
from bt_gasket.geometry.camera import Frame
from bt_gasket.perception.calibration import load_camera
from bt_gasket.perception.synthetic import overhead_camera

FIXTURE = Path(__file__).parent / "fixtures" / "rim"
STEM = "curved_bp419"


def frame(name: str) -> Frame:
    bgr = cv2.imread(str(FIXTURE / f"{STEM}_{name}.png"), cv2.IMREAD_COLOR)
    assert bgr is not None
    return Frame(cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB),
                 load_camera(FIXTURE / f"{STEM}_{name}.camera.yaml"), name=name)


@pytest.fixture(scope="module")
def case() -> tuple[Frame, Frame, ChannelEstimate]:
    estimate = ChannelEstimate.model_validate_json(
        (FIXTURE / f"{STEM}.channel.json").read_text())
    return frame("overhead"), frame("front"), estimate


def paint_proud(front: Frame, estimate: ChannelEstimate, s: tuple[float, float],
                heights: tuple[float, float] = (0.001, 0.003)) -> Frame:
    """The front image with the rope standing `heights` above the rim over `s` (fractions):
    that band over the centreline painted the colour of the gasket's own pixels."""
    line = channel_line(estimate)
    image = front.image.copy()
    white = np.median(front.image.reshape(-1, 3)[front.image.reshape(-1, 3).min(axis=1) > 200],
                      axis=0).astype(np.uint8)
    n = len(line.points)
    inside = np.flatnonzero((np.linspace(0, 1, n) >= s[0]) & (np.linspace(0, 1, n) <= s[1]))
    dense = np.linspace(inside[0], inside[-1], 20 * len(inside))
    xy = np.column_stack([np.interp(dense, np.arange(n), line.points[:, k]) for k in (0, 1)])
    for dz in np.linspace(*heights, 8):
        px = front.camera.world_to_pixel(np.column_stack([xy, np.full(len(xy), line.rim + dz)]))
        for u, v in np.round(px).astype(int):
            image[v - 1:v + 2, u - 1:u + 2] = white
    return Frame(image, front.camera, name="front")


def test_a_seated_rope_on_the_foreshortened_far_end_is_not_proud(case) -> None:
    overhead, front, estimate = case
    assert raised_sections(overhead, front, estimate) == []
    score = score_frames(overhead, front, "curved", estimate)
    assert score.insertion is not None and score.insertion >= 0.98  # truth: 1.0


def test_a_stretch_standing_proud_is_still_found_with_the_length_it_was_tested_on(case) -> None:
    overhead, front, estimate = case
    proud = (0.70, 0.76)  # the oblique part, before the far end: about 40 mm
    sections = raised_sections(overhead, paint_proud(front, estimate, proud), estimate)
    assert len(sections) == 1
    a, b = sections[0]
    assert a == pytest.approx(proud[0], abs=0.02) and b == pytest.approx(proud[1], abs=0.02)
    length = channel_length(channel_line(estimate))
    assert (b - a) * length == pytest.approx((proud[1] - proud[0]) * length, abs=0.008)


def test_a_proud_stretch_just_over_the_minimum_is_reported_at_least_that_long(case) -> None:
    overhead, front, estimate = case
    length = channel_length(channel_line(estimate))
    span = 1.2 * MIN_SECTION / length
    sections = raised_sections(overhead, paint_proud(front, estimate, (0.30, 0.30 + span)),
                               estimate)
    assert len(sections) == 1
    a, b = sections[0]
    assert (b - a) * length >= MIN_SECTION


def probes_hidden(kind: str, pose: Pose2D) -> tuple[np.ndarray, np.ndarray]:
    """Per sample of a seated channel: is its probe hidden (ambiguous) in the fixture's front
    camera, with every front pixel gasket-white and the overhead seeing gasket along the
    groove only? Also the samples' unit tangents."""
    ch = channel_def(kind)
    line = ChannelLine(ch.sample(SAMPLES, pose), ch.height, ch.inner_width, ch.closed)
    overhead_cam = overhead_camera()
    px = overhead_cam.world_to_pixel(np.column_stack([line.points,
                                                      np.full(len(line.points), ch.height)]))
    canvas = np.zeros((overhead_cam.height, overhead_cam.width), np.uint8)
    width = max(1, round(ch.inner_width / overhead_cam.metres_per_pixel))
    cv2.polylines(canvas, [np.round(px).astype(np.int32)], ch.closed, 1, thickness=width)
    overhead = canvas.astype(bool)
    front = Frame(np.zeros((480, 640, 3), np.uint8),
                  load_camera(FIXTURE / f"{STEM}_front.camera.yaml"), name="front")
    white = np.ones((480, 640), bool)
    raised, ambiguous = raised_samples(white, front, line, overhead,
                                       Frame(np.zeros((*overhead.shape, 3), np.uint8),
                                             overhead_cam), white)
    assert raised[~ambiguous].all()  # white everywhere: what can be judged reads proud
    tangent = np.gradient(line.points, axis=0)
    return ambiguous, tangent / np.linalg.norm(tangent, axis=1, keepdims=True)


def test_looking_along_a_groove_hides_its_rim_probes_but_across_one_nothing_is_hidden() -> None:
    along, _ = probes_hidden("straight", Pose2D(0.0, 0.0, math.pi / 2))
    across, _ = probes_hidden("straight", Pose2D(0.0, 0.0, 0.0))
    assert along.mean() > 0.5 and not across.any()


@pytest.mark.xfail(strict=True, reason="known: _background_gasket follows the ray through the "
                   "island, so the far side's rope makes the near side's rim unjudgeable "
                   "(issue 13)")
def test_a_closed_channel_side_across_the_view_is_judged() -> None:
    # the camera looks along -y: the trapezoid's legs run within 16 degrees of its line of
    # sight and may hide their probes; its two sides across the view must stay judged
    hidden, tangent = probes_hidden("trapezoid", Pose2D(0.0, 0.0, 0.0))
    across_view = np.abs(tangent[:, 1]) < 0.5
    assert across_view.sum() > 40 and not hidden[across_view].any()
