"""`bt-gasket check-cell [robot.yaml]`: which part of the table the configured arm reaches.

A grid over the table: a point is reachable when it lies in the workspace box and the UR5's
reach, and the TCP there, pointing down at the channels' rim height with each of a few jaw
yaws, has a joint solution (any of the eight) within the joint limits, with Yoshikawa's
manipulability over `limits.min_manipulability`, and with no arm link or the gripper's body
near the table, the base mount, the camera mount, the obstacles or itself (the channel body
is left out: it moves between trials). The trials draw channel poses wholly inside the
reachable area of bt_gasket/geometry/workspace.py (the bounds the twin's sampling uses);
every grid point there must be reachable, or the trial protocol could draw a channel the arm
cannot press, and the check fails (exit 1).
"""

from __future__ import annotations

import argparse
import json
import math
import sys

YAWS = (-math.pi / 4, 0.0, math.pi / 4, math.pi / 2)  # jaws folded to within 90 degrees


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("check-cell", help="the table area the arm reaches; refuse unreachable "
                       "trial draws", description=__doc__.split("\n\n")[0])
    p.add_argument("robot", nargs="?", default=None, help="robot.yaml (default: every default)")
    p.add_argument("--grid", type=float, default=0.05, help="grid spacing, m (default 0.05)")
    p.add_argument("--json", action="store_true", help="print the report as JSON")
    p.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    from bt_gasket.errors import ConfigError

    if not 0.005 <= args.grid <= 0.5:
        raise ConfigError(f"--grid {args.grid} m must lie in [0.005, 0.5]")
    report = check_cell(args.robot, args.grid)
    if args.json:
        print(json.dumps(report, indent=2))
    else:
        print_report(report)
    return 0 if report["trials_ok"] else 1


def check_cell(robot: str | None, grid: float) -> dict:
    """The reach map of the table and whether every trial draw lies inside it."""
    import numpy as np

    from bt_gasket.backends.base import Pose
    from bt_gasket.backends.mujoco.sampling import EDGE_MARGIN, MAX_YAW
    from bt_gasket.backends.ur5.config import load_robot_config
    from bt_gasket.backends.ur5.envelope import JointSpace
    from bt_gasket.backends.ur5.frames import CellFrames
    from bt_gasket.backends.ur5.safety import SafetyEnvelope
    from bt_gasket.errors import SafetyLimitError
    from bt_gasket.geometry.channels import CHANNEL_KINDS, channel_def
    from bt_gasket.geometry.workspace import REACHABLE

    config = load_robot_config(robot)
    config = config.model_copy(update={"cell": config.cell.model_copy(update={"channel": None})})
    space = JointSpace(config)
    envelope = SafetyEnvelope(config)
    w = config.world_in_base
    frames = CellFrames(w.x, w.y, w.z, w.yaw, config.yaw_offset, config.neutral_yaw)
    rim = max(channel_def(kind).height for kind in CHANNEL_KINDS)
    table = config.cell.table
    if table is not None:
        cx, cy = table.center[:2]
        hx, hy = table.size[0] / 2, table.size[1] / 2
    else:
        cx, cy, hx, hy = *REACHABLE.centre, (REACHABLE.xmax - REACHABLE.xmin) / 2, (
            REACHABLE.ymax - REACHABLE.ymin) / 2
    xs = np.arange(cx - hx + grid / 2, cx + hx, grid)
    ys = np.arange(cy - hy + grid / 2, cy + hy, grid)
    reached: list[list[float]] = []
    missed: list[list[float]] = []
    drawable_missed: list[dict[str, object]] = []
    for y in ys:
        for x in xs:
            why = None
            try:
                envelope.check_point(float(x), float(y), rim, "the tool")
                for yaw in YAWS:
                    pose = frames.to_base(Pose(float(x), float(y), rim, frames.fold_yaw(yaw)))
                    space.solve_any(pose, f"yaw {math.degrees(yaw):.0f} deg")
            except SafetyLimitError as exc:
                why = str(exc)
            point = [round(float(x), 4), round(float(y), 4)]
            (reached if why is None else missed).append(point)
            if why is not None and REACHABLE.contains(np.array([point]), EDGE_MARGIN)[0]:
                drawable_missed.append({"point": point, "reason": why})
    total = len(reached) + len(missed)
    base = (-w.x, -w.y) if w.yaw == 0 else None
    radii = [math.dist(p, base) for p in reached] if base is not None and reached else []
    return {
        "robot": robot or "(defaults)", "arm": config.arm, "grid_m": grid,
        "channel_height_m": rim, "yaws_deg": [round(math.degrees(a)) for a in YAWS],
        "table_points": total, "reachable_points": len(reached),
        "reachable_fraction": round(len(reached) / total, 4) if total else 0.0,
        "reachable_x": [min(p[0] for p in reached), max(p[0] for p in reached)] if reached
        else None,
        "reachable_y": [min(p[1] for p in reached), max(p[1] for p in reached)] if reached
        else None,
        "reachable_radius_m": [round(min(radii), 3), round(max(radii), 3)] if radii else None,
        "trial_area": {"x": [REACHABLE.xmin, REACHABLE.xmax], "y": [REACHABLE.ymin,
                       REACHABLE.ymax], "base_xy": list(REACHABLE.base_xy),
                       "radius": [REACHABLE.reach_min, REACHABLE.reach_max],
                       "yaw_deg": round(math.degrees(MAX_YAW))},
        "trial_points_unreachable": drawable_missed,
        "trials_ok": not drawable_missed,
    }


def print_report(r: dict) -> None:
    print(f"{r['robot']}: {r['arm']}, grid {r['grid_m'] * 1000:g} mm, tool down at "
          f"{r['channel_height_m'] * 1000:.1f} mm, jaw yaws {r['yaws_deg']} deg")
    print(f"  reachable: {r['reachable_points']} of {r['table_points']} table points "
          f"({100 * r['reachable_fraction']:.0f} %), x {r['reachable_x']}, y {r['reachable_y']}, "
          f"{r['reachable_radius_m']} m from the base")
    a = r["trial_area"]
    print(f"  trials draw channels in x {a['x']} y {a['y']}, {a['radius']} m from "
          f"{a['base_xy']}, yaw +-{a['yaw_deg']} deg")
    bad = r["trial_points_unreachable"]
    if not bad:
        print("  ok: every point a trial channel may cover is reachable")
        return
    print(f"  refused: {len(bad)} points a trial channel may cover are not reachable, e.g. "
          f"{bad[0]['point']}: {bad[0]['reason']}", file=sys.stderr)
