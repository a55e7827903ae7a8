"""Scripted motion sequences through the Backend protocol only, as a skill would drive them.

Used by the twin's benchmark, its calibration experiments and tests, and handy for
calibrating the twin without a tree: each helper starts a motion, advances the backend one
20 ms control period at a time, and polls until it ends. Skills never do this (they return
RUNNING instead); nothing here reads ground truth except where a caller passes points in.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from bt_gasket.backends.base import (
    Backend,
    Grasp,
    Home,
    Motion,
    MoveTo,
    Pose,
    PressUntil,
    Release,
    Slide,
    Status,
)
from bt_gasket.geometry.channels import ChannelDef, Pose2D

PERIOD = 0.02
# Heights for the twin's tool (docs/twin.md, "Heights for skills"): TCP = lower edge of the
# jaw tips. A rope of radius r on the table is gripped with the tips 3.5 mm below its axis.
APPROACH_CLEARANCE = 0.03
GRASP_BELOW_AXIS = 0.0035
PLACE_ABOVE_RIM = 0.001  # TCP over the rim when releasing: the held rope sits on the mouth


@dataclass
class Result:
    status: Status
    feedback: str
    info: dict[str, float]
    sim_time: float


def run_motion(backend: Backend, motion: Motion, limit: float = 30.0,
               period: float = PERIOD) -> Result:
    """Start a motion and advance until it ends or `limit` seconds of backend time pass."""
    handle = backend.start(motion)
    t0 = backend.clock.now()
    status, feedback = handle.poll()
    while status == Status.RUNNING:
        if backend.clock.now() - t0 > limit:
            handle.cancel()
            status, feedback = handle.poll()
            break
        backend.advance(period)
        status, feedback = handle.poll()
    return Result(status, feedback, dict(handle.info), backend.clock.now() - t0)


def across(tangent: np.ndarray) -> float:
    """Tool yaw that closes the jaws across a rope or channel with this tangent."""
    return math.atan2(float(tangent[1]), float(tangent[0])) + math.pi / 2


def press_at(backend: Backend, channel: ChannelDef, pose: Pose2D, s: float,
             force_n: float = 40.0) -> Result:
    """Closed jaws above channel point s, press to force_n, rise again."""
    p = channel.point_at(s, pose)
    yaw = across(channel.tangent_at(s, pose))
    above = channel.height + APPROACH_CLEARANCE
    run_motion(backend, MoveTo(Pose(p[0], p[1], above, yaw)))
    run_motion(backend, Release(width=0.0))
    run_motion(backend, MoveTo(Pose(p[0], p[1], channel.height + 0.01, yaw)))
    result = run_motion(backend, PressUntil(force_n=force_n, max_travel=0.04, speed=0.01))
    run_motion(backend, MoveTo(Pose(p[0], p[1], above, yaw)))
    return result


def pick_place(backend: Backend, pick_xyz: Sequence[float], pick_tangent: Sequence[float],
               channel: ChannelDef, pose: Pose2D, s: float, rope_radius: float) -> Result:
    """Grasp the rope at a point, carry it over channel point s, lower it onto the mouth and
    release; returns the grasp's result (FAILURE when it missed)."""
    x, y, z = (float(v) for v in pick_xyz)
    yaw = across(np.asarray(pick_tangent, dtype=float))
    run_motion(backend, Release())
    run_motion(backend, MoveTo(Pose(x, y, z + APPROACH_CLEARANCE, yaw)))
    run_motion(backend, MoveTo(Pose(x, y, z - GRASP_BELOW_AXIS, yaw), speed=0.05))
    grasp = run_motion(backend, Grasp())
    if grasp.status != Status.SUCCESS:
        run_motion(backend, MoveTo(Pose(x, y, z + APPROACH_CLEARANCE, yaw)))
        return grasp
    run_motion(backend, MoveTo(Pose(x, y, z + APPROACH_CLEARANCE, yaw)))
    p = channel.point_at(s, pose)
    place_yaw = across(channel.tangent_at(s, pose))
    lift = channel.height + APPROACH_CLEARANCE
    run_motion(backend, MoveTo(Pose(p[0], p[1], lift, place_yaw)))
    run_motion(backend, MoveTo(Pose(p[0], p[1], channel.height + PLACE_ABOVE_RIM, place_yaw),
                               speed=0.05))
    run_motion(backend, Release())
    run_motion(backend, MoveTo(Pose(p[0], p[1], lift, place_yaw)))
    return grasp


def slide_along(backend: Backend, channel: ChannelDef, pose: Pose2D, s0: float, s1: float,
                force_n: float = 20.0, speed: float = 0.05) -> Result:
    """Closed jaws above s0, then slide along the centreline to s1 holding force_n."""
    path = channel.point_at(np.linspace(s0, s1, max(2, int(abs(s1 - s0) * 60) + 2)), pose)
    p = path[0]
    yaw = across(channel.tangent_at(s0, pose))
    run_motion(backend, MoveTo(Pose(p[0], p[1], channel.height + APPROACH_CLEARANCE, yaw)))
    run_motion(backend, Release(width=0.0))
    run_motion(backend, MoveTo(Pose(p[0], p[1], channel.height + 0.01, yaw)))
    result = run_motion(backend, Slide.along(path, force_n, speed), limit=60.0)
    end = path[-1]
    run_motion(backend, MoveTo(Pose(end[0], end[1], channel.height + APPROACH_CLEARANCE,
                                    backend.tcp_pose().yaw)))
    return result


