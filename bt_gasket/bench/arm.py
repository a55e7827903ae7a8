"""`bt-gasket bench arm`: the twin with the UR arm against the floating hand, in one run.

For each channel and seed, a shipped tree (trees/binary_plus.yaml) runs twice on the same
scene, with `--arm none` and `--arm ur5` one after the other, so both see the same machine
load. Per run: the outcome bins (scored from the twin's truth), the plan steps done, the
status, the arm's refusals and the real-time factor (simulated seconds per second of this
process's CPU time, the wall-clock one beside it). Also, per scene: how many overhead-camera
pixels the arm covers and how far perception's estimates move with it in view, from home
(where the shipped trees take every look) and from two poses over the table.
`--twin-param KEY=VALUE` sets the twin for every run (e.g. the 41-vertex rope).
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


def _one(tree: str, channel: str, seed: int, arm: str, time_limit: float,
         overrides: dict[str, float]) -> dict[str, Any]:
    from bt_gasket.backends.mujoco import MujocoBackend
    from bt_gasket.evaluation.truth import judge
    from bt_gasket.executive import run_tree
    from bt_gasket.tree import load_tree
    from bt_gasket.tree.shipped import resolve_tree

    root = load_tree(resolve_tree(tree))
    cpu0, wall0 = time.process_time(), time.perf_counter()
    twin = MujocoBackend(channel, seed=seed, arm=arm, overrides=overrides)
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


LOOK_Z = 0.15  # m: the tool's height over the table at the looks away from home


def _looks(channel: str, seed: int, overrides: dict[str, float]) -> dict[str, Any]:
    """Perception on the same scene without and with the arm: from home (where every look of
    the shipped trees is taken), then with the tool over the channel's middle and over the
    gasket's middle (looks the trees never take: what the arm would hide there)."""
    from bt_gasket.backends.base import MoveTo, Pose
    from bt_gasket.backends.mujoco import MujocoBackend

    twins = {arm: MujocoBackend(channel, seed=seed, arm=arm, overrides=overrides)
             for arm in ARMS}
    try:
        truth = twins["none"].truth()
        rope = np.asarray(truth.vertices)
        poses = {"home": None,
                 "over channel": Pose(float(truth.pose.x), float(truth.pose.y), LOOK_Z, 0.0),
                 "over gasket": Pose(float(rope[:, 0].mean()), float(rope[:, 1].mean()),
                                     LOOK_Z, 0.0)}
        out: dict[str, Any] = {}
        for name, pose in poses.items():
            if pose is not None:
                for twin in twins.values():
                    _move(twin, MoveTo(pose, speed=0.25))
            out[name] = _compare({arm: twin.capture("overhead") for arm, twin in twins.items()})
        return out
    finally:
        for twin in twins.values():
            twin.close()


def _move(twin: Any, motion: Any) -> None:
    handle = twin.start(motion)
    for _ in range(500):
        if handle.poll()[0].name != "RUNNING":
            return
        twin.advance(0.02)


def _compare(frames: dict[str, Any]) -> dict[str, Any]:
    """Pixels the arm covers, and how far perception's estimates move with it in view."""
    from bt_gasket.perception import perceive_scene

    a, b = frames["none"].image.astype(int), frames["ur5"].image.astype(int)
    e0, e1 = (perceive_scene(frames[arm]) for arm in ARMS)
    out: dict[str, Any] = {"arm_pixels": int((np.abs(a - b).max(axis=2) > 8).sum()),
                           "image_pixels": int(a.shape[0] * a.shape[1]),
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
    from bt_gasket.backends.mujoco.options import parse_overrides

    channels = list(args.channel) or ["straight", "curved"]
    n = args.n or 3
    limit = 120.0 if args.quick else 600.0
    overrides = parse_overrides(list(getattr(args, "twin_param", []) or []))
    seeds = range(args.seed, args.seed + n)
    out: dict[str, Any] = {"tree": TREE, "time_limit_s": limit, "twin_param": overrides,
                           "runs": {}, "looks": {}}
    cpu = {arm: 0.0 for arm in ARMS}
    sim = {arm: 0.0 for arm in ARMS}
    same = 0
    for channel in channels:
        for seed in seeds:
            looks = _looks(channel, seed, overrides)
            out["looks"][f"{channel}/{seed}"] = looks
            print(json.dumps({f"looks {channel}/{seed}": looks}), file=sys.stderr, flush=True)
            pair = {arm: _one(TREE, channel, seed, arm, limit, overrides) for arm in ARMS}
            out["runs"][f"{channel}/{seed}"] = pair
            print(json.dumps({f"{channel}/{seed}": pair}), file=sys.stderr, flush=True)
            for arm in ARMS:
                cpu[arm] += pair[arm]["cpu_s"]
                sim[arm] += pair[arm]["sim_s"]
            same += all(pair["none"][k] == pair["ur5"][k]
                        for k in ("alignment_bin", "insertion_bin"))
    rtf = {arm: sim[arm] / max(cpu[arm], 1e-9) for arm in ARMS}
    out["same_bins"] = f"{same}/{len(out['runs'])}"
    out["rtf_none"] = round(rtf["none"], 2)
    out["rtf_ur5"] = round(rtf["ur5"], 2)
    out["rtf_cost_percent"] = round(100 * (1 - rtf["ur5"] / max(rtf["none"], 1e-9)), 1)
    return out
