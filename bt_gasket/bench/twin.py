"""`bt-gasket bench twin`: real-time factors of the MuJoCo twin and its frame time.

Real-time factor (RTF) = simulated seconds per second of this process's CPU time, so the
figure means "on one core" even on a shared machine; the wall-clock RTF is reported beside
it. Phases: rope settling (physics throughout), free-space transit (frozen rope, and with
--no-freeze physics for comparison), a press-and-slide in contact, and a scripted
Binary+-like sequence (pick-place-press at 1/2, the ends, 1/4, 3/4, then two slides from the
middle), driven through the Backend protocol with the true gasket points standing in for
perception. Frames: ms per 640x480 overhead render.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from bt_gasket.evaluation.truth import judge

GOALS = {"contact_rtf": 5.0, "transit_rtf": 20.0, "sequence_rtf": 6.0, "frame_ms": 20.0}


def _timed(fn: Callable[[], Any], twin: Any) -> dict[str, float]:
    sim0, cpu0, wall0 = twin.clock.now(), time.process_time(), time.perf_counter()
    fn()
    sim = twin.clock.now() - sim0
    cpu = time.process_time() - cpu0
    wall = time.perf_counter() - wall0
    return {"sim_s": round(sim, 3), "cpu_s": round(cpu, 3),
            "rtf": round(sim / max(cpu, 1e-9), 2), "rtf_wall": round(sim / max(wall, 1e-9), 2)}


def _settle(seed: int, quick: bool) -> dict[str, float]:
    from bt_gasket.backends.mujoco import MujocoBackend

    twin = MujocoBackend("straight", seed=seed, settle=False, freeze=False)
    out = _timed(lambda: twin.advance(0.5 if quick else 2.0), twin)
    twin.close()
    return out


def _transit(seed: int, quick: bool, freeze: bool) -> dict[str, float]:
    from bt_gasket.backends.base import MoveTo, Pose
    from bt_gasket.backends.mujoco import MujocoBackend
    from bt_gasket.bench.scripted import run_motion

    twin = MujocoBackend("straight", seed=seed, freeze=freeze)
    points = [(0.3, 0.2), (-0.3, 0.2), (-0.3, -0.2), (0.3, -0.2)][: 2 if quick else 4]

    def go() -> None:
        for x, y in points:
            run_motion(twin, MoveTo(Pose(x, y, 0.08, 0.0), speed=0.1))

    out = _timed(go, twin)
    twin.close()
    return out


def _press_and_slide(quick: bool) -> dict[str, Any]:
    """A press to 40 N and a 20 N slide on a rope laid on the mouth; only the two contact
    motions are timed (the moves between them are transit)."""
    from bt_gasket.backends.base import MoveTo, Pose, PressUntil, Release, Slide
    from bt_gasket.backends.mujoco import MujocoBackend
    from bt_gasket.backends.mujoco.sampling import along_channel
    from bt_gasket.bench.scripted import across, run_motion
    from bt_gasket.evaluation.truth import score
    from bt_gasket.geometry.channels import Pose2D, straight

    ch = straight()
    pose = Pose2D(0.0, 0.05, 0.2)
    twin = MujocoBackend("straight", channel_pose=pose,
                         gasket_xy=along_channel(ch, pose, twin_vertices(), ch.length),
                         gasket_z=ch.height + 0.0085)
    p = ch.point_at(0.5, pose)
    yaw = across(ch.tangent_at(0.5, pose))
    run_motion(twin, MoveTo(Pose(p[0], p[1], ch.height + 0.01, yaw)))
    run_motion(twin, Release(width=0.0))
    results: dict[str, Any] = {}
    press = _timed(lambda: results.update(
        press=run_motion(twin, PressUntil(40.0, 0.04, 0.01))), twin)
    run_motion(twin, MoveTo(Pose(p[0], p[1], ch.height + 0.01, yaw)))
    path = ch.point_at(np.linspace(0.5, 0.7 if quick else 0.95, 30), pose)
    slide = _timed(lambda: results.update(
        slide=run_motion(twin, Slide.along(path, 20.0, 0.05), limit=60.0)), twin)
    sim = press["sim_s"] + slide["sim_s"]
    cpu = press["cpu_s"] + slide["cpu_s"]
    out: dict[str, Any] = {
        "sim_s": round(sim, 3), "cpu_s": round(cpu, 3), "rtf": round(sim / max(cpu, 1e-9), 2),
        "press_rtf": press["rtf"], "slide_rtf": slide["rtf"],
        "press_force_n": round(results["press"].info.get("peak_force", 0.0), 1),
        "slide_force_n": round(results["slide"].info.get("mean_force", 0.0), 2),
        "slide_force_std_n": round(results["slide"].info.get("force_std", 0.0), 2),
        "insertion": round(score(twin.truth()).insertion, 3),
    }
    twin.close()
    return out


def twin_vertices() -> int:
    from bt_gasket.backends.mujoco.params import RopeParams

    return RopeParams().vertices


def _sequence(seed: int, quick: bool, overrides: dict[str, float] | None = None,
              sleep: bool = False) -> dict[str, Any]:
    from bt_gasket.backends.mujoco import MujocoBackend
    from bt_gasket.bench.scripted import home, pick_place, press_at, slide_along

    twin = MujocoBackend("straight", seed=seed, overrides=overrides, sleep=sleep)
    truth = twin.truth()
    ch, pose, r = truth.channel, truth.pose, truth.rope_radius
    order = [0.5, 0.0, 1.0] if quick else [0.5, 0.0, 1.0, 0.25, 0.75]

    # Pair the gasket end nearer the channel's start with it, as the strategies do.
    v0 = truth.vertices[:, :2]
    start = ch.point_at(0.0, pose)
    flip = np.linalg.norm(v0[-1] - start) < np.linalg.norm(v0[0] - start)

    def go() -> None:
        for s in order:
            v = twin.truth().vertices  # stands in for perception in this benchmark
            i = round((1.0 - s if flip else s) * (len(v) - 1))
            a, b = v[max(i - 1, 0), :2], v[min(i + 1, len(v) - 1), :2]
            pick_place(twin, v[i], b - a, ch, pose, s, r)
            press_at(twin, ch, pose, s)
        slide_along(twin, ch, pose, 0.5, 1.0)
        slide_along(twin, ch, pose, 0.5, 0.0)
        home(twin)

    out: dict[str, Any] = _timed(go, twin)
    out.update({k: v for k, v in judge(twin).items() if not k.endswith("_bin")})
    out["frozen_share"] = round(twin.stats["frozen_steps"]
                                / max(twin.stats["frozen_steps"] + twin.stats["steps"], 1), 3)
    twin.close()
    return out


# The two ropes the speed figures are measured on: the default (121 vertices, E fitted to the
# same droop at that spacing, bend hysteresis yielding above 20 /m), on which the goals are
# judged, and the earlier 41-vertex elastic rope, for the cost of the fine one in the same run.
ROPES: dict[str, dict[str, float]] = {
    "rope_41": {"rope.vertices": 41, "rope.young": 1.0e6, "rope.yield_curvature": 0.0},
    "rope_default": {},
}
JUDGED_ROPE = "rope_default"
WHOLE_RUN_RTF = 10.0  # a whole Binary+ run, simulated s per CPU s, on the judged rope
WHOLE_RUN_CHANNELS = ("straight", "curved")
RATIO_GOAL = 1.10  # twin CPU / bare mj_step CPU for the same steps, press, slide and transit


def _versus_bare(quick: bool, seed: int, overrides: dict[str, float]) -> dict[str, Any]:
    """Twin against bare mj_step (bench/replay.py) in a press, a slide and a transit."""
    from bt_gasket.backends.base import MoveTo, Pose, PressUntil, Release, Slide
    from bt_gasket.backends.mujoco import MujocoBackend
    from bt_gasket.backends.mujoco.params import TwinParams, with_overrides
    from bt_gasket.backends.mujoco.sampling import along_channel
    from bt_gasket.bench.replay import versus_bare
    from bt_gasket.bench.scripted import across, run_motion
    from bt_gasket.geometry.channels import Pose2D, straight

    reps = 1 if quick else 2
    n = with_overrides(TwinParams(), overrides).rope.vertices
    ch = straight()
    pose = Pose2D(0.0, 0.05, 0.2)
    twin = MujocoBackend("straight", channel_pose=pose, overrides=overrides,
                         gasket_xy=along_channel(ch, pose, n, ch.length),
                         gasket_z=ch.height + 0.0085)
    p = ch.point_at(0.5, pose)
    yaw = across(ch.tangent_at(0.5, pose))
    above = Pose(p[0], p[1], ch.height + 0.01, yaw)
    run_motion(twin, MoveTo(above))
    run_motion(twin, Release(width=0.0))
    out: dict[str, Any] = {"vertices": n}
    out["press"] = versus_bare(
        twin, lambda: run_motion(twin, PressUntil(40.0, 0.04, 0.01)), reps)
    run_motion(twin, MoveTo(above))
    path = ch.point_at(np.linspace(0.5, 0.6 if quick else 0.7, 20), pose)
    out["slide"] = versus_bare(
        twin, lambda: run_motion(twin, Slide.along(path, 20.0, 0.05), limit=60.0), reps)
    twin.close()

    twin = MujocoBackend("straight", seed=seed, overrides=overrides)
    points = [(0.3, 0.2), (-0.3, 0.2)] if quick else [(0.3, 0.2), (-0.3, 0.2), (-0.3, -0.2)]

    def transit() -> None:
        for x, y in points:
            run_motion(twin, MoveTo(Pose(x, y, 0.08, 0.0), speed=0.1))

    twin.physics.freeze_enabled = False
    out["transit"] = versus_bare(twin, transit, reps)
    twin.physics.freeze_enabled = True
    out["transit_frozen"] = versus_bare(twin, transit, reps)
    twin.close()
    out["worst_ratio"] = max(out[k]["ratio"] for k in ("press", "slide", "transit"))
    contact_sim = out["press"]["sim_s"] + out["slide"]["sim_s"]
    contact_cpu = out["press"]["twin_cpu_s"] + out["slide"]["twin_cpu_s"]
    out["contact_rtf"] = round(contact_sim / max(contact_cpu, 1e-9), 2)
    return out


def _sleep_versus_awake(awake: dict[str, Any], asleep: dict[str, Any]) -> dict[str, Any]:
    """The sequence with MuJoCo's sleep on (an option, not the default), beside it awake."""
    return {
        "rtf": asleep["rtf"], "rtf_awake": awake["rtf"],
        "insertion": asleep.get("insertion"), "insertion_awake": awake.get("insertion"),
        "alignment": asleep.get("alignment"), "alignment_awake": awake.get("alignment"),
    }


