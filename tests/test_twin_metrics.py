"""The outcome measures as pure functions of vertices, channel and pose."""

from __future__ import annotations

import math

import numpy as np
import pytest

from bt_gasket.evaluation import truth as metrics
from bt_gasket.geometry.channels import Pose2D, channel_def

POSE = Pose2D(0.1, -0.05, math.radians(30))
R = 0.00635


def laid(kind: str, z: float, lateral: float = 0.0, n: int = 61) -> np.ndarray:
    """A gasket along the channel centreline at height z, shifted sideways by lateral."""
    ch = channel_def(kind)
    s = np.linspace(0.0, 1.0, n, endpoint=not ch.closed)
    xy = ch.point_at(s, POSE)
    normals = np.array([[-t[1], t[0]] for t in (ch.tangent_at(float(si), POSE) for si in s)])
    xy = xy + lateral * normals
    return np.column_stack([xy, np.full(n, z)])


@pytest.mark.parametrize("kind", ["straight", "curved", "trapezoid"])
def test_a_seated_gasket_scores_full_marks(kind: str) -> None:
    ch = channel_def(kind)
    v = laid(kind, ch.floor_z + R)
    out = metrics.outcome(v, ch, POSE, R)
    assert out.alignment == pytest.approx(1.0)
    assert out.insertion == pytest.approx(1.0)
    assert out.coverage > 0.97  # a closed ring's polyline misses only its corner cut
    assert (out.alignment_bin, out.insertion_bin) == ("75-100", "75-100")


def test_a_gasket_resting_on_the_mouth_is_aligned_but_not_inserted() -> None:
    ch = channel_def("straight")
    out = metrics.outcome(laid("straight", ch.height + 0.0014), ch, POSE, R)
    assert out.alignment == pytest.approx(1.0)
    assert out.insertion == 0.0 and out.coverage == 0.0


def test_insertion_tolerance_is_one_millimetre_above_the_rim() -> None:
    ch = channel_def("straight")
    just_in = ch.height - R + metrics.INSERTION_TOLERANCE - 1e-5
    just_out = ch.height - R + metrics.INSERTION_TOLERANCE + 1e-5
    assert metrics.insertion(laid("straight", just_in), ch, POSE, R) == 1.0
    assert metrics.insertion(laid("straight", just_out), ch, POSE, R) == 0.0


def test_a_gasket_beside_the_channel_is_not_aligned() -> None:
    ch = channel_def("curved")
    beside = laid("curved", R, lateral=ch.inner_width / 2 + 0.001)
    inside = laid("curved", ch.floor_z + R, lateral=ch.inner_width / 2 - 0.001)
    assert metrics.alignment(beside, ch, POSE) == 0.0
    assert metrics.alignment(inside, ch, POSE) == 1.0


def test_half_a_gasket_inserted_scores_half_and_covers_half() -> None:
    ch = channel_def("straight")
    v = laid("straight", ch.floor_z + R, n=81)
    v[40:, 2] = ch.height + 0.004  # the second half still sits on the mouth
    out = metrics.outcome(v, ch, POSE, R)
    assert out.alignment == pytest.approx(1.0)
    assert out.insertion == pytest.approx(0.5, abs=0.02)
    assert out.coverage == pytest.approx(0.5, abs=0.03)
    assert out.insertion_bin in ("25-50", "50-75")


def test_coverage_is_low_when_the_gasket_bunches_at_one_end() -> None:
    ch = channel_def("straight")
    v = laid("straight", ch.floor_z + R, n=81)
    # the same length squeezed into the first third of the channel (as a zig-zag)
    v[:, :2] = ch.point_at(np.linspace(0.0, 0.33, 81), POSE)
    out = metrics.outcome(v, ch, POSE, R)
    assert out.insertion == pytest.approx(1.0)
    assert out.coverage == pytest.approx(0.33, abs=0.03)


def test_shares_are_of_length_not_of_vertex_count() -> None:
    ch = channel_def("straight")
    seated = laid("straight", ch.floor_z + R, n=21)
    # densify the first fifth of the polyline: the shares must not move
    dense = np.vstack([np.linspace(seated[0], seated[4], 40)[:-1], seated[4:]])
    dense[:, 2] = np.where(np.arange(len(dense)) < 40, ch.height + 0.004, ch.floor_z + R)
    sparse = seated.copy()
    sparse[:5, 2] = ch.height + 0.004
    assert metrics.insertion(dense, ch, POSE, R) == pytest.approx(
        metrics.insertion(sparse, ch, POSE, R), abs=0.01)


@pytest.mark.parametrize(("fraction", "label"), [
    (0.0, "0-25"), (0.2499, "0-25"), (0.25, "25-50"), (0.5, "50-75"), (0.75, "75-100"),
    (1.0, "75-100"),
])
def test_the_papers_four_bins(fraction: float, label: str) -> None:
    assert metrics.percent_bin(fraction) == label
