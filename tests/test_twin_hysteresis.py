"""The rope's bend hysteresis against the ideal elasto-plastic law.

A rope bent through 90 degrees at radius rho and released with no gravity keeps
90 (1 - kappa_y rho) degrees when kappa_y rho < 1: during the bend the rest curvature follows
the curvature 1/rho to within kappa_y, so it ends at 1/rho - kappa_y, and on release the rope
springs back elastically to its rest shape (the springback, kappa_y, does not reach the
reverse yield, which is 2 kappa_y away). On the discrete rod the arc is k vertices turning
90/k degrees each, so the retained angle is 90 - k kappa_y l (radians to degrees) for spacing l.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from bt_gasket.backends.mujoco import MujocoBackend
from bt_gasket.backends.mujoco.params import RopeParams
from bt_gasket.errors import ConfigError

pytestmark = pytest.mark.twin

VERTICES = 121
SPACING = RopeParams().length / (VERTICES - 1)
TOLERANCE_DEG = 3.0


def _bent_rope(radius: float) -> tuple[np.ndarray, int, int]:
    """xy of a straight rope with a 90 degree arc of the given radius in its middle."""
    k = max(1, round(radius * math.pi / 2 / SPACING))
    heading = np.zeros(VERTICES - 1)
    first = (VERTICES - 1) // 2 - k // 2
    for j in range(k):
        heading[first + j:] += math.pi / 2 / k
    steps = SPACING * np.column_stack([np.cos(heading), np.sin(heading)])
    xy = np.vstack([[0.0, 0.0], np.cumsum(steps, axis=0)])
    return xy - xy.mean(axis=0), k, first


def _retained(yield_curvature: float, radius: float) -> tuple[float, int]:
    xy, k, first = _bent_rope(radius)
    # Well above the table and the tool, physics throughout; more rod damping than the
    # default only shortens the ringing of the free ends (the statics do not depend on it).
    twin = MujocoBackend("straight", channel_pose=(0.0, -0.2, 0.0), gasket_xy=xy, gasket_z=0.15,
                         settle=False, freeze=False,
                         overrides={"rope.vertices": VERTICES, "rope.damping": 1.0,
                                    "rope.yield_curvature": yield_curvature})
    twin.model.opt.gravity[:] = 0.0
    twin.advance(4.0)
    v = twin.truth().vertices
    a = v[first - 3] - v[first - 6]
    b = v[first + k + 6] - v[first + k + 3]
    angle = math.degrees(math.acos(float(a @ b / np.linalg.norm(a) / np.linalg.norm(b))))
    twin.close()
    return angle, k


@pytest.mark.parametrize("radius", [0.02, 0.05])
def test_a_released_bend_keeps_the_ideal_elasto_plastic_angle(radius: float) -> None:
    kappa_y = 10.0
    angle, k = _retained(kappa_y, radius)
    theory = 90.0 - math.degrees(k * kappa_y * SPACING)  # 70.7 and 45.0 degrees here
    assert angle == pytest.approx(theory, abs=TOLERANCE_DEG)


def test_an_elastic_rope_keeps_no_bend() -> None:
    angle, _ = _retained(0.0, 0.02)
    assert angle < TOLERANCE_DEG


def test_yield_curvature_is_a_twin_parameter() -> None:
    import argparse

    from bt_gasket.backends.mujoco.options import add_arguments, create

    parser = argparse.ArgumentParser()
    add_arguments(parser.add_argument_group("twin"))
    args = parser.parse_args(["--twin-param", "rope.yield_curvature=20", "--seed", "1"])
    twin = create(args)
    plasticity = twin.physics.plasticity
    assert plasticity is not None
    assert plasticity.yield_bend == pytest.approx(20.0 * plasticity.spacing)
    twin.close()
    with pytest.raises(ConfigError, match="must be a finite number >= 0"):
        create(parser.parse_args(["--twin-param", "rope.yield_curvature=-1"]))


def test_a_plastic_rope_laid_with_kinks_settles_without_diverging() -> None:
    """Laid along the trapezoid's sharp polyline (74 degree kinks at single vertices) onto the
    mouth from a tenth of the way round: the rest shape yields to the laid shape before the
    first step, so the rope settles on the mouth (it diverged in 0.06 s when the first step
    felt the kinks against a straight rest)."""
    from bt_gasket.backends.mujoco.sampling import along_channel
    from bt_gasket.geometry.channels import Pose2D, channel_def

    ch, pose = channel_def("trapezoid"), Pose2D(0.0, 0.05, 0.2)
    overrides = {"rope.vertices": VERTICES, "rope.yield_curvature": 20.0}
    xy = along_channel(ch, pose, VERTICES, RopeParams().length, start_s=0.1)
    twin = MujocoBackend("trapezoid", channel_pose=pose, gasket_xy=xy,
                         gasket_z=ch.height + 0.0085, settle=False, freeze=False,
                         overrides=overrides)
    twin.advance(1.0)
    v = twin.truth().vertices
    twin.close()
    from bt_gasket.evaluation.truth import aligned_mask

    assert aligned_mask(v, ch, pose).all()  # all of it still over the groove...
    assert v[:, 2].max() < ch.height + 0.015  # ...none of it thrown up
