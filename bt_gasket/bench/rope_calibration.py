"""Calibration experiments of the twin, and the sensitivity table of docs/twin.md.

Each experiment is a small, deterministic physical test a user can repeat on the real
gasket to calibrate the twin against it:

* droop: a 20 cm overhang of the rope, clamped level, sags under its own weight (bending
  stiffness);
* mouth: the rope laid on the straight channel's mouth and left alone for 2 s (interference
  and wall friction: it should stay out);
* press: a 40 N press at the middle of that rope (where it ends, how much seats);
* slide: then a 20 N slide over 27 cm (force held, how much is inserted after it).

`python -m bt_gasket.bench.rope_calibration` prints the table for the default
parameters and one change at a time; `... calibration strategies [SEEDS]` runs the authors'
three procedures open loop, with the true gasket standing in for perception, so that the
twin's physics is compared without any skill, perception or recovery code in the way.
"""

from __future__ import annotations

import math
import sys
from typing import Any

import numpy as np

from bt_gasket.backends.base import MoveTo, Pose, PressUntil, Release, Slide
from bt_gasket.backends.mujoco.backend import MujocoBackend
from bt_gasket.backends.mujoco.params import TwinParams, with_overrides
from bt_gasket.backends.mujoco.sampling import along_channel
from bt_gasket.bench.scripted import (
    across,
    home,
    pick_place,
    press_at,
    run_motion,
    slide_along,
)
from bt_gasket.errors import SafetyLimitError, SimulationDivergedError
from bt_gasket.evaluation import truth as metrics
from bt_gasket.evaluation.truth import judge
from bt_gasket.geometry.channels import Pose2D, straight
from bt_gasket.geometry.paths import resample
from bt_gasket.planning.orders import STRATEGIES, open_order

VARIANTS: tuple[dict[str, float], ...] = (
    {},
    {"rope.young": 1e5},
    {"rope.young": 3e6},
    {"rope.radius": 0.0064},
    {"rope.radius": 0.0067},
    {"friction.channel": 0.15},
    {"friction.channel": 0.6},
    {"solver.timestep": 0.002, "solver.solref": 0.004},
)


def droop(params: TwinParams, overhang: float = 0.2) -> float:
    """Sag (m) of the tip of a level-clamped overhang under its own weight (the twin's own test)."""
    from bt_gasket.backends.mujoco.rope import droop as rope_droop

    return rope_droop(params, overhang)


def channel_tests(params: TwinParams) -> dict[str, float]:
    """Mouth, press and slide on a straight channel; the figures of the sensitivity table."""
    ch = straight()
    pose = Pose2D(0.0, 0.05, 0.0)
    xy = along_channel(ch, pose, params.rope.vertices, params.rope.length)
    twin = MujocoBackend("straight", channel_pose=pose, gasket_xy=xy,
                         gasket_z=ch.height + params.rope.radius + 0.002, params=params)
    out: dict[str, float] = {}
    twin.advance(2.0)
    out["mouth_insertion"] = metrics.score(twin.truth()).insertion
    out["mouth_axis_above_rim_mm"] = 1000 * (float(np.median(twin.truth().vertices[:, 2]))
                                             - ch.height)
    p = ch.point_at(0.5, pose)
    yaw = across(ch.tangent_at(0.5, pose))
    run_motion(twin, MoveTo(Pose(p[0], p[1], ch.height + 0.01, yaw)))
    run_motion(twin, Release(width=0.0))
    press = run_motion(twin, PressUntil(40.0, 0.04, 0.01))
    out["press_contact_mm_from_rim"] = 1000 * (press.info.get("contact_z", math.nan) - ch.height)
    v = twin.truth().vertices
    out["press_seated_cm"] = 100 * float(
        metrics.inserted_mask(resample(v, metrics.SAMPLES), ch, pose, params.rope.radius).mean()
        * params.rope.length)
    run_motion(twin, MoveTo(Pose(p[0], p[1], ch.height + 0.01, yaw)))
    path = ch.point_at(np.linspace(0.5, 0.9, 30), pose)
    slide = run_motion(twin, Slide.along(path, 20.0, 0.05), limit=60.0)
    out["slide_force_n"] = slide.info.get("mean_force", math.nan)
    out["slide_std_n"] = slide.info.get("force_std", math.nan)
    out["slide_insertion"] = metrics.score(twin.truth()).insertion
    twin.close()
    return out


def sensitivity(variants: tuple[dict[str, float], ...] = VARIANTS) -> list[dict[str, Any]]:
    rows = []
    for change in variants:
        params = with_overrides(TwinParams(), change)
        row: dict[str, Any] = {"change": ", ".join(f"{k}={v:g}" for k, v in change.items())
                               or "defaults"}
        row["droop_cm"] = 100 * droop(params)
        row.update(channel_tests(params))
        rows.append(row)
    return rows


