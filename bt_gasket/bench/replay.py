"""The twin's own cost per step: its CPU time against bare `mj_step` replaying the same steps.

A phase (a press, a slide, a transit) is run three ways from one saved state: once recording
the inputs of every step (mocap pose and actuator targets), then timed through the Backend
protocol as a skill drives it, then as a bare loop that only sets those inputs and calls
`mj_step`. The ratio of the two CPU times is what the twin's Python (controllers, freeze
check, health check, polling) adds to MuJoCo for the same simulated work; 1.0 is free.
Frozen steps cost no `mj_step` in the twin but one in the replay, so a frozen transit's
ratio falls below 1.
"""

from __future__ import annotations

import copy
import time
from collections.abc import Callable
from typing import Any

import mujoco
import numpy as np


class _Saved:
    """Everything a phase changes in a twin, so it can run again from the same state."""

    def __init__(self, twin: Any) -> None:
        physics = twin.physics
        self.data = copy.copy(physics.data)
        self.body_pos = physics.model.body_pos.copy()  # plasticity moves the rest shape
        self.rest = physics.rope.rest.copy()
        self.frozen = physics.frozen
        self.debt = twin._time_debt
        self.stats = dict(physics.stats)

    def restore(self, twin: Any) -> None:
        physics = twin.physics
        mujoco.mj_copyData(physics.data, physics.model, self.data)
        physics.model.body_pos[:] = self.body_pos
        physics.rope.rest[:] = self.rest
        physics.frozen = self.frozen
        physics.state_written()
        physics.broken = None
        twin._time_debt = self.debt
        twin._motion = None
        physics.stats.update(self.stats)


def _record(twin: Any, phase: Callable[[], Any]) -> list[tuple[np.ndarray, ...]]:
    """The inputs of every step of the phase, in order (the twin runs it once)."""
    physics = twin.physics
    d = physics.data
    inputs: list[tuple[np.ndarray, ...]] = []
    step = physics.step

    def recording() -> None:
        step()
        inputs.append((d.mocap_pos.copy(), d.mocap_quat.copy(), d.ctrl.copy()))

    physics.step = recording  # an instance attribute shadows the method for this run only
    try:
        phase()
    finally:
        del physics.step
    return inputs


def _bare(model: mujoco.MjModel, start: mujoco.MjData,
          inputs: list[tuple[np.ndarray, ...]]) -> tuple[float, mujoco.MjData]:
    d = copy.copy(start)
    t0 = time.process_time()
    for pos, quat, ctrl in inputs:
        d.mocap_pos[:] = pos
        d.mocap_quat[:] = quat
        d.ctrl[:] = ctrl
        mujoco.mj_step(model, d)
    return time.process_time() - t0, d


def versus_bare(twin: Any, phase: Callable[[], Any], reps: int = 2) -> dict[str, Any]:
    """Run `phase` (a callable driving `twin` through the protocol) and time it against bare
    `mj_step`; the twin is left where the phase ends."""
    saved = _Saved(twin)
    inputs = _record(twin, phase)
    end = copy.copy(twin.physics.data)
    frozen = twin.physics.stats["frozen_steps"] - saved.stats["frozen_steps"]
    twin_cpu, bare_cpu = [], []
    same = True
    bare_end = end
    for _ in range(max(reps, 1)):
        saved.restore(twin)
        t0 = time.process_time()
        phase()
        twin_cpu.append(time.process_time() - t0)
        same = same and bool(np.array_equal(twin.physics.data.qpos, end.qpos))
        cpu, bare_end = _bare(twin.physics.model, saved.data, inputs)
        bare_cpu.append(cpu)
    best_twin, best_bare = min(twin_cpu), min(bare_cpu)
    sim = len(inputs) * twin.physics.dt
    return {
        "steps": len(inputs), "frozen_steps": int(frozen), "sim_s": round(sim, 3),
        "twin_cpu_s": round(best_twin, 4), "bare_cpu_s": round(best_bare, 4),
        "ratio": round(best_twin / max(best_bare, 1e-9), 3),
        "twin_us_per_step": round(best_twin / max(len(inputs), 1) * 1e6, 1),
        "bare_us_per_step": round(best_bare / max(len(inputs), 1) * 1e6, 1),
        "repeatable": same,
        # Without frozen steps the twin is mj_step on these inputs and nothing else: the
        # replay must end in the very same state.
        "replay_matches": bool(np.array_equal(bare_end.qpos, end.qpos)),
    }
