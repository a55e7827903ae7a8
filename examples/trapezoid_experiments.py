"""Two twin experiments behind the anchored zipper (docs/strategies.md), for re-running them.

    python examples/trapezoid_experiments.py mouth     # a gasket laid round the trapezoid
    python examples/trapezoid_experiments.py anchor    # the first placement, aligned or not

`mouth` lays the whole gasket along the trapezoid's centreline, once seated in the groove and
once resting on the mouth, lets the twin settle it and run 3 s more, and prints alignment and
insertion: only the seated one stays. `anchor` lays one gasket point on the long side's middle
and presses it, once the gasket's middle (the paper's first step) and once the point whose
heading needs the least turn, and prints how many rope vertices end seated. Ground truth is
read to choose the points and to score; the motions go through the Backend protocol only.
"""

from __future__ import annotations

import argparse
import math

import numpy as np

from bt_gasket.backends.base import Grasp, MoveTo, Pose, PressUntil, Release
from bt_gasket.backends.mujoco import MujocoBackend
from bt_gasket.backends.mujoco.sampling import along_channel
from bt_gasket.bench.scripted import across, run_motion
from bt_gasket.evaluation.truth import judge
from bt_gasket.geometry.channels import Pose2D, channel_def

# These experiments are the corner study of the 41-vertex elastic rope (the twin's default
# before issue 12; the vertex numbers below name its vertices), so they build that rope.
COARSE = {"rope.vertices": 41, "rope.young": 1.0e6, "rope.yield_curvature": 0.0}
LONG_MIDDLE = 5 / 26.5  # perimeter fraction of the long side's middle (10 in of 26.5 in)


def mouth() -> None:
    ch = channel_def("trapezoid")
    pose = Pose2D(0.0, -0.05, 0.1)
    xy = along_channel(ch, pose, 41, ch.length)
    for name, z in (("seated", ch.height - ch.depth + 0.0065), ("on the mouth",
                                                                ch.height + 0.0014)):
        with MujocoBackend("trapezoid", 0, channel_pose=pose, gasket_xy=xy, gasket_z=z,
                           freeze=False, overrides=COARSE) as twin:
            settled = twin.settle_time
            twin.advance(3.0)
            s = judge(twin)
            print(f"laid {name:12s}: alignment {s['alignment']:.2f}, "
                  f"insertion {s['insertion']:.2f} (settled in {settled:.1f} s, then 3 s)")


def seated_vertices(twin: MujocoBackend) -> int:
    t = twin.truth()
    line = t.channel.point_at(np.linspace(0, 1, 2000, endpoint=False), t.pose)
    lateral = np.linalg.norm(t.vertices[:, None, :2] - line[None], axis=2).min(axis=1)
    seated_z = t.channel.height - t.channel.depth + t.rope_radius
    return int(np.sum((lateral < 0.004) & (t.vertices[:, 2] - seated_z < 0.003)))


def lay_and_press(twin: MujocoBackend, vertex: int) -> None:
    """Grasp a rope vertex, lay it on the long side's middle turned onto the channel, press."""
    t = twin.truth()
    v, ch, pose, rim = t.vertices, t.channel, t.pose, t.channel.height
    rope_t = v[vertex + 1, :2] - v[vertex - 1, :2]
    pick_yaw = across(rope_t)
    tc = ch.tangent_at(LONG_MIDDLE, pose)
    if float(np.dot(tc, rope_t)) < 0:
        tc = -tc  # lay the rope the way it already runs: the least turn
    yaw = pick_yaw + math.remainder(math.atan2(tc[1], tc[0]) - math.atan2(rope_t[1],
                                                                          rope_t[0]), 2 * math.pi)
    x, y, z = v[vertex]
    p = ch.point_at(LONG_MIDDLE, pose)
    for motion in (Release(), MoveTo(Pose(x, y, z + 0.0265, pick_yaw)),
                   MoveTo(Pose(x, y, z - 0.0035, pick_yaw), 0.03), Grasp(),
                   MoveTo(Pose(x, y, z + 0.0265, pick_yaw), 0.03),
                   MoveTo(Pose(p[0], p[1], rim + 0.03, yaw)),
                   MoveTo(Pose(p[0], p[1], rim + 0.001, yaw), 0.03), Release(),
                   MoveTo(Pose(p[0], p[1], rim + 0.025, yaw), 0.03), Release(width=0.0),
                   PressUntil(40.0, max_travel=0.0265, speed=0.01), Release(width=0.03),
                   MoveTo(Pose(p[0], p[1], rim + 0.03, yaw), 0.03)):
        run_motion(twin, motion)


def turn_to_long_middle(twin: MujocoBackend, vertex: int) -> float:
    """Degrees the rope at vertex must turn to lie along the long side's middle."""
    t = twin.truth()
    rope_t = t.vertices[vertex + 1, :2] - t.vertices[vertex - 1, :2]
    tc = t.channel.tangent_at(LONG_MIDDLE, t.pose)
    return math.degrees(math.acos(min(1.0, abs(float(np.dot(
        rope_t / np.linalg.norm(rope_t), tc))))))


def least_turn_vertex(twin: MujocoBackend) -> tuple[int, float]:
    t = twin.truth()
    pc = t.channel.point_at(LONG_MIDDLE, t.pose)
    best = None
    for i in range(4, 37):
        turn = turn_to_long_middle(twin, i)
        cost = turn + 100.0 * float(np.linalg.norm(t.vertices[i, :2] - pc))
        if best is None or cost < best[0]:
            best = (cost, i, turn)
    assert best is not None
    return best[1], best[2]


def anchor(seeds: list[int]) -> None:
    for seed in seeds:
        for label in ("gasket middle", "least turn"):
            with MujocoBackend("trapezoid", seed, overrides=COARSE) as twin:
                if label == "gasket middle":
                    vertex = 20
                    turn = turn_to_long_middle(twin, vertex)
                else:
                    vertex, turn = least_turn_vertex(twin)
                lay_and_press(twin, vertex)
                print(f"seed {seed} {label:13s} (vertex {vertex:2d}, turn {turn:4.1f} deg): "
                      f"{seated_vertices(twin)} of 41 vertices seated")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("experiment", choices=["mouth", "anchor"])
    parser.add_argument("--seeds", default="1,3,7,8", help="anchor: comma-separated seeds")
    args = parser.parse_args(argv)
    if args.experiment == "mouth":
        mouth()
    else:
        anchor([int(s) for s in args.seeds.split(",")])
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
