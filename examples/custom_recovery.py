"""A user's own recovery behaviour, registered and used from a YAML tree on the twin.

`WigglePress` is what a researcher might try when a plain 40 N press leaves the gasket on the
channel mouth: press lightly, rub the closed jaws a few millimetres back and forth along the
groove so the rope finds its way in, then press to the full force. It is an ordinary py_trees
behaviour (a `MotionSkill`, so it gets the backend injected and runs its motions
asynchronously); one call to the registry makes it a node type of the tree language, and the
tree below uses it as the recovery of the Binary+ middle point:

    recovery:
      number_of_retries: 2
      children:
        - press_and_verify: {}          # the shipped press, look, check_seated
        - wiggle_press: {cycles: 3}     # this file's behaviour

Run it:

    python examples/custom_recovery.py --seed 0
    python examples/custom_recovery.py --light-press 8   # too light: the recovery must run

Expected output (the outcome and numbers vary with the seed, the channel and the twin's
parameters; when the recovery runs out of tries the reason is printed):

    tree: Binary+ middle, wiggle to seat
    FAILURE in 55.1 s of twin time (check_seated: not seated at s=0.500: contact +11.8 mm ...)
    wiggle_press ran 2 time(s)
    alignment 0.15, insertion 0.00

Only the middle is placed, so alignment and insertion stay low even when it seats: the
example shows how a user's behaviour slots into a tree, not a whole assembly.
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import ClassVar

from py_trees.common import Status
from pydantic import BaseModel, ConfigDict, Field

from bt_gasket import blackboard as bb
from bt_gasket.backends.base import MoveTo, Pose, PressUntil, Release
from bt_gasket.planning import ChannelPath
from bt_gasket.skill import Motions, MotionSkill

TREES = Path(__file__).resolve().parent.parent / "trees"

TREE = """
version: 1
include: [common.yaml]
root:
  sequence:
    name: Binary+ middle, wiggle to seat
    children:
      - look_all: {}                        # home, perceive channel and gasket
      - plan: {strategy: binary_plus}
      - look: {}
      - pick_place: {}                      # the plan's first step: the middle
      - recovery:
          name: seat the middle
          number_of_retries: 2
          children:
            - press_and_verify: {}
            - wiggle_press: {cycles: 3}
      - home: {}
"""


class WigglePress(MotionSkill):
    """Press lightly, rub along the groove, then press to force_n (a user's recovery)."""

    class Params(BaseModel):
        model_config = ConfigDict(extra="forbid")
        light_force_n: float = Field(15.0, gt=0, description="N: the first, light press")
        force_n: float = Field(40.0, gt=0, le=120, description="N: the final press")
        amplitude: float = Field(0.004, gt=0, le=0.02, description="m along the groove")
        cycles: int = Field(2, ge=1, le=10, description="back-and-forth strokes")
        speed: float = Field(0.01, gt=0, le=0.05, description="m/s of the strokes")

    READS: ClassVar[dict[str, str]] = {bb.PLAN: "the current step", bb.CHANNEL: "the channel"}
    WRITES: ClassVar[dict[str, str]] = {bb.LAST_PRESS: "the final press, for check_seated"}
    runs: ClassVar[int] = 0

    def motions(self) -> Motions:
        p = self.params
        channel_est = self.read(bb.CHANNEL)
        plan = self.read(bb.PLAN)
        step = plan.current if plan is not None else None
        if channel_est is None or not isinstance(step, bb.PickPlace | bb.Press):
            raise ValueError("wiggle_press needs /channel and a pick_place or press step")
        type(self).runs += 1
        channel = ChannelPath.of(channel_est)
        u = channel.u(step.channel_s, step.segment)
        xy, t = channel.point(u), channel.tangent(u)
        yaw = math.atan2(t[1], t[0]) + math.pi / 2
        rim = channel_est.rim_height
        yield Release(width=0.0)
        yield MoveTo(Pose(float(xy[0]), float(xy[1]), rim + 0.025, yaw))
        yield PressUntil(force_n=p.light_force_n, max_travel=0.04, speed=0.01)
        z = self.require_backend().tcp_pose().z
        for _ in range(p.cycles):
            for sign in (1.0, -1.0):
                q = xy + sign * p.amplitude * t
                self.feedback_message = f"wiggle {sign * p.amplitude * 1000:+.0f} mm"
                yield MoveTo(Pose(float(q[0]), float(q[1]), z, yaw), p.speed)
        yield MoveTo(Pose(float(xy[0]), float(xy[1]), z + 0.002, yaw), p.speed)
        info = yield PressUntil(force_n=p.force_n, max_travel=0.02, speed=0.01)
        self.write(bb.LAST_PRESS, bb.PressResult(
            channel_u=u, segment=step.segment, channel_s=step.channel_s, rim_height=rim,
            contact_z=info.get("contact_z"), peak_force=info.get("peak_force"), reached=True))
        yield MoveTo(Pose(float(xy[0]), float(xy[1]), rim + 0.025, yaw))

    def on_done(self) -> Status:
        self.feedback_message = "wiggled and pressed"
        return Status.SUCCESS


def register() -> None:
    """Make `wiggle_press` a node type (an installed package would use an entry point)."""
    from bt_gasket.tree.registry import default_registry

    default_registry().add(WigglePress, f"{__name__}:WigglePress")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="custom_recovery.py",
        description="Register a user-written wiggle press and run it as the recovery of "
                    "the Binary+ middle point on the MuJoCo twin.",
        epilog="The tree is in this file (TREE); it includes trees/common.yaml.")
    parser.add_argument("--channel", choices=("straight", "curved", "trapezoid"),
                        default="straight", help="the twin's channel (default: straight)")
    parser.add_argument("--seed", type=int, default=0, help="scene seed (default: 0)")
    parser.add_argument("--light-press", type=float, default=None, metavar="N",
                        help="press the middle with only N newtons (e.g. 8): the gasket "
                             "stays on the mouth, check_seated fails and the wiggle press "
                             "has to recover it")
    parser.add_argument("--time-limit", type=float, default=120.0,
                        help="s of twin time (default: 120)")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    register()
    from bt_gasket.backends.mujoco.backend import MujocoBackend
    from bt_gasket.executive import run_tree
    from bt_gasket.tree import load_tree_string

    text = TREE
    if args.light_press is not None:
        text = text.replace("version: 1", f"version: 1\ndefaults:\n  press: "
                            f"{{force_n: {args.light_press}}}")
    root = load_tree_string(text, file="custom_recovery.py:TREE", base=TREES)
    backend = MujocoBackend(channel=args.channel, seed=args.seed)
    try:
        result = run_tree(root, backend, time_limit=args.time_limit)
    finally:
        backend.close()
    print(f"tree: {root.name}")
    print(f"{result.status} in {result.backend_time:.1f} s of twin time"
          + (f" ({result.reason})" if result.reason else ""))
    print(f"wiggle_press ran {WigglePress.runs} time(s)")
    summary = result.summary
    print(f"alignment {summary.get('alignment', float('nan')):.2f}, "
          f"insertion {summary.get('insertion', float('nan')):.2f}")
    return 0 if result.status == "SUCCESS" else 1


if __name__ == "__main__":
    sys.exit(main())
