"""`bt-gasket bench arm`: the twin with the UR arm against the floating hand, in one run.

For each channel and seed, a shipped tree (trees/binary_plus.yaml) runs twice on the same
scene, with `--arm none` and `--arm ur5` one after the other, so both see the same machine
load. Per run: the outcome bins (scored from the twin's truth), the plan steps done, the
status, the arm's refusals and the real-time factor (simulated seconds per second of this
process's CPU time, the wall-clock one beside it). Also, from home: how many overhead-camera
pixels the arm covers and whether perception's estimates change with the arm in view.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from typing import Any

import numpy as np

ARMS = ("none", "ur5")
TREE = "binary_plus"


def _one(tree: str, channel: str, seed: int, arm: str, time_limit: float) -> dict[str, Any]:
    from bt_gasket.backends.mujoco import MujocoBackend
    from bt_gasket.evaluation.truth import judge
    from bt_gasket.executive import run_tree
    from bt_gasket.tree import load_tree
    from bt_gasket.tree.shipped import resolve_tree

    root = load_tree(resolve_tree(tree))
    cpu0, wall0 = time.process_time(), time.perf_counter()
    twin = MujocoBackend(channel, seed=seed, arm=arm)
    try:
        result = run_tree(root, twin, time_limit=time_limit)
        cpu = time.process_time() - cpu0
        wall = time.perf_counter() - wall0
        outcome = judge(twin)
        sim = twin.clock.now()
        refusals = twin.arm.refusals if twin.arm is not None else 0
    finally:
        twin.close()
    steps = f"{result.counters.get('plan_steps_done', 0)}/{result.counters.get('plan_steps', 0)}"
    return {"status": result.status, "reason": result.reason[:120],
            "alignment_bin": outcome.get("alignment_bin"),
            "insertion_bin": outcome.get("insertion_bin"),
            "alignment": round(float(outcome.get("alignment", 0.0)), 3),  # type: ignore[arg-type]
            "insertion": round(float(outcome.get("insertion", 0.0)), 3),  # type: ignore[arg-type]
            "plan_steps": steps, "refusals": refusals, "sim_s": round(sim, 1),
            "cpu_s": round(cpu, 1), "rtf": round(sim / max(cpu, 1e-9), 2),
            "rtf_wall": round(sim / max(wall, 1e-9), 2)}


def _looks(channel: str, seed: int) -> dict[str, Any]:
    """Pixels the arm covers in the overhead view from home, and perception with it there."""
    from bt_gasket.backends.mujoco import MujocoBackend
    from bt_gasket.perception import perceive_scene

    frames, estimates = {}, {}
    for arm in ARMS:
        twin = MujocoBackend(channel, seed=seed, arm=arm)
        try:
            frames[arm] = twin.capture("overhead")
            estimates[arm] = perceive_scene(frames[arm])
        finally:
            twin.close()
    a, b = frames["none"].image.astype(int), frames["ur5"].image.astype(int)
    covered = int((np.abs(a - b).max(axis=2) > 8).sum())
    e0, e1 = estimates["none"], estimates["ur5"]
    out: dict[str, Any] = {"arm_pixels": covered, "image_pixels": int(a.shape[0] * a.shape[1]),
                           "errors_none": list(e0.errors), "errors_ur5": list(e1.errors)}
    if e0.channel is not None and e1.channel is not None:
        c0, c1 = e0.channel.pose, e1.channel.pose
        out["channel_shift_mm"] = round(1000 * float(np.hypot(c1.x - c0.x, c1.y - c0.y)), 2)
    if e0.gasket is not None and e1.gasket is not None:
        out["gasket_max_shift_mm"] = round(1000 * _max_shift(
            e0.gasket.estimate.centreline, e1.gasket.estimate.centreline), 2)
    return out


def _max_shift(p: np.ndarray, q: np.ndarray) -> float:
    if len(p) != len(q):
        return float("inf")
    return float(np.linalg.norm(np.asarray(p) - np.asarray(q), axis=1).max())


def run(args: argparse.Namespace) -> dict[str, Any]:
    channels = list(args.channel) or ["straight", "curved"]
    n = args.n or 3
    limit = 120.0 if args.quick else 600.0
    out: dict[str, Any] = {"tree": TREE, "time_limit_s": limit, "runs": {}, "looks": {}}
    cpu = {arm: 0.0 for arm in ARMS}
    sim = {arm: 0.0 for arm in ARMS}
    same = 0
    for channel in channels:
        for seed in range(args.seed, args.seed + n):
            pair = {arm: _one(TREE, channel, seed, arm, limit) for arm in ARMS}
            out["runs"][f"{channel}/{seed}"] = pair
            print(json.dumps({f"{channel}/{seed}": pair}), file=sys.stderr, flush=True)
            for arm in ARMS:
                cpu[arm] += pair[arm]["cpu_s"]
                sim[arm] += pair[arm]["sim_s"]
            same += all(pair["none"][k] == pair["ur5"][k]
                        for k in ("alignment_bin", "insertion_bin"))
        out["looks"][channel] = _looks(channel, args.seed)
    rtf = {arm: sim[arm] / max(cpu[arm], 1e-9) for arm in ARMS}
    out["same_bins"] = f"{same}/{len(out['runs'])}"
    out["rtf_none"] = round(rtf["none"], 2)
    out["rtf_ur5"] = round(rtf["ur5"], 2)
    out["rtf_cost_percent"] = round(100 * (1 - rtf["ur5"] / max(rtf["none"], 1e-9)), 1)
    return out