def _whole_run(channel: str, seed: int, overrides: dict[str, float]) -> dict[str, Any]:
    """A whole Binary+ run (perception, planning, recovery, rendering) on the twin: its
    real-time factor on one core, start-up (scene build and settling) included."""
    from bt_gasket.backends.mujoco import MujocoBackend
    from bt_gasket.executive import run_tree
    from bt_gasket.tree import load_tree
    from bt_gasket.tree.shipped import resolve_tree

    cpu0, wall0 = time.process_time(), time.perf_counter()
    twin = MujocoBackend(channel, seed=seed, overrides=overrides)
    result = run_tree(load_tree(resolve_tree("binary_plus")), twin)
    cpu, wall = time.process_time() - cpu0, time.perf_counter() - wall0
    outcome = judge(twin)
    twin.close()
    sim = float(result.backend_time)
    return {
        "status": str(result.status), "ticks": int(result.ticks), "sim_s": round(sim, 2),
        "cpu_s": round(cpu, 2), "rtf": round(sim / max(cpu, 1e-9), 2),
        "rtf_wall": round(sim / max(wall, 1e-9), 2),
        "insertion_bin": outcome.get("insertion_bin"),
        "alignment_bin": outcome.get("alignment_bin"),
    }


def _frames(n: int) -> dict[str, float | str]:
    from bt_gasket.backends.mujoco import MujocoBackend

    twin = MujocoBackend("trapezoid", seed=0)
    twin.capture("overhead")  # context creation and first upload are not per-frame costs
    t0 = time.perf_counter()
    for _ in range(n):
        twin.capture("overhead")
    ms = (time.perf_counter() - t0) / n * 1000
    twin.close()
    return {"frame_ms": round(ms, 2), "frames": n, "size": "640x480"}


