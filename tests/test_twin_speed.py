"""The twin's speed-ups change nothing it simulates: stepping is exactly mj_step on the
commanded inputs, the one-pass health check still catches a runaway body, the freeze still
lets go when the rope comes near the tool, and the benches report the speed figures."""

from __future__ import annotations

import json
from pathlib import Path

import mujoco
import numpy as np
import pytest

from bt_gasket.backends.base import MoveTo, Pose, PressUntil, Release
from bt_gasket.backends.mujoco import MujocoBackend
from bt_gasket.backends.mujoco.params import TwinParams
from bt_gasket.backends.mujoco.sampling import along_channel
from bt_gasket.bench.replay import versus_bare
from bt_gasket.bench.scripted import across, run_motion
from bt_gasket.cli import main
from bt_gasket.errors import SimulationDivergedError
from bt_gasket.geometry.channels import Pose2D, straight

pytestmark = pytest.mark.twin


def _on_mouth() -> tuple[MujocoBackend, Pose]:
    ch = straight()
    pose = Pose2D(0.0, 0.05, 0.2)
    n = TwinParams().rope.vertices
    twin = MujocoBackend("straight", channel_pose=pose,
                         gasket_xy=along_channel(ch, pose, n, ch.length),
                         gasket_z=ch.height + 0.0085)
    p = ch.point_at(0.5, pose)
    above = Pose(p[0], p[1], ch.height + 0.01, across(ch.tangent_at(0.5, pose)))
    run_motion(twin, MoveTo(above))
    run_motion(twin, Release(width=0.0))
    return twin, above


def test_a_press_is_bare_mj_step_on_its_inputs_bit_for_bit() -> None:
    twin, _ = _on_mouth()
    with twin:
        figures = versus_bare(twin, lambda: run_motion(twin, PressUntil(40.0, 0.04, 0.01)),
                              reps=1)
        assert twin.physics.tcp_force() > 30.0  # it did press
    assert figures["steps"] > 100 and figures["frozen_steps"] == 0
    assert figures["repeatable"] and figures["replay_matches"]
    assert figures["ratio"] > 0 and figures["twin_cpu_s"] > 0 and figures["bare_cpu_s"] > 0


