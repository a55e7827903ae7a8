"""Physical tests of the MuJoCo twin, driven only through the Backend protocol.

Scenes are built once per module and the assertions read what the motions measured, so the
whole file costs a few seconds of simulation.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from bt_gasket.backends.base import Grasp, MoveTo, Pose, PressUntil, Release, Status
from bt_gasket.backends.mujoco import MujocoBackend
from bt_gasket.backends.mujoco.params import TwinParams
from bt_gasket.backends.mujoco.sampling import along_channel
from bt_gasket.bench.scripted import (
    GRASP_BELOW_AXIS,
    pick_place,
    press_at,
    run_motion,
    slide_along,
)
from bt_gasket.errors import SafetyLimitError, SimulationDivergedError
from bt_gasket.evaluation import truth as metrics
from bt_gasket.evaluation.truth import judge
from bt_gasket.geometry.channels import Pose2D, straight

pytestmark = pytest.mark.twin

POSE = Pose2D(0.04, 0.02, math.radians(20))
N = TwinParams().rope.vertices  # a yawed channel exercises every transform
PRESS_S = 0.3


def rope_length(vertices: np.ndarray) -> float:
    return float(np.linalg.norm(np.diff(vertices, axis=0), axis=1).sum())


@pytest.fixture(scope="module")
def on_mouth() -> dict:
    """A rope laid on the mouth of the straight channel, left alone, pressed, then slid."""
    ch = straight()
    twin = MujocoBackend("straight", channel_pose=POSE,
                         gasket_xy=along_channel(ch, POSE, N, ch.length),
                         gasket_z=ch.height + 0.0085)
    out: dict = {"twin": twin, "channel": ch, "length0": rope_length(twin.truth().vertices)}
    twin.advance(2.0)
    out["left_alone"] = judge(twin)
    out["press"] = press_at(twin, ch, POSE, PRESS_S, force_n=40.0)
    out["after_press"] = twin.truth().vertices
    out["slide"] = slide_along(twin, ch, POSE, PRESS_S, 0.7, force_n=20.0)
    out["after_slide"] = judge(twin)
    out["length1"] = rope_length(twin.truth().vertices)
    yield out
    twin.close()


@pytest.fixture(scope="module")
def on_table() -> dict:
    """A straight rope on the table: grasp its middle, lift 5 cm, carry it, then miss."""
    n = N
    xy = np.column_stack([np.linspace(-0.3365, 0.3365, n), np.full(n, -0.22)])
    twin = MujocoBackend("straight", channel_pose=Pose2D(0.0, 0.12, 0.0), gasket_xy=xy)
    mid = n // 2
    v0 = twin.truth().vertices
    x, y, z = v0[mid]
    yaw = math.pi / 2  # the rope runs along x: close the jaws along y
    out: dict = {"length0": rope_length(v0), "start_z": z}
    run_motion(twin, MoveTo(Pose(x, y, 0.04, yaw)))
    run_motion(twin, MoveTo(Pose(x, y, z - GRASP_BELOW_AXIS, yaw), speed=0.05))
    out["grasp"] = run_motion(twin, Grasp())
    offset0 = twin.truth().vertices[mid] - twin.tcp_pose().position
    run_motion(twin, MoveTo(Pose(x, y, z - GRASP_BELOW_AXIS + 0.05, yaw)))
    v1 = twin.truth().vertices
    out["lift_rise"] = v1[mid, 2] - z
    out["lift_slip"] = np.linalg.norm(v1[mid] - twin.tcp_pose().position - offset0)
    run_motion(twin, MoveTo(Pose(x + 0.1, y + 0.15, 0.06, yaw)))
    out["carry_slip"] = np.linalg.norm(
        twin.truth().vertices[mid] - twin.tcp_pose().position - offset0)
    out["length_held"] = rope_length(twin.truth().vertices)
    run_motion(twin, Release())
    run_motion(twin, MoveTo(Pose(0.3, -0.3, 0.04, 0.0)))
    run_motion(twin, MoveTo(Pose(0.3, -0.3, 0.003, 0.0), speed=0.05))
    out["miss"] = run_motion(twin, Grasp())
    yield out
    twin.close()


def test_rope_length_is_conserved_within_two_percent(on_mouth: dict, on_table: dict) -> None:
    for before, after in ((on_mouth["length0"], on_mouth["length1"]),
                          (on_table["length0"], on_table["length_held"])):
        assert abs(after - before) / before < 0.02


def test_rope_left_on_the_mouth_stays_mostly_out(on_mouth: dict) -> None:
    assert on_mouth["left_alone"]["alignment"] > 0.9  # it is over the groove...
    assert on_mouth["left_alone"]["insertion"] < 0.2  # ...but not in it


def test_press_to_40n_seats_the_gasket_near_the_press_point(on_mouth: dict) -> None:
    press = on_mouth["press"]
    assert press.status == Status.SUCCESS, press.feedback
    assert press.info["peak_force"] >= 40.0
    ch = on_mouth["channel"]
    v = on_mouth["after_press"]
    inserted = metrics.inserted_mask(v, ch, POSE, 0.0065)
    point = ch.point_at(PRESS_S, POSE)
    dist = np.linalg.norm(v[:, :2] - point, axis=1)
    assert inserted[np.argmin(dist)], "the vertex under the press is not seated"
    # the 24 mm tips seat their own stretch; the soft section layer lets it draw its
    # neighbours in after it (34-38 mm from the press point over 7 poses; 17-20 mm stiff)
    assert dist[inserted].max() <= 0.05, "seated vertices far from the press point"


def test_twenty_newton_slide_holds_its_force_within_five_newtons(on_mouth: dict) -> None:
    slide = on_mouth["slide"]
    assert slide.status == Status.SUCCESS, slide.feedback
    assert abs(slide.info["mean_force"] - 20.0) <= 5.0
    assert slide.info["force_std"] <= 5.0
    # and it pushed the rope in along its path
    assert on_mouth["after_slide"]["insertion"] > on_mouth["left_alone"]["insertion"] + 0.3


def test_grasp_lifts_the_rope_five_cm_without_slip(on_table: dict) -> None:
    grasp = on_table["grasp"]
    assert grasp.status == Status.SUCCESS, grasp.feedback
    assert 0.008 < grasp.info["width"] < 0.0135  # closed on the 13 mm rope
    assert on_table["lift_rise"] == pytest.approx(0.05, abs=0.003)
    assert on_table["lift_slip"] < 0.002
    assert on_table["carry_slip"] < 0.003


def test_a_missed_grasp_reports_failure(on_table: dict) -> None:
    miss = on_table["miss"]
    assert miss.status == Status.FAILURE
    assert "missed" in miss.feedback


def test_press_over_nothing_fails_at_max_travel() -> None:
    twin = MujocoBackend("straight", seed=2)
    run_motion(twin, MoveTo(Pose(0.0, -0.4, 0.2, 0.0)))
    result = run_motion(twin, PressUntil(force_n=40.0, max_travel=0.02, speed=0.05))
    assert result.status == Status.FAILURE
    assert "max_travel" in result.feedback
    assert result.info["travel"] >= 0.02


def test_same_seed_gives_identical_vertices() -> None:
    runs = []
    for _ in range(2):
        twin = MujocoBackend("curved", seed=11)
        v = twin.truth().vertices
        mid = len(v) // 2
        tangent = v[mid + 1, :2] - v[mid - 1, :2]
        pick_place(twin, v[mid], tangent, twin.truth().channel, twin.truth().pose, 0.5, 0.0065)
        runs.append(twin.truth().vertices)
        twin.close()
    assert np.array_equal(runs[0], runs[1])
    other = MujocoBackend("curved", seed=12)
    assert not np.allclose(other.truth().vertices, runs[0])


def test_targets_outside_the_workspace_are_refused() -> None:
    twin = MujocoBackend("straight", seed=0, settle=False)
    with pytest.raises(SafetyLimitError, match="outside the workspace"):
        twin.start(MoveTo(Pose(0.0, 0.0, 0.9, 0.0)))
    with pytest.raises(SafetyLimitError, match="speed"):
        twin.start(MoveTo(Pose(0.0, 0.0, 0.1, 0.0), speed=3.0))


def test_cancel_and_stop_end_a_motion_where_it_is() -> None:
    twin = MujocoBackend("straight", seed=0, settle=False)
    handle = twin.start(MoveTo(Pose(0.3, 0.2, 0.2, 0.0), speed=0.1))
    twin.advance(0.5)
    handle.cancel()
    assert handle.poll()[0] == Status.FAILURE
    here = twin.tcp_pose()
    twin.advance(0.5)
    assert np.allclose(twin.tcp_pose().position, here.position, atol=1e-3)
    handle = twin.start(Release())
    twin.stop()
    assert handle.poll()[0] == Status.FAILURE


def test_an_exploding_state_raises_and_stays_broken() -> None:
    twin = MujocoBackend("straight", seed=0)
    twin.data.qvel[:] = 1e4  # what an unstable step leaves behind
    with pytest.raises(SimulationDivergedError, match="diverged"):
        twin.advance(0.02)
    with pytest.raises(SimulationDivergedError):
        twin.advance(0.02)
    with pytest.raises(SimulationDivergedError):
        twin.start(Release())


def test_bending_stiffness_matches_beam_theory_and_the_droop_calibration() -> None:
    from bt_gasket.backends.mujoco.params import with_overrides
    from bt_gasket.backends.mujoco.rope import droop

    # small deflection of a long overhang: Euler-Bernoulli's w L^4 / 8 EI
    # (1e9 Pa: a 1 cm sag of the 60 cm overhang; at 1e8 it sags 12 cm, no longer small)
    stiff = with_overrides(TwinParams(), {"rope.young": 1e9})
    rope = stiff.rope
    spacing = rope.length / (rope.vertices - 1)
    overhang = (round(0.6 / spacing)) * spacing
    w = rope.mass / rope.length * 9.81
    ei = rope.young * math.pi * rope.radius**4 / 4
    assert droop(stiff, 0.6) == pytest.approx(w * overhang**4 / (8 * ei), rel=0.1)
    # the default rope sags 10-15 cm over a 20 cm overhang, as 0.5 in braided nylon does
    assert 0.10 <= droop(TwinParams()) <= 0.15


def test_idealised_attachment_holds_and_lets_go() -> None:
    xy = np.column_stack([np.linspace(-0.3365, 0.3365, N), np.full(N, -0.22)])
    twin = MujocoBackend("straight", channel_pose=Pose2D(0.0, 0.12, 0.0), gasket_xy=xy,
                         grasp="attach")
    k = N // 4  # a quarter along, 17 cm from the middle
    x, y, z = twin.truth().vertices[k]
    run_motion(twin, MoveTo(Pose(x, y, z - GRASP_BELOW_AXIS, math.pi / 2)))
    assert run_motion(twin, Grasp()).status == Status.SUCCESS
    run_motion(twin, MoveTo(Pose(x, y, z + 0.08, math.pi / 2)))
    assert twin.truth().vertices[k, 2] > z + 0.07
    run_motion(twin, Release())
    run_motion(twin, MoveTo(Pose(x, y, z + 0.12, math.pi / 2)))
    twin.advance(1.5)
    assert twin.truth().vertices[k, 2] < 0.01  # fell back to the table once released
    run_motion(twin, MoveTo(Pose(0.3, -0.3, 0.003, 0.0)))
    assert run_motion(twin, Grasp()).status == Status.FAILURE


def test_a_move_into_the_table_stops_like_a_protective_stop() -> None:
    twin = MujocoBackend("straight", seed=3)
    run_motion(twin, MoveTo(Pose(0.3, -0.3, 0.02, 0.0)))
    result = run_motion(twin, MoveTo(Pose(0.3, -0.3, -0.01, 0.0), speed=0.05))
    assert result.status == Status.FAILURE
    assert "protective" in result.feedback
    assert twin.tcp_pose().z > -0.005  # it stopped on the table, not inside it
