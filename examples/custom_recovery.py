"""A user's own recovery behaviour, registered and used from a YAML tree on the twin.

`RollIn` is what a fitter does with a thumb when pressing a gasket straight down will not
seat it: run along the groove through the point, pushing the rope in as you go. When the
Binary+ middle point lies across the channel mouth at a slight angle (most of the twin's
first placements: the rest of the gasket still lies on the table and pulls it askew), a
40 N press at the point only pins it on the rims, again and again; the shipped local
recovery (press beside, nudge, re-place) leaves it there too. RollIn closes the jaws, sets
them in the groove on the side of the point where the perceived gasket already lies in the
channel, and slides them with a small down force through the point to the other side, so
the rope is fed into the groove from where it is in towards where it is not; the recovery
node then presses and verifies the point again.

It is an ordinary py_trees behaviour (a `MotionSkill`, so it gets the backend injected and
runs its motions asynchronously; it reads only /plan, /channel and /gasket, never the
twin's ground truth); one call to the registry makes it a node type of the tree language,
and the tree below uses it as the recovery of the Binary+ middle point:

    recovery:
      number_of_retries: 3
      children:
        - press_and_verify: {}          # the shipped press, look, check_seated
        - roll_in: {half_span: 0.05}    # this file's behaviour

The example runs the same scene twice, once with the shipped `local_recovery` in that slot
and once with `roll_in`, and prints the two runs side by side:

    python examples/custom_recovery.py                 # straight channel, seed 3
    python examples/custom_recovery.py --channel curved --seed 2 --only roll_in

Expected output (straight channel, seed 3; the numbers vary with the twin's parameters):

    scene: straight channel, seed 3; tree: Binary+ middle, then the recovery below
                              local_recovery         roll_in
    status                           FAILURE         SUCCESS
    twin time                         70.2 s          40.1 s
    roll_in ran                            0               1
    middle 10 cm: aligned               0.47            1.00
    middle 10 cm: inserted              0.00            0.83
    whole gasket: aligned               0.49            0.68
    whole gasket: inserted              0.00            0.12
    local_recovery: check_seated: not seated at s=0.500: contact +11.5 mm from seated; gasket
        10.6 mm off the channel

RollIn is not a cure-all, and other scenes show it (straight channel, the twin's default
121-vertex rope with bend hysteresis): on seeds 0, 1 and 2 the shipped recovery passes the
check (seed 0: middle 10 cm inserted 0.28 against 0.71 with RollIn, which runs there and
seats more); on seed 8 RollIn rescues the middle as on seed 3; on seed 7 both runs fail; on
seed 6 the RollIn run fails without RollIn ever running, so the two runs of one scene are not
always the same up to the recovery slot.

Only the middle is placed, so the whole gasket's shares stay low even when it seats: the
example shows how a user's behaviour slots into a tree, not a whole assembly.
"""

from __future__ import annotations

import argparse
import math
import sys
import textwrap
from collections.abc import Sequence
from pathlib import Path
from typing import Any, ClassVar, NamedTuple

import numpy as np
from py_trees.common import Status
from pydantic import BaseModel, ConfigDict, Field

from bt_gasket import blackboard as bb
from bt_gasket.backends.base import MoveTo, Pose, Release, Slide
from bt_gasket.evaluation.truth import SAMPLES, Truth, aligned_mask, inserted_mask
from bt_gasket.planning import ChannelPath, gasket_path
from bt_gasket.skill import Motions, MotionSkill

TREES = Path(__file__).resolve().parent.parent / "trees"

TREE = """
version: 1
include: [common.yaml]
defaults:  # the authors' speeds, at which this scene shows the difference (issue 16 sped up)
  pick_place: {speed: 0.1, slow_speed: 0.03}
  press: {slow_above: null}
  home: {speed: 0.25}
root:
  sequence:
    name: Binary+ middle, then the recovery below
    children:
      - look_all: {}                        # home, perceive channel and gasket
      - plan: {strategy: binary_plus}
      - look: {}
      - pick_place: {}                      # the plan's first step: the middle
      - recovery:
          name: seat the middle
          number_of_retries: 3
          children:
            - press_and_verify: {}
            - SLOT
      - home: {}
"""

