"""The geometry floor: the paper's channels as data, poses, and the arc-length walk of paths."""

from __future__ import annotations

import math

import numpy as np
import pytest

from bt_gasket.geometry import INCH, GasketSpec, Pose2D, channel_def
from bt_gasket.geometry.frames import wrap_angle
from bt_gasket.geometry.paths import Polyline, covered, cumulative_length, resample


@pytest.mark.parametrize("kind", ["straight", "curved", "trapezoid"])
def test_every_channel_is_as_long_as_the_gasket(kind: str) -> None:
    # The rope is cut to the channel length (26.5 in); a closed channel's ends meet.
    assert channel_def(kind).length == pytest.approx(GasketSpec().length, rel=2e-3)


def test_trapezoid_sides_are_the_papers() -> None:
    ch = channel_def("trapezoid")
    sides = [(b - a) * ch.length / INCH for a, b in ch.side_bounds()]
    assert sides == pytest.approx([10.0, 4.5, 7.5, 4.5], abs=1e-6)
    assert ch.side_names == ("long", "medium", "short", "medium")


def test_curved_channel_is_a_quarter_arc_of_the_mean_radius() -> None:
    ch = channel_def("curved")
    radius = (32.4 + 35.1) / 4 * INCH
    chord = np.linalg.norm(ch.point_at(1.0) - ch.point_at(0.0))
    assert chord == pytest.approx(2 * radius * math.sin(math.pi / 4), rel=1e-6)
    assert ch.body_width == pytest.approx(1.35 * INCH)


def test_point_at_follows_the_pose() -> None:
    ch = channel_def("straight")
    pose = Pose2D(0.1, -0.05, math.pi / 2)
    start = ch.point_at(0.0, pose)
    # Yaw 90 deg turns the channel's -x end to -y.
    assert start == pytest.approx([0.1, -0.05 - ch.length / 2], abs=1e-9)
    assert pose.inverse_apply(pose.apply(ch.vertices)) == pytest.approx(ch.vertices)


def test_closed_channel_wraps_and_open_channel_clamps() -> None:
    trap, straight = channel_def("trapezoid"), channel_def("straight")
    assert trap.point_at(1.25) == pytest.approx(trap.point_at(0.25))
    assert straight.point_at(1.5) == pytest.approx(straight.point_at(1.0))


def test_outline_encloses_the_centreline() -> None:
    import cv2

    for kind in ("straight", "curved", "trapezoid"):
        ch = channel_def(kind)
        rings = ch.outline()
        outer = rings[0].astype(np.float32)
        for p in ch.point_at(np.linspace(0.01, 0.99, 25)):
            assert cv2.pointPolygonTest(outer, (float(p[0]), float(p[1])), False) >= 0


def test_unknown_kind_names_the_allowed_values() -> None:
    with pytest.raises(ValueError, match="curved"):
        channel_def("oval")


# --- paths: the one arc-length walk ------------------------------------------------------


def test_resample_walks_a_known_polyline_by_arc_length() -> None:
    ell = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]])  # 2 m long, corner at 1 m
    assert resample(ell, 5) == pytest.approx(
        np.array([[0, 0], [0.5, 0], [1, 0], [1, 0.5], [1, 1]]))
    # closed: the loop of a unit square, start not repeated
    square = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    assert resample(square, 8, closed=True) == pytest.approx(
        np.array([[0, 0], [0.5, 0], [1, 0], [1, 0.5], [1, 1], [0.5, 1], [0, 1], [0, 0.5]]))
    # by spacing: the fewest points at most 0.3 m apart, ends kept (2 / 0.3 -> 7 gaps)
    spaced = resample(ell, spacing=0.3)
    assert len(spaced) == 8 and spaced[0] == pytest.approx([0, 0])
    assert spaced[1] == pytest.approx([2 / 7, 0]) and spaced[-1] == pytest.approx([1, 1])
    assert resample(np.zeros((3, 2)), spacing=0.1) == pytest.approx(np.zeros((1, 2)))
    # to a length past the end: the last segment goes on straight
    assert resample(ell, 3, length=3.0) == pytest.approx(np.array([[0, 0], [1, 0.5], [1, 2]]))
    assert cumulative_length(ell) == pytest.approx([0.0, 1.0, 2.0])
    with pytest.raises(ValueError, match="n or spacing"):
        resample(ell)