def run(args: argparse.Namespace) -> dict[str, Any]:
    quick = bool(getattr(args, "quick", False))
    seed = int(getattr(args, "seed", 0) or 0)
    n = getattr(args, "n", None) or (10 if quick else 50)
    figures: dict[str, Any] = {
        "settle": _settle(seed, quick),
        "transit_frozen": _transit(seed, quick, freeze=True),
        "transit_physics": _transit(seed, quick, freeze=False),
        "press_and_slide": _press_and_slide(quick),
        "sequence_binary_plus_like": _sequence(seed, quick),
        "render": _frames(int(n)),
        # --quick: today's rope only (the fine one costs 2-4x per contact step)
        "twin_vs_bare": {name: _versus_bare(quick, seed, ov) for name, ov in ROPES.items()
                         if not quick or not ov},
    }
    if not quick:  # the same scripted sequence and whole Binary+ runs on both ropes
        figures["sequence_by_rope"] = {name: _sequence(seed, quick, ov)
                                       for name, ov in ROPES.items()}
        figures["sequence_sleep_by_rope"] = {name: _sleep_versus_awake(
            figures["sequence_by_rope"][name], _sequence(seed, quick, ov, sleep=True))
            for name, ov in ROPES.items()}
        figures["whole_runs"] = {name: {ch: _whole_run(ch, seed, ov)
                                        for ch in WHOLE_RUN_CHANNELS}
                                 for name, ov in ROPES.items()}
    figures["goals"] = {
        "contact_rtf": {"goal": GOALS["contact_rtf"], "got": figures["press_and_slide"]["rtf"]},
        "transit_rtf": {"goal": GOALS["transit_rtf"], "got": figures["transit_frozen"]["rtf"]},
        "sequence_rtf": {"goal": GOALS["sequence_rtf"],
                         "got": figures["sequence_binary_plus_like"]["rtf"]},
        "frame_ms": {"goal": GOALS["frame_ms"], "got": figures["render"]["frame_ms"]},
        "twin_vs_bare_ratio": {"goal": RATIO_GOAL, "got": max(
            v["worst_ratio"] for v in figures["twin_vs_bare"].values())},
    }
    if not quick:
        runs = figures["whole_runs"]
        judged = min(r["rtf"] for r in runs[JUDGED_ROPE].values())
        coarse = min(r["rtf"] for r in runs["rope_41"].values())
        figures["goals"]["twin_vs_bare_ratio"]["rope"] = JUDGED_ROPE
        figures["goals"]["twin_vs_bare_ratio"]["got"] = (
            figures["twin_vs_bare"][JUDGED_ROPE]["worst_ratio"])
        figures["goals"]["twin_vs_bare_ratio"]["rope_41"] = (
            figures["twin_vs_bare"]["rope_41"]["worst_ratio"])
        figures["goals"]["whole_run_rtf"] = {
            "goal": max(WHOLE_RUN_RTF, coarse), "got": judged, "rope": JUDGED_ROPE,
            "rope_41": coarse, "note": "the worse of straight and curved; the goal is "
            f"{WHOLE_RUN_RTF:g} and not below the 41-vertex rope's figure of the same run"}
    figures["note"] = ("rtf: simulated s per CPU s of this process (one core); rtf_wall: per "
                       "wall s; MuJoCo " + _mujoco_version() + ", dt " + _timestep())
    return figures


def _mujoco_version() -> str:
    import mujoco

    return str(mujoco.__version__)


def _timestep() -> str:
    from bt_gasket.backends.mujoco.params import SolverParams

    return f"{SolverParams().timestep * 1000:g} ms"

