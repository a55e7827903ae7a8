"""The default rope: fine enough to follow the groove's tightest bend, as stiff as the droop-
calibrated 41-vertex rope it replaced, and seated without being jammed."""

from __future__ import annotations

import numpy as np
import pytest

from bt_gasket.backends.mujoco import MujocoBackend
from bt_gasket.backends.mujoco.params import TwinParams, with_overrides
from bt_gasket.backends.mujoco.rope import droop, lay_along_groove
from bt_gasket.evaluation.truth import judge
from bt_gasket.geometry.channels import CHANNEL_KINDS, Pose2D, channel_def

pytestmark = pytest.mark.twin



def test_the_rope_follows_the_tightest_bend_of_every_channel() -> None:
    rope = TwinParams().rope
    spacing = rope.length / (rope.vertices - 1)
    assert spacing <= 0.006
    # The rope's axis hugging a sharp island corner bends at the half-groove radius; its
    # chords fall inside the bend by l^2 / (8 rho): 0.62 mm here, 5.6 mm at 41 vertices.
    rho = min(channel_def(k).corner_radius + channel_def(k).inner_width / 2
              for k in CHANNEL_KINDS if channel_def(k).closed)
    assert spacing**2 / (8 * rho) <= 0.001
    # and the flexcomp accepts a spacing below the rope's diameter
    twin = MujocoBackend("trapezoid", seed=0, settle=False)
    vertices = twin.truth().vertices
    twin.close()
    assert len(vertices) == 121
    assert np.linalg.norm(np.diff(vertices, axis=0), axis=1) == pytest.approx(spacing, rel=1e-3)


def test_the_rope_droops_as_the_41_vertex_rope_did() -> None:
    before = 0.120907  # the 41-vertex grid flexcomp's droop over 20 cm, E 1e6, soft edges
    assert droop(TwinParams()) == pytest.approx(before, rel=0.05)
    # and at the old modulus it would not: its edges no longer stretch (10.97 cm)
    assert droop(with_overrides(TwinParams(), {"rope.young": 1.0e6})) < before * 0.95


def test_a_seated_rope_at_rest_is_not_jammed() -> None:
    """A rope seated round the trapezoid whose bends have crept into the groove's shape (the
    plastic rope's rest shape relaxed to it) is held by the soft squeeze of its interference
    fit, not jammed: the walls push on it with less than its weight times ten. The default
    soft section layer takes the interference (4.8 N); stiff walls would jam it (140 N)."""
    ch = channel_def("trapezoid")
    pose = Pose2D(0.0, 0.05, 0.2)
    params = TwinParams()  # the default rope, hysteresis (20 /m) and wall contacts
    xy = lay_along_groove(ch, pose, params.rope.vertices, params.rope.length, start_s=0.1)
    twin = MujocoBackend("trapezoid", channel_pose=pose, gasket_xy=xy,
                         gasket_z=ch.floor_z + params.rope.radius + 0.0005, params=params,
                         settle=False, freeze=False)
    assert twin.physics.plasticity is not None
    twin.physics.plasticity.relax(twin.data)
    twin.advance(1.0)
    import mujoco  # after bt_gasket, which sets MUJOCO_GL=egl

    m, d = twin.model, twin.data
    walls = {g for g in range(m.ngeom) if m.geom(g).name.startswith("channel_")
             and "floor" not in m.geom(g).name}
    force = np.zeros(6)
    total = 0.0
    for i in range(d.ncon):
        c = d.contact[i]
        if (c.flex[0] == twin.physics.rope.flex_id and c.geom[1] in walls) or (
                c.flex[1] == twin.physics.rope.flex_id and c.geom[0] in walls):
            mujoco.mj_contactForce(m, d, i, force)
            total += abs(force[0])
    insertion = float(judge(twin)["insertion"])
    twin.close()
    weight = params.rope.mass * 9.81
    assert insertion > 0.9  # it is seated
    assert total < 10 * weight, f"walls push on the seated rope with {total:.1f} N"