def home(backend: Backend) -> Result:
    return run_motion(backend, Home())


def state_hash(backend: Backend) -> str:
    """A digest of the twin's whole simulated state (qpos, qvel and the rope's rest shape,
    which the bend hysteresis moves): equal digests after the same script mean a speed-up
    changed nothing it simulates, bit for bit."""
    import hashlib

    physics = backend.physics  # type: ignore[attr-defined]
    digest = hashlib.sha256()
    for array in (physics.data.qpos, physics.data.qvel, physics.rope.rest):
        digest.update(np.ascontiguousarray(array, dtype=np.float64).tobytes())
    return digest.hexdigest()[:16]


def sequence_hash(channel: str, seed: int, overrides: dict[str, float] | None = None,
                  presses: Sequence[float] = (0.5, 0.0, 1.0, 0.25, 0.75),
                  slides: Sequence[tuple[float, float]] = ((0.5, 1.0), (0.5, 0.0))) -> str:
    """The state digest after the twin bench's Binary+-like script (a pick-place-press at
    each channel fraction in `presses`, the slides (from, to), home) on the seed's scene, the
    true gasket standing in for perception."""
    from bt_gasket.backends.mujoco import MujocoBackend

    twin = MujocoBackend(channel, seed=seed, overrides=overrides)
    truth = twin.truth()
    ch, pose, r = truth.channel, truth.pose, truth.rope_radius
    v0 = truth.vertices[:, :2]
    start = ch.point_at(0.0, pose)
    flip = np.linalg.norm(v0[-1] - start) < np.linalg.norm(v0[0] - start)
    for s in presses:
        v = twin.truth().vertices
        i = round((1.0 - s if flip else s) * (len(v) - 1))
        a, b = v[max(i - 1, 0), :2], v[min(i + 1, len(v) - 1), :2]
        pick_place(twin, v[i], b - a, ch, pose, s, r)
        press_at(twin, ch, pose, s)
    for s0, s1 in slides:
        slide_along(twin, ch, pose, s0, s1)
    home(twin)
    digest = state_hash(twin)
    twin.close()
    return digest


def stability_run(channel: str, seed: int, overrides: dict[str, float] | None = None) -> str:
    """One randomised stability trial of the twin's rope: the seed's dropped gasket settles on
    the table; then the same rope, laid on the mouth of the channel from a random arc
    fraction, settles there and takes a 40 N press at a random point. Returns "ok" or the
    divergence message."""
    from bt_gasket.backends.mujoco import MujocoBackend
    from bt_gasket.backends.mujoco.rope import lay_along_groove
    from bt_gasket.errors import SimulationDivergedError

    rng = np.random.default_rng(10_000 + seed)
    try:
        dropped = MujocoBackend(channel, seed=seed, overrides=overrides, image_size=(64, 48))
        pose, params = dropped.channel_pose, dropped.params
        dropped.close()
        ch = dropped.channel
        xy = lay_along_groove(ch, pose, params.rope.vertices, params.rope.length,
                              start_s=float(rng.uniform(0.0, 1.0)) if ch.closed else 0.0)
        twin = MujocoBackend(channel, seed=seed, channel_pose=pose, gasket_xy=xy,
                             gasket_z=ch.height + params.rope.radius + 0.002,
                             overrides=overrides, image_size=(64, 48))
        press_at(twin, ch, pose, float(rng.uniform(0.1, 0.9)))
        twin.advance(0.5)
        twin.close()
    except SimulationDivergedError as exc:
        return str(exc)
    return "ok"


def main(argv: Sequence[str] | None = None) -> None:
    """`python -m bt_gasket.bench.scripted stability RUNS [KEY=VALUE ...]`: RUNS seeds per
    channel of stability_run at the defaults (plus overrides); prints the divergence rate.
    `... hash CHANNEL SEED [KEY=VALUE ...]`: prints sequence_hash (compare it before and
    after a change that must not change the simulation)."""
    import sys

    from bt_gasket.geometry.channels import CHANNEL_KINDS

    args = list(sys.argv[1:] if argv is None else argv)
    usage = ("usage: python -m bt_gasket.bench.scripted stability RUNS [KEY=VALUE ...] | "
             "hash CHANNEL SEED [KEY=VALUE ...]")
    if len(args) >= 3 and args[0] == "hash":
        try:
            seed, extra = int(args[2]), {k: float(v) for k, _, v in
                                         (a.partition("=") for a in args[3:])}
        except ValueError as exc:
            raise SystemExit(f"{usage} ({exc})") from None
        print(sequence_hash(args[1], seed, extra or None))
        return
    if len(args) < 2 or args[0] != "stability":
        raise SystemExit(usage)
    runs = int(args[1])
    overrides = {k: float(v) for k, _, v in (a.partition("=") for a in args[2:])}
    diverged = 0
    for kind in CHANNEL_KINDS:
        for seed in range(runs):
            outcome = stability_run(kind, seed, overrides)
            diverged += outcome != "ok"
            print(f"{kind} seed {seed}: {outcome}", flush=True)
    total = runs * len(CHANNEL_KINDS)
    print(f"diverged {diverged} of {total}")


if __name__ == "__main__":
    main()
