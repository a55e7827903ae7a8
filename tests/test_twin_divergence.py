"""The twin's health check: a diverging step is redone finer; a real divergence ends the run."""

from __future__ import annotations

import argparse
from pathlib import Path

import mujoco
import numpy as np
import pytest

from bt_gasket.backends import create_backend
from bt_gasket.backends.mujoco import MujocoBackend
from bt_gasket.backends.mujoco.physics import MAX_SPEED
from bt_gasket.errors import SimulationDivergedError

# The state (mjSTATE_INTEGRATION and the plastic rest shape) 60 ms before the twin diverged
# in `bt-gasket trials trees/binary_plus_open_loop.yaml --channel trapezoid --seed 102` at
# 4ce04a2: a pick_place's release beside corner 2, the left jaw tip pressing a rope vertex
# into the groove floor (57 N). At t = 106.464 s its twist hinges spin up to 1500 rad/s in
# one step; held at these controls the segment rings until vertex 95 passes 20 m/s at
# t = 106.516 s, the health check's "a body moved faster than 20.0 m/s".
SNAPSHOT = Path(__file__).parent / "fixtures" / "diverging_release_trapezoid102.npz"


def _trial_backend_at_snapshot() -> MujocoBackend:
    backend = create_backend(argparse.Namespace(
        backend="mujoco", channel="trapezoid", seed=102, twin_param=[], grasp="friction",
        no_freeze=False, arm="ur5"))  # what `bt-gasket trials` builds for that trial
    physics = backend.physics
    saved = np.load(SNAPSHOT)
    mujoco.mj_setState(physics.model, physics.data, saved["state"],
                       mujoco.mjtState.mjSTATE_INTEGRATION)
    physics.model.body_pos[physics.rope.vertex_bodies] = saved["rest"]
    physics.rope.rest[:] = saved["rest"]
    physics.state_written()
    return backend


def test_the_release_that_diverged_passes_through_on_redone_steps() -> None:
    with _trial_backend_at_snapshot() as twin:
        physics = twin.physics
        start = physics.time
        twin.advance(0.6)  # 4ce04a2: SimulationDivergedError at t = 106.516 s
        physics.check_usable()
        assert physics.stats["redone_steps"] > 0, "the scene no longer reaches the redo path"
        assert physics.time == pytest.approx(start + 0.6, abs=1e-9)
        assert np.all(np.isfinite(physics.data.qpos))
        assert physics.rope.max_speed(physics.data) < MAX_SPEED
        points = physics.rope_points()
        spacing = np.linalg.norm(np.diff(points, axis=0), axis=1)
        # The snap stretches one edge to ~100 mm for a moment; 0.3 s later the rope is whole.
        assert spacing.max() < 1.2 * spacing.mean()


def test_a_state_broken_from_outside_still_raises_one_line_and_stays_broken() -> None:
    with MujocoBackend("straight", seed=0, freeze=False) as twin:
        physics = twin.physics
        twin.advance(0.1)  # a ring of healthy steps the redo could replay from
        physics.data.qpos[physics.rope.qpos_adr[7]] = np.nan
        with pytest.raises(SimulationDivergedError,
                           match=r"^twin diverged at t=\d+\.\d{3} s: MuJoCo reported a bad "
                                 r"position \(NaN, inf or huge\) and reset the state; "
                                 r"the state is unusable$"):
            twin.advance(physics.dt)
        assert "\n" not in str(physics.broken)
        assert physics.stats["redone_steps"] == 0  # the write is not replayed away
        with pytest.raises(SimulationDivergedError):
            twin.advance(physics.dt)
