"""A trapezoid corner seats with the flank-then-corner technique at the twin's defaults.

The rope lies in the groove round the trapezoid except across corner 1 (a 106 degree corner),
where it lies on the mouth; the closed jaws come from home and press 20 mm before the corner,
20 mm after it, then on the corner itself. With the exact groove, the fine rope and the
default bend hysteresis, the corner's stretch ends in the groove; an elastic rope springs
off the mouth between presses (none of it is near the corner afterwards).

All at the defaults, the soft section layer on the walls included (with stiff walls a rope
laid seated takes the whole interference in one step and diverged while settling).
"""

from __future__ import annotations

import numpy as np
import pytest

from bt_gasket.backends.base import Status
from bt_gasket.backends.mujoco import MujocoBackend
from bt_gasket.backends.mujoco.params import TwinParams
from bt_gasket.backends.mujoco.walls import groove_centreline
from bt_gasket.bench.scripted import press_at
from bt_gasket.evaluation.truth import aligned_mask
from bt_gasket.geometry.channels import Pose2D, channel_def
from bt_gasket.geometry.paths import at_distances, cumulative_length, resample

pytestmark = pytest.mark.twin

POSE = Pose2D(0.0, 0.05, 0.2)
FLANK = 0.02  # m either side of the corner, as in the corner study
ON_MOUTH = 0.04  # m either side of the corner lie on the mouth...
RAMP = 0.02  # ...ramping down into the groove over the last 20 mm
STRETCH = 0.03  # m either side of the corner: the stretch that must end in the groove


def _in_groove(vertices: np.ndarray, corner_xy: np.ndarray) -> float:
    """Share of the rope's length within STRETCH of corner 1 that lies in the groove: over it
    (the judge's alignment test) with its axis more than half a radius below the rim, where
    a rope resting on the mouth never gets (it rests 2.3 mm into a straight mouth, less at a
    corner). 0 when none of the rope is near the corner any more."""
    ch = channel_def("trapezoid")
    radius = TwinParams().rope.radius
    points = resample(vertices, 400)
    near = np.linalg.norm(points[:, :2] - corner_xy, axis=1) <= STRETCH
    inside = aligned_mask(points, ch, POSE) & (points[:, 2] < ch.height - radius / 2)
    return float(inside[near].mean()) if near.any() else 0.0


def _laid_across_corner_1() -> tuple[MujocoBackend, float, np.ndarray]:
    """The rope seated round the groove from corner 0, but lying on the mouth within
    ON_MOUTH of corner 1, with 20 mm ramps between; its vertices keep their spacing in 3D,
    so the laid rope is not stretched over the ramps."""
    ch = channel_def("trapezoid")
    rope = TwinParams().rope
    c1 = ch.corner_fractions()[1]
    corner = ch.point_at(c1, POSE)
    line = groove_centreline(ch, POSE)
    at_corner = float(cumulative_length(line)[int(np.argmin(np.linalg.norm(line - corner,
                                                                            axis=1)))])
    seated = ch.floor_z + rope.radius + 0.0005
    mouth = ch.height + 0.001  # the axis just above the rim: on the mouth, not in it

    def height(u: float) -> float:
        return seated + (mouth - seated) * min(max((ON_MOUTH - abs(u - at_corner)) / RAMP, 0.0),
                                               1.0)

    spacing = rope.length / (rope.vertices - 1)
    u, z = [0.0], [height(0.0)]
    for _ in range(rope.vertices - 1):
        dz = height(u[-1] + spacing) - z[-1]
        u.append(u[-1] + (spacing**2 - dz**2) ** 0.5)
        z.append(height(u[-1]))
    xy = at_distances(line, np.array(u), closed=True)
    twin = MujocoBackend("trapezoid", channel_pose=POSE, gasket_xy=xy, gasket_z=mouth,
                         settle=False, image_size=(64, 48))
    twin.physics.place(np.column_stack([xy, z]), twin.physics.home_pose,
                       twin.params.gripper.open_width / 2)
    twin.settle()
    return twin, c1, corner


def test_flank_then_corner_presses_seat_corner_1() -> None:
    twin, c1, corner = _laid_across_corner_1()
    ch = twin.channel
    before = _in_groove(twin.truth().vertices, corner)
    flank = FLANK / ch.length
    results = [press_at(twin, ch, POSE, s) for s in (c1 - flank, c1 + flank, c1)]
    after = _in_groove(twin.truth().vertices, corner)
    twin.close()
    assert before < 0.3, f"the corner's stretch was in the groove to begin with ({before:.2f})"
    assert all(r.status == Status.SUCCESS for r in results), [r.feedback for r in results]
    assert after == 1.0, f"only {after:.2f} of corner 1's stretch is in the groove"