SLOTS = {"local_recovery": "local_recovery: {}", "roll_in": "roll_in: {half_span: 0.05}"}


class RollInRefused(ValueError):
    """The gasket lies in the channel on neither side of s (a re-place is needed)."""


class RollIn(MotionSkill):
    """Slide the closed jaws along the groove through s, from where the rope is in (a user's
    recovery)."""

    class Params(BaseModel):
        model_config = ConfigDict(extra="forbid")
        half_span: float = Field(0.05, gt=0, le=0.15, description="m: start and end this far "
                                 "along the channel either side of s")
        down_force_n: float = Field(20.0, gt=0, le=60, description="N held while rolling")
        speed: float = Field(0.05, gt=0, le=0.2, description="m/s along the groove")
        approach: float = Field(0.025, gt=0, description="m above the rim before and after")
        in_channel: float = Field(0.006, gt=0, description="m: the perceived gasket must lie "
                                  "this near the channel at one end of the span to roll from")
        corner_clearance: float = Field(0.016, ge=0, description="m: keep the 24 mm jaws off "
                                        "a corner or a channel end")

    params: Params

    READS: ClassVar[dict[str, str]] = {
        bb.PLAN: "the current step",
        bb.CHANNEL: "the perceived channel",
        bb.GASKET: "the perceived gasket (which side of s already lies in the channel)",
    }

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.rolls = 0  # rolls started by this node (the example reports it)

    def motions(self) -> Motions:
        p = self.params
        channel_est, gasket_est = self.perceived(bb.CHANNEL), self.perceived(bb.GASKET)
        plan = self.read(bb.PLAN)
        step = plan.current if plan is not None else None
        if not isinstance(step, bb.PickPlace | bb.Press):
            raise ValueError(f"{self.name}: the current step is "
                             f"{getattr(step, 'op', 'missing')}, not pick_place or press")
        channel = ChannelPath.of(channel_est)
        seg = step.segment
        side = channel.side_lengths()[seg] if seg is not None and channel.closed else (
            channel.length)
        room = min(p.corner_clearance / max(side, 1e-6), 0.5)
        half = p.half_span / max(side, 1e-6)
        a = min(max(step.channel_s - half, room), 1.0 - room)
        b = min(max(step.channel_s + half, room), 1.0 - room)
        # start where the perceived gasket lies nearer the channel: roll it in from there
        gasket = gasket_path(gasket_est)
        gap_a = gasket.distance(channel.point(channel.u(a, seg)))
        gap_b = gasket.distance(channel.point(channel.u(b, seg)))
        if min(gap_a, gap_b) > p.in_channel:
            raise RollInRefused(f"the gasket lies {1000 * gap_a:.0f} and {1000 * gap_b:.0f} mm "
                                f"off the channel at either end: nothing to roll in from")
        if gap_b < gap_a:
            a, b = b, a
        self.rolls += 1
        path = channel.side_path(a, b, seg)
        d = path[min(2, len(path) - 1)] - path[0]
        yaw = math.atan2(d[1], d[0]) + math.pi / 2
        rim = channel_est.rim_height
        self.feedback_message = f"roll in s={a:.3f} -> {b:.3f}"
        yield Release(width=0.0)
        yield MoveTo(Pose(float(path[0][0]), float(path[0][1]), rim + p.approach, yaw))
        yield Slide.along(path, down_force_n=p.down_force_n, speed=p.speed)
        end = path[-1]
        yield MoveTo(Pose(float(end[0]), float(end[1]), rim + p.approach,
                          self.require_backend().tcp_pose().yaw))

    def on_done(self) -> Status:
        self.feedback_message = "rolled in: press and verify again"
        return Status.SUCCESS


def register() -> None:
    """Make `roll_in` a node type (an installed package would use an entry point)."""
    from bt_gasket.tree.registry import default_registry

    default_registry().add(RollIn, f"{__name__}:RollIn")


class Run(NamedTuple):
    """One run of the tree, scored from the twin's ground truth afterwards (the tree never
    sees it)."""

    slot: str
    status: str
    reason: str
    twin_time: float
    roll_in_runs: int
    middle_aligned: float
    middle_inserted: float
    aligned: float
    inserted: float