def test_the_one_pass_health_check_still_stops_a_runaway_body_and_spares_a_spin() -> None:
    with MujocoBackend("straight", seed=0, freeze=False) as twin:  # every step is physics
        physics = twin.physics
        rope = physics.rope
        twist = np.setdiff1d(rope.dofs, (rope.qvel_adr[:, None] + np.arange(3)).ravel())
        physics.data.qvel[twist[len(twist) // 2]] = 1000.0  # fast but harmless
        twin.advance(physics.dt)
        physics.check_usable()
        assert np.abs(physics.data.qvel).max() > 20.0  # so the full check ran, and passed
    with MujocoBackend("straight", seed=0, freeze=False) as twin:
        physics = twin.physics
        physics.data.qvel[physics.rope.qvel_adr[5] + 2] = 50.0  # a vertex flung at 50 m/s
        with pytest.raises(SimulationDivergedError, match="twin diverged"):
            for _ in range(5):
                twin.advance(physics.dt)
        with pytest.raises(SimulationDivergedError):
            twin.advance(physics.dt)  # and the state stays unusable


def test_the_freeze_lets_go_when_the_rope_is_laid_under_the_tool() -> None:
    with MujocoBackend("straight", seed=0) as twin:
        physics = twin.physics
        run_motion(twin, MoveTo(Pose(0.0, 0.0, 0.08, 0.0), speed=0.1))
        twin.advance(0.1)
        assert physics.frozen
        # the rope laid 5 mm under the hovering tool: the cached floor must not keep it frozen
        points = physics.rope_points()
        points[:, 0] += -points[:, 0].mean()
        points[:, 1] += -points[:, 1].mean()
        points[:, 2] = 0.08 - 0.005 - physics.params.rope.radius
        physics.place(points, physics.tcp_pose(), physics.params.gripper.open_width / 2)
        steps = physics.stats["steps"]
        twin.advance(0.02)
        assert not physics.frozen and physics.stats["steps"] > steps


def test_bench_trials_projects_the_180_trial_table(tmp_path: Path, capsys,
                                                     monkeypatch) -> None:
    tree = tmp_path / "quick.yaml"
    tree.write_text("version: 1\nroot:\n  py_trees.behaviours:Success: {name: done}\n")
    monkeypatch.setenv("BT_GASKET_BENCH_TREE", str(tree))
    assert main(["bench", "trials", "--json", "-n", "1", "--jobs", "1"]) == 0
    figures = json.loads(capsys.readouterr().out)
    projected = 180 / figures["trials_per_hour"] * 60
    assert abs(figures["table_180_trials_min"] - projected) <= 0.05 * projected + 0.1
    assert figures["table_180_trials_min"] > figures["table_90_trials_min"]


def test_the_wrist_force_is_the_sum_of_mujocos_own_contact_forces_on_the_tool() -> None:
    twin, _ = _on_mouth()
    with twin:
        twin.start(PressUntil(40.0, 0.04, 0.01))
        twin.advance(1.0)  # pressing: pads on the rope, the rope on the walls
        model, data, tool = twin.model, twin.data, twin.physics.tool
        expected = np.zeros(3)
        touching = 0
        for i in range(data.ncon):
            con = data.contact[i]
            first, second = (bool(tool.is_tool[g]) for g in con.geom)
            if first == second or con.efc_address < 0:
                continue
            local = np.zeros(6)
            mujoco.mj_contactForce(model, data, i, local)
            world = con.frame.reshape(3, 3).T @ local[:3]
            expected += world if second else -world
            touching += 1
        assert touching > 0 and np.linalg.norm(expected) > 1.0
        assert np.allclose(tool.force(data), expected, rtol=1e-9, atol=1e-9)
        assert twin.physics.tool_in_contact()


def test_sleep_is_an_option_a_resting_rope_sleeps_and_a_press_wakes_it() -> None:
    with MujocoBackend("straight", seed=0, freeze=False) as twin:  # the default: awake
        twin.advance(0.5)
        assert twin.data.ntree_awake == twin.model.ntree
    with MujocoBackend("straight", seed=0, freeze=False, sleep=True) as twin:
        twin.advance(2.5)  # the settled rope comes to rest, the tool far above it
        assert twin.data.ntree_awake < twin.model.ntree // 2
    ch = straight()
    pose = Pose2D(0.0, 0.05, 0.2)
    n = TwinParams().rope.vertices
    with MujocoBackend("straight", channel_pose=pose, sleep=True,
                       gasket_xy=along_channel(ch, pose, n, ch.length),
                       gasket_z=ch.height + 0.0085) as twin:
        p = ch.point_at(0.5, pose)
        run_motion(twin, MoveTo(Pose(p[0], p[1], ch.height + 0.01,
                                     across(ch.tangent_at(0.5, pose)))))
        run_motion(twin, Release(width=0.0))
        twin.advance(2.5)
        asleep = twin.data.ntree_awake
        press = run_motion(twin, PressUntil(40.0, 0.04, 0.01))
        assert asleep < twin.model.ntree // 2  # the rope slept under the hovering tool
        assert press.status.name == "SUCCESS" and press.info["peak_force"] >= 40.0


def test_a_sleeping_plastic_rope_skips_its_yield_check_and_ends_in_the_same_state() -> None:
    fine = {"rope.vertices": 121, "rope.young": 1.07e6, "rope.yield_curvature": 20.0}
    ends = []
    for every_step in (False, True):
        with MujocoBackend("straight", seed=0, freeze=False, sleep=True, overrides=fine) as twin:
            physics = twin.physics
            assert physics.plasticity is not None
            calls = []
            check = physics.plasticity.step

            def counted(data: mujoco.MjData, check=check, calls=calls) -> bool:
                calls.append(1)
                return check(data)

            physics.plasticity.step = counted
            if every_step:  # the reference: the yield check on every physics step
                physics._plastic_step = lambda p=physics: bool(counted(p.data))
            steps = physics.stats["steps"]
            twin.advance(2.5)
            steps = physics.stats["steps"] - steps
            assert (len(calls) == steps) if every_step else (len(calls) < steps)
            ends.append((physics.data.qpos.copy(), physics.rope.rest.copy()))
    assert np.array_equal(ends[0][0], ends[1][0]) and np.array_equal(ends[0][1], ends[1][1])


def _reference_yield(plastic, data: mujoco.MjData) -> bool:
    """BendPlasticity.step as first written (plasticity.py's own numpy helpers, one hinge at a
    time in the carry): the fast check must give the same bits."""
    from bt_gasket.backends.mujoco.plasticity import _align, _min_rotate, _rotate, _turns

    rope = plastic.rope
    x = rope.positions(data)
    t, phi = _turns(x)
    tr, psi = _turns(rope.rest)
    psi = _min_rotate(tr[:-1], t[:-1], psi)
    excess = phi - psi
    size = np.linalg.norm(excess, axis=1)
    over = size > plastic.yield_bend
    if not np.any(over):
        return False
    psi[over] += excess[over] * (1 - plastic.yield_bend / size[over])[:, None]
    turned = _rotate(psi, t[:-1])
    edge = np.empty_like(t)
    edge[0] = t[0]
    for i in range(len(psi)):
        edge[i + 1] = _min_rotate(t[i], edge[i], turned[i])
    lengths = np.linalg.norm(np.diff(rope.rest, axis=0), axis=1)[:, None]
    new = _align(np.vstack([np.zeros(3), np.cumsum(edge * lengths, axis=0)]), x)
    plastic.model.body_pos[rope.vertex_bodies] = new
    rope.rest[:] = new
    rope.set_positions_keep_velocity(data, x)
    return True


def test_the_vectorised_yield_check_is_the_per_hinge_law_bit_for_bit() -> None:
    fine = {"rope.vertices": 121, "rope.yield_curvature": 20.0}
    twins = [MujocoBackend("curved", seed=3, overrides=fine, settle=False) for _ in range(2)]
    fast, reference = (t.physics for t in twins)
    rng = np.random.default_rng(7)
    yielded = 0
    for step in range(60):  # a settling rope, nudged by noise from below to above the yield
        noise = rng.normal(0.0, (1e-6, 1e-4, 2e-3)[step % 3], fast.rope.count * 3)
        for physics in (fast, reference):
            physics.data.qpos[physics.rope.qpos_adr[0]:][:noise.size] += noise
            mujoco.mj_step(physics.model, physics.data)
        assert fast.plasticity is not None and reference.plasticity is not None
        got = fast.plasticity.step(fast.data)
        assert got == _reference_yield(reference.plasticity, reference.data)
        yielded += got
        assert np.array_equal(fast.data.qpos, reference.data.qpos)
        assert np.array_equal(fast.rope.rest, reference.rope.rest)
        assert np.array_equal(fast.model.body_pos, reference.model.body_pos)
    assert 10 < yielded < 60  # both branches were taken
    for twin in twins:
        twin.close()


def test_the_sequence_digest_is_repeatable_and_tells_scenes_apart() -> None:
    from bt_gasket.bench.scripted import main as scripted_main
    from bt_gasket.bench.scripted import sequence_hash

    coarse = {"rope.vertices": 41, "rope.young": 1.0e6, "rope.yield_curvature": 0.0}
    first = sequence_hash("straight", 0, coarse, presses=(0.5,), slides=())
    assert sequence_hash("straight", 0, coarse, presses=(0.5,), slides=()) == first
    assert sequence_hash("straight", 1, coarse, presses=(0.5,), slides=()) != first
    with pytest.raises(SystemExit, match="usage"):
        scripted_main(["hash", "straight", "zero"])


def test_the_resting_rope_bound_skips_checks_and_changes_no_bit() -> None:
    ends, skipped = [], []
    for skip in (True, False):
        with MujocoBackend("straight", seed=0, freeze=False) as twin:  # physics every step
            plastic = twin.physics.plasticity
            assert plastic is not None
            plastic.skip_resting = skip
            yields, before = plastic.yields, plastic.skipped
            run_motion(twin, MoveTo(Pose(0.2, 0.1, 0.08, 0.0), speed=0.1))  # the rope rests
            truth = twin.truth()
            v = truth.vertices
            i = len(v) // 2
            from bt_gasket.bench.scripted import pick_place

            pick_place(twin, v[i], v[i + 1, :2] - v[i - 1, :2], truth.channel, truth.pose,
                       0.5, truth.rope_radius)  # the rope moves, and is laid where it bends
            ends.append((twin.data.qpos.copy(), twin.physics.rope.rest.copy(),
                         plastic.yields - yields))
            skipped.append(plastic.skipped - before)
    assert skipped[0] > 500 and skipped[1] == 0
    assert np.array_equal(ends[0][0], ends[1][0]) and np.array_equal(ends[0][1], ends[1][1])
    assert ends[0][2] == ends[1][2]