def markdown(rows: list[dict[str, Any]]) -> str:
    cols = ["change", "droop_cm", "mouth_insertion", "mouth_axis_above_rim_mm",
            "press_contact_mm_from_rim", "press_seated_cm", "slide_force_n", "slide_std_n",
            "slide_insertion"]
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for r in rows:
        cells = [r[c] if isinstance(r[c], str) else f"{r[c]:.2f}" for c in cols]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


# The plans' own orders (bt_gasket.planning.orders, after the authors' code with 8 points;
# unidirectional also places the far end, 1, where the authors' loop stopped at 7/8).
ORDERS: dict[str, list[float]] = {name: list(open_order(name).places) for name in STRATEGIES}
PRESSES: dict[str, list[float]] = {name: list(open_order(name).presses) for name in STRATEGIES}
SLIDES: dict[str, list[tuple[float, float]]] = {
    name: list(open_order(name).slides) for name in STRATEGIES}


def strategy_trial(strategy: str, seed: int, overrides: dict[str, float] | None = None,
                   channel: str = "straight") -> dict[str, Any]:
    """One open-loop run of a strategy on a randomised scene; outcome and misses."""
    twin = MujocoBackend(channel, seed=seed, overrides=overrides or {})
    truth = twin.truth()
    ch, pose, r = truth.channel, truth.pose, truth.rope_radius
    start = ch.point_at(0.0, pose)
    flip = bool(np.linalg.norm(truth.vertices[-1, :2] - start)
                < np.linalg.norm(truth.vertices[0, :2] - start))
    misses = 0
    for s in ORDERS[strategy]:
        v = twin.truth().vertices
        i = round((1.0 - s if flip else s) * (len(v) - 1))
        tangent = v[min(i + 1, len(v) - 1), :2] - v[max(i - 1, 0), :2]
        try:
            picked = pick_place(twin, v[i], tangent, ch, pose, s, r).status.name == "SUCCESS"
        except SafetyLimitError:  # the rope was flung out of reach: open loop moves on
            picked = False
        misses += not picked
        press_at(twin, ch, pose, s)
        home(twin)
    # Reinforcing presses, as the plans': i/8 for i = 0..8 after unidirectional and Binary+,
    # the placement order after binary (the authors' code).
    for s in PRESSES[strategy]:
        press_at(twin, ch, pose, s)
    for s0, s1 in SLIDES[strategy]:
        slide_along(twin, ch, pose, s0, s1)
    home(twin)
    out = {"strategy": strategy, "seed": seed, "misses": misses, "sim_s": twin.clock.now()}
    out.update(judge(twin))
    twin.close()
    return out


def _trial(job: tuple[str, int, dict[str, float]]) -> dict[str, Any]:
    try:
        return strategy_trial(*job)
    except SimulationDivergedError as exc:  # reported in the table, not hidden
        return {"strategy": job[0], "seed": job[1], "misses": 0, "alignment": math.nan,
                "insertion": math.nan, "diverged": str(exc)}


def strategies(seeds: int = 4, variants: tuple[dict[str, float], ...] = (
        {}, {"rope.young": 1e5})) -> str:
    """Markdown: insertion per seed of each strategy under each variant (2 processes)."""
    from multiprocessing import get_context

    jobs = [(name, seed, change) for change in variants for name in ORDERS
            for seed in range(seeds)]
    with get_context("spawn").Pool(2) as pool:
        results = pool.map(_trial, jobs)
    lines = ["| change | strategy | insertion per seed | success (>= 0.75) | alignment (mean) "
             "| missed picks |", "|---|---|---|---|---|---|"]
    for change in variants:
        label = ", ".join(f"{k}={v:g}" for k, v in change.items()) or "defaults"
        for name in ORDERS:
            rows = [r for (n, _s, c), r in zip(jobs, results, strict=True)
                    if n == name and c == change]
            ins = " ".join(f"{r['insertion']:.2f}" for r in rows)
            ok = sum(r["insertion"] >= 0.75 for r in rows)
            align = np.mean([r["alignment"] for r in rows])
            miss = sum(r["misses"] for r in rows)
            lines.append(f"| {label} | {name} | {ins} | {ok}/{len(rows)} | {align:.2f} | {miss} |")
    return "\n".join(lines)


if __name__ == "__main__":
    if len(sys.argv) > 1 and sys.argv[1] == "strategies":
        print(strategies(int(sys.argv[2]) if len(sys.argv) > 2 else 4))
    else:
        print(markdown(sensitivity()))
    sys.exit(0)