def middle_shares(truth: Truth, middle: float = 0.1) -> tuple[float, float]:
    """(aligned, inserted) shares of the gasket's middle `middle` metres."""
    from bt_gasket.geometry.paths import resample

    vertices = truth.vertices
    pts = resample(vertices, SAMPLES)
    length = float(np.linalg.norm(np.diff(vertices, axis=0), axis=1).sum())
    k = max(1, round(SAMPLES * middle / max(length, 1e-6) / 2))
    mid = pts[SAMPLES // 2 - k:SAMPLES // 2 + k]
    return (float(np.mean(aligned_mask(mid, truth.channel, truth.pose))),
            float(np.mean(inserted_mask(mid, truth.channel, truth.pose, truth.rope_radius))))


def run_once(slot: str, channel: str, seed: int, time_limit: float) -> Run:
    """The tree with `slot` as the middle point's recovery, on a fresh twin scene."""
    from bt_gasket.backends.mujoco.backend import MujocoBackend
    from bt_gasket.executive import run_tree
    from bt_gasket.tree import load_tree_string

    root = load_tree_string(TREE.replace("SLOT", SLOTS[slot]),
                            file=f"custom_recovery.py:TREE ({slot})", base=TREES)
    backend = MujocoBackend(channel=channel, seed=seed)
    try:
        result = run_tree(root, backend, time_limit=time_limit)
        mid_a, mid_i = middle_shares(backend.truth())
    finally:
        backend.close()
    # every roll_in node's count (another copy of this module may have registered the class)
    rolls = sum(getattr(node, "rolls", 0) for node in root.iterate()
                if type(node).__name__ == "RollIn")
    summary = result.summary
    return Run(slot=slot, status=str(result.status), reason=result.reason or "",
               twin_time=float(result.backend_time), roll_in_runs=rolls,
               middle_aligned=mid_a, middle_inserted=mid_i,
               aligned=float(summary.get("alignment", float("nan"))),
               inserted=float(summary.get("insertion", float("nan"))))


def report(runs: Sequence[Run], channel: str, seed: int, root_name: str) -> str:
    rows = [("status", [r.status for r in runs]),
            ("twin time", [f"{r.twin_time:.1f} s" for r in runs]),
            ("roll_in ran", [str(r.roll_in_runs) for r in runs]),
            ("middle 10 cm: aligned", [f"{r.middle_aligned:.2f}" for r in runs]),
            ("middle 10 cm: inserted", [f"{r.middle_inserted:.2f}" for r in runs]),
            ("whole gasket: aligned", [f"{r.aligned:.2f}" for r in runs]),
            ("whole gasket: inserted", [f"{r.inserted:.2f}" for r in runs])]
    lines = [f"scene: {channel} channel, seed {seed}; tree: {root_name}",
             f"{'':24}" + "".join(f"{r.slot:>16}" for r in runs)]
    lines += [f"{label:24}" + "".join(f"{v:>16}" for v in values) for label, values in rows]
    lines += [textwrap.fill(f"{r.slot}: {r.reason}", width=92, subsequent_indent="    ")
              for r in runs if r.reason]
    return "\n".join(lines)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="custom_recovery.py",
        description="Register a user-written roll-in and compare it with the shipped local "
                    "recovery as the recovery of the Binary+ middle point on the MuJoCo twin.",
        epilog="The tree is in this file (TREE); it includes trees/common.yaml.")
    parser.add_argument("--channel", choices=("straight", "curved", "trapezoid"),
                        default="straight", help="the twin's channel (default: straight)")
    parser.add_argument("--seed", type=int, default=3, help="scene seed (default: 3)")
    parser.add_argument("--only", choices=tuple(SLOTS), default=None,
                        help="run only this recovery (default: both, side by side)")
    parser.add_argument("--time-limit", type=float, default=120.0,
                        help="s of twin time per run (default: 120)")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run both trees; exit 0 when roll_in's run succeeds (or the one run asked for)."""
    args = build_parser().parse_args(argv)
    register()
    slots = [args.only] if args.only else list(SLOTS)
    runs = [run_once(slot, args.channel, args.seed, args.time_limit) for slot in slots]
    print(report(runs, args.channel, args.seed, "Binary+ middle, then the recovery below"))
    return 0 if runs[-1].status == "SUCCESS" else 1


if __name__ == "__main__":
    sys.exit(main())