def test_polyline_nearest_on_a_known_segment_and_at_the_ends() -> None:
    line = Polyline(np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 1.0]]))
    assert line.nearest(np.array([0.5, 0.3])) == pytest.approx((0.5 / 3, 0.3))
    assert line.nearest(np.array([2.5, 0.5])) == pytest.approx((2.5 / 3, 0.5))
    assert line.nearest(np.array([-1.0, 0.0])) == pytest.approx((0.0, 1.0))
    assert line.point(0.5) == pytest.approx([1.5, 0.0])
    assert line.point(2.0) == pytest.approx([2.0, 1.0])  # open: clamped
    loop = Polyline(np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]), closed=True)
    assert loop.length == pytest.approx(4.0)
    assert loop.point(1.125) == pytest.approx(loop.point(0.125))  # closed: wraps
    assert loop.nearest(np.array([-0.2, 0.5])) == pytest.approx((3.5 / 4, 0.2))


@pytest.mark.parametrize("kind", ["straight", "curved", "trapezoid"])
def test_kdtree_nearest_many_is_bit_identical_to_projecting_onto_every_segment(kind: str) -> None:
    ch = channel_def(kind)
    line = Polyline(ch.sample(400, Pose2D(0.1, 0.05, 0.3)), closed=ch.closed)
    rng = np.random.default_rng(7)
    queries = np.vstack([
        rng.normal(0.0, 0.2, (400, 2)),  # near and far, inside and outside
        line.vertices[rng.integers(0, len(line.vertices), 100)],  # exactly on vertices
        line.vertices[rng.integers(0, len(line.vertices), 100)] + rng.normal(0, 0.002, (100, 2)),
        rng.normal(0.0, 3.0, (50, 2)),  # far beyond the tree's neighbourhood bound
    ])
    u, dist = line.nearest_many(queries)
    exact = [line.nearest(q) for q in queries]  # one point: every segment
    assert [(float(a), float(b)) for a, b in zip(u, dist, strict=True)] == exact
    # and the answer is the true nearest point: no vertex of a dense resampling is nearer
    dense = resample(line.points, 4000)  # 0.17 mm apart
    brute = np.min(np.linalg.norm(dense[None] - queries[:, None], axis=2), axis=1)
    assert np.all(dist <= brute + 1e-12)
    assert np.all(brute - dist < 1e-4)


def test_covered_needs_the_span_around_the_point() -> None:
    channel = Polyline(np.array([[0.0, 0.0], [1.0, 0.0]]))
    along = Polyline(np.array([[0.2, 0.003], [0.8, 0.003]]))
    crossing = Polyline(np.array([[0.5, -0.3], [0.5, 0.3]]))
    assert covered(channel, along, 0.5, tolerance=0.005, span=0.05)
    assert covered(channel, crossing, 0.5, tolerance=0.005)
    assert not covered(channel, crossing, 0.5, tolerance=0.005, span=0.05)
    assert not covered(channel, along, 0.1, tolerance=0.005)


def test_wrap_angle_and_the_moved_types_keep_their_old_import_paths() -> None:
    from bt_gasket.backends import base
    from bt_gasket.geometry import camera, channels, frames, workspace

    assert wrap_angle(3 * math.pi / 2) == pytest.approx(-math.pi / 2)
    assert wrap_angle(-math.pi) == pytest.approx(-math.pi)
    assert wrap_angle(math.pi) == pytest.approx(-math.pi)  # [-pi, pi)
    assert wrap_angle(0.25) == pytest.approx(0.25)
    # the backend protocol still speaks the same types, now defined in geometry
    assert base.Pose is frames.Pose and base.Workspace is workspace.Workspace
    assert base.CameraModel is camera.CameraModel and base.Frame is camera.Frame
    assert channels.Pose2D is frames.Pose2D


def test_channel_kinds_have_one_source() -> None:
    from bt_gasket.geometry.channel_registry import names
    from bt_gasket.geometry.channels import CHANNEL_KINDS

    assert names()[:3] == CHANNEL_KINDS  # the registry: the built-ins, then the user's files
    assert all(channel_def(kind).kind == kind for kind in CHANNEL_KINDS)
