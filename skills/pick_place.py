"""PickPlace: grasp the gasket at fraction s and lay it on the channel's point s.

The poses come only from /gasket, /channel and the channel definition's dimensions. Two
choices decide most picks (on the twin, jaws landing on the wall caused most misses): a
gasket point lying beside the channel body is picked a little further along the gasket, where
the open jaws clear the wall, and the place point moves by the same arc length; the grasp
height follows where the point lies (table, channel top, or already in the mouth). The
geometry of both is bt_gasket.planning.grasp. Every pose it sends stays inside the workspace
box: a rope point past the box's edge is passed over for the nearest one inside, as a wall is,
and a channel point outside the box fails the step (code out_of_reach) before any motion.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from py_trees.common import Status
from pydantic import BaseModel, ConfigDict, Field

from bt_gasket import blackboard as bb
from bt_gasket.backends.base import Grasp, Motion, MoveTo, Pose, Release
from bt_gasket.blackboard import FailureCode
from bt_gasket.geometry.camera_view import VIEW_MARGIN_PX, pulled_into_view
from bt_gasket.geometry.channels import ChannelDef, GasketSpec, channel_def
from bt_gasket.geometry.paths import Polyline, covered
from bt_gasket.geometry.workspace import WORKSPACE, Workspace
from bt_gasket.planning import STRATEGIES, speeds
from bt_gasket.planning.channel_path import (
    ChannelPath,
    gasket_flipped,
    gasket_fraction_at,
    gasket_path,
)
from bt_gasket.planning.grasp import (
    ROPE_CLEARANCE,
    Gripper,
    PlaceOutOfBox,
    find_pick,
    jaw_clearance,
    may_stand_raised,
    pick_height,
    pick_place_yaws,
)
from bt_gasket.skill import MotionSkill


class PickPlaceParams(BaseModel):
    model_config = ConfigDict(extra="forbid")
    gasket_s: float | None = Field(None, ge=0, le=1, description="gasket fraction to pick; "
                                   "unset: the current plan step's")
    channel_s: float | None = Field(None, ge=0, le=1, description="channel fraction to place "
                                    "at; unset: the current plan step's")
    segment: int | None = Field(None, ge=0, description="closed channels: the side")
    end_margin: float = Field(0.03, ge=0, description="m: picks stay this far from the "
                              "gasket's ends (the place point moves with them)")
    jaw_opening: float = Field(0.048, gt=0, le=0.085, description="m: open jaw gap (twin: "
                               "48 mm); set, the jaws open only this far to pick")
    pad_thickness: float = Field(0.008, ge=0, description="m: each jaw pad, across the rope")
    wall_margin: float = Field(0.004, ge=0, description="m: extra room kept from the wall")
    rope_clearance: float = Field(ROPE_CLEARANCE, ge=0, description="m: an open jaw offset "
                                  "across the rope keeps this far from the rope's surface")
    edge_margin: float = Field(0.002, ge=0, le=0.05, description="m: picks stay this far "
                               "inside the workspace box's sides")
    pad_length: float = Field(0.024, gt=0, description="m: each jaw pad, along the rope")
    max_pick_shift: float = Field(0.08, ge=0, description="m: how far along the gasket a pick "
                                  "may move to clear the wall")
    yaw_offsets: list[float] = Field([0.0], min_length=1, description="deg: jaw yaws from "
                                     "across the rope tried at each pick point, in order "
                                     "(a way out of a wall: pads turned to lie along it)")
    grasp_z: float = Field(0.003, description="m: TCP height picking a rope on the table "
                           "(tips 3.5 mm below the axis of a 13 mm rope)")
    mouth_grasp_dz: float = Field(0.0015, description="m: TCP above the rim picking a rope "
                                  "resting in the mouth (open jaws must not touch the rim)")
    place_dz: float = Field(0.001, description="m: TCP above the rim when releasing")
    approach: float = Field(0.03, gt=0, description="m: approach and lift height (authors: 3 cm)")
    speed: float = Field(speeds.TRAVEL, gt=0, description="m/s: moves (a person-free UR5 "
                         "cell; the authors' 0.1 is a conservative default)")
    slow_speed: float = Field(speeds.NEAR, gt=0, description="m/s: the last centimetres down")
    skip_if_aligned: bool = Field(False, description="succeed without moving when the gasket "
                                  "already lies in the channel at the target")
    aligned_tolerance: float = Field(0.006, gt=0, description="m: what counts as in the channel")
    aligned_span: float = Field(0.015, ge=0, description="m: ... there and this far before "
                                "and after the point")


@dataclass(frozen=True)
class Target:
    """Where to pick and where to place, as the tool sees it."""

    pick: Pose
    place: Pose
    gasket_s: float
    channel_u: float
    note: str


class PickPlace(MotionSkill):
    """Pick the gasket at s, carry it above the channel and lay it into the mouth at s."""

    Params = PickPlaceParams
    params: PickPlaceParams
    READS: ClassVar[dict[str, str]] = {
        bb.PLAN: "the current step (when no s is given)",
        bb.CHANNEL: "the perceived channel",
        bb.GASKET: "the perceived gasket",
        bb.FRAME: "the last look's camera (lay-downs off the channel stay in its view)",
    }
    WRITES: ClassVar[dict[str, str]] = {
        bb.LAST_PLACE: "where the gasket was laid (channel u)"}
    retry_shift: ClassVar[float] = 0.012  # m along the gasket per re-grasp, alternating sides
    rope_radius: ClassVar[float] = GasketSpec().diameter / 2

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self._stage = ""
        self._attempts: dict[tuple[int | None, float], int] = {}
        self.target: Target | None = None

    # --- targets ---------------------------------------------------------------------------

    def wanted(self) -> tuple[float | None, float, int | None]:
        """(gasket_s or None, channel_s, segment): the params', else the current step's.

        On a press step (a re-placement during recovery) the gasket fraction is left to
        the plan's mapping (None).
        """
        p = self.params
        if p.gasket_s is not None:
            c = p.channel_s if p.channel_s is not None else p.gasket_s
            return float(p.gasket_s), float(c), p.segment
        if p.channel_s is not None:
            return float(p.channel_s), float(p.channel_s), p.segment
        plan = self.read(bb.PLAN)
        step = plan.current if plan is not None else None
        if isinstance(step, bb.PickPlace):
            return step.gasket_s, step.channel_s, step.segment
        if isinstance(step, bb.Press):
            return None, step.channel_s, step.segment
        raise ValueError(f"{self.name}: no gasket_s/channel_s given and the current plan "
                         f"step is {getattr(step, 'op', 'missing')}, not pick_place or press")

    def located(self) -> tuple[Any, ChannelDef, ChannelPath, Polyline, float, float, int | None,
                               bool]:
        """The perceived scene and the wanted point: (channel estimate, its definition, its
        path, the gasket's path, gasket fraction g, channel fraction c, side, flipped)."""
        channel_est, gasket_est = self.perceived(bb.CHANNEL), self.perceived(bb.GASKET)
        spec = channel_def(channel_est.kind)
        channel = ChannelPath.of(channel_est)
        gasket = gasket_path(gasket_est)
        g_wanted, c, seg = self.wanted()
        plan = self.read(bb.PLAN)
        g = g_wanted if g_wanted is not None else (
            gasket_fraction_at(plan, channel, channel.u(c, seg), gasket.length))
        flipped = plan is not None and gasket_flipped(plan, channel, gasket)
        return channel_est, spec, channel, gasket, g, c, seg, flipped

    def compute_target(self) -> Target:
        """The pick and the place, refused (PlaceOutOfBox) before any motion when the channel
        point lies outside the workspace box: the backend would refuse it at the robot."""
        t = self.unchecked_target()
        box = self.workspace()
        if not box.contains_xy(t.place.x, t.place.y):
            raise PlaceOutOfBox(
                f"channel point u={t.channel_u:.3f} at ({t.place.x:.4f}, {t.place.y:.4f}) m "
                f"lies outside the workspace box x[{box.xmin}, {box.xmax}] y[{box.ymin}, "
                f"{box.ymax}]: it cannot be placed")
        return t

    def unchecked_target(self) -> Target:
        """The pick (inside the box) and the channel point at the same arc length."""
        p = self.params
        channel_est, spec, channel, gasket, g, c, seg, flipped = self.located()
        # arc-length bookkeeping: a pick moved along the gasket moves the place point with it
        g_len, c_len = max(gasket.length, 1e-6), max(channel.length, 1e-6)
        margin = p.end_margin / g_len
        g_safe = min(max(g, margin), 1.0 - margin)
        attempt = self._attempts.get((seg, round(c, 6)), 0)
        # a rope beside the body next to a stretch on it may stand in the air: each point
        # is tried on the table, then raised, before the pick moves along the gasket
        raisable = may_stand_raised(gasket, channel, spec, 1.0 - g_safe if flipped else g_safe)
        raised = raisable and attempt % 2 == 1
        shift = attempt // 2 if raisable else attempt
        if shift:
            g_safe += (1 if shift % 2 else -1) * ((shift + 1) // 2) * self.retry_shift / g_len
            g_safe = min(max(g_safe, margin), 1.0 - margin)
        rim = channel_est.rim_height
        gripper = self.gripper()
        choice = find_pick(gasket, channel, spec, g_safe, flipped, margin, rim, gripper,
                           self.workspace())
        g_pick, note = choice.s, choice.note
        u = channel.u(c, seg) + (g_pick - g) * g_len / c_len
        phys = 1.0 - g_pick if flipped else g_pick
        rope_xy = gasket.point(phys)
        t_gasket = gasket.tangent(phys) * (-1.0 if flipped else 1.0)
        # the closing axis, turned by the pick's yaw offset (the side of the offset follows
        # the physical tangent, as find_pick measured it)
        t_phys = gasket.tangent(phys)
        cy, sy = math.cos(choice.yaw_offset), math.sin(choice.yaw_offset)
        along = np.array([cy * t_phys[0] - sy * t_phys[1], sy * t_phys[0] + cy * t_phys[1]])
        pick_xy = rope_xy + choice.offset * np.array([-along[1], along[0]])
        pick_z, where = pick_height(channel.distance(rope_xy), spec, rim, gripper, raised)
        yaw_pick, yaw_place = pick_place_yaws(t_gasket, self.lay_tangent(channel, u, seg))
        yaw_pick, yaw_place = yaw_pick + choice.yaw_offset, yaw_place + choice.yaw_offset
        place_xy = channel.point(u)
        return Target(
            pick=Pose(float(pick_xy[0]), float(pick_xy[1]), pick_z, yaw_pick),
            place=Pose(float(place_xy[0]), float(place_xy[1]), rim + p.place_dz, yaw_place),
            gasket_s=g_pick, channel_u=u, note=f"pick {where}{note}",
        )

    def lay_tangent(self, channel: ChannelPath, u: float,
                    seg: int | None) -> np.ndarray:
        """The channel heading the rope is laid along at u: on a closed channel under a plan
        that lays each side as a straight channel (the paper's strategies), the side's own
        heading, also at its corners (the whole loop's tangent there is the corner's
        bisector, which would turn the side's laid stretch half the corner's turn)."""
        plan = self.read(bb.PLAN)
        if (seg is not None and channel.closed and plan is not None
                and plan.strategy in STRATEGIES):
            a, b = channel.u(0.0, seg), channel.u(1.0, seg)
            along = (u - a) % 1.0
            if along <= (b - a) + 1e-9:  # a pick moved along may carry the place off the side
                return channel.side_tangent(min(along / max(b - a, 1e-12), 1.0), seg)
        return channel.tangent(u)

    def workspace(self) -> Workspace:
        """The box the backend checks every target against: its own `workspace` where it
        names one (the robot's robot.yaml box), else the project's (the twin's)."""
        box = getattr(self.backend, "workspace", None)
        return box if isinstance(box, Workspace) else WORKSPACE

    def laid_in_view(self, start: np.ndarray, target: np.ndarray) -> np.ndarray:
        """target (a lay-down or a drag's end off the channel) pulled back towards start to
        lie VIEW_MARGIN_PX inside the last look's image: the workspace box reaches past the
        overhead image near the robot's base, and a rope laid there cannot be seen end to end.
        Unchanged without a look (no /frame)."""
        frame = self.read(bb.FRAME)
        if frame is None:
            return np.asarray(target, dtype=float)[:2]
        z = frame.camera.table_z + self.rope_radius
        return pulled_into_view(frame.camera, start, target, VIEW_MARGIN_PX, z)

    def gripper(self) -> Gripper:
        """The params the grasp geometry uses."""
        p = self.params
        return Gripper(jaw_opening=p.jaw_opening, pad_thickness=p.pad_thickness,
                       pad_length=p.pad_length, wall_margin=p.wall_margin,
                       max_pick_shift=p.max_pick_shift, grasp_z=p.grasp_z,
                       rope_clearance=p.rope_clearance, edge_margin=p.edge_margin,
                       mouth_grasp_dz=p.mouth_grasp_dz, rope_radius=self.rope_radius,
                       yaw_offsets=tuple(math.radians(y) for y in p.yaw_offsets))

    def jaw_clearance(self, channel: ChannelPath, body_half: float, centre: np.ndarray,
                      across: np.ndarray, along: np.ndarray) -> float:
        """Least distance from the open pads' footprint to the channel body, m (< 0: on it)."""
        return jaw_clearance(channel, body_half, centre, across, along, self.gripper())

    # --- motions ---------------------------------------------------------------------------

    def initialise(self) -> None:
        self._stage = "target"
        self.target = None
        super().initialise()

    def carry_height(self, t: Target) -> tuple[float, float]:
        """(lift z after the grasp, travel z to the place point)."""
        lift = t.pick.z + self.params.approach
        return lift, max(lift, t.place.z + self.params.approach)

    def motions(self) -> Iterator[Motion]:
        p = self.params
        t = self.target = self.compute_target()
        if p.skip_if_aligned:
            channel = ChannelPath.of(self.read(bb.CHANNEL))
            if covered(channel, gasket_path(self.read(bb.GASKET)), t.channel_u,
                       p.aligned_tolerance, p.aligned_span):
                self.feedback_message = "already in the channel: nothing to place"
                return
        lift, travel = self.carry_height(t)
        self._stage = "approach"
        yield self.open_jaws()
        # the travel to above the pick carries nothing: a joint move where no line goes
        yield MoveTo(Pose(t.pick.x, t.pick.y, lift, t.pick.yaw), p.speed, joint_ok=True)
        yield MoveTo(t.pick, p.slow_speed)
        self._stage = "grasp"
        yield Grasp()
        self._stage = "carry"
        yield MoveTo(t.pick.moved(dz=lift - t.pick.z), p.slow_speed)
        yield MoveTo(Pose(t.place.x, t.place.y, travel, t.place.yaw), p.speed)
        yield MoveTo(t.place, p.slow_speed)
        self._stage = "release"
        yield Release()
        _, c, seg = self.wanted()
        self.write(bb.LAST_PLACE, bb.PlaceResult(segment=seg, channel_s=c,
                                                 channel_u=t.channel_u))
        yield MoveTo(t.place.moved(dz=p.approach), p.slow_speed)
        self._stage = "done"

    def lay_low(self, t: Target, joint_ok: bool = False) -> Iterator[Motion]:
        """Pick at t.pick and lay down at t.place carried 1 cm over the table: a re-lay moves
        rope that is already out, and the rest of it slides after the jaws on the table."""
        p = self.params
        self._stage = "approach"
        yield self.open_jaws()
        yield MoveTo(Pose(t.pick.x, t.pick.y, t.pick.z + p.approach, t.pick.yaw), p.speed,
                     joint_ok=joint_ok)
        yield MoveTo(t.pick, p.slow_speed)
        self._stage = "grasp"
        yield Grasp()
        self._stage = "carry"
        yield MoveTo(t.pick.moved(dz=0.01), p.slow_speed)
        yield MoveTo(t.place.moved(dz=0.01), p.slow_speed)
        yield MoveTo(t.place, p.slow_speed)
        self._stage = "release"
        yield Release()
        yield MoveTo(t.place.moved(dz=p.approach), p.slow_speed)
        self._stage = "done"

    def open_jaws(self) -> Release:
        """Open to the pick opening: the backend's own unless jaw_opening was set."""
        p = self.params
        return Release(width=p.jaw_opening if "jaw_opening" in p.model_fields_set else None)

    def update(self) -> Status:
        status = super().update()
        if status == Status.RUNNING and self.target is not None:
            g = self.target.gasket_s
            self.feedback_message = f"{self._stage} s={g:.3f} ({self.target.note})"
        if status == Status.SUCCESS:
            self._attempts.clear()
        return status

    def fail(self, reason: str,
             code: FailureCode = FailureCode.UNSPECIFIED) -> Status:
        if self._stage == "grasp":
            code = FailureCode.GRASP_MISSED
            key = self._key()
            if key is not None:
                self._attempts[key] = self._attempts.get(key, 0) + 1
        elif self._stage == "target" and code == FailureCode.EXCEPTION:
            if reason.startswith("PickBlocked"):
                code = FailureCode.WALL_BLOCKED
            elif reason.startswith(("PickOutOfBox", "PlaceOutOfBox")):
                code = FailureCode.OUT_OF_REACH
            else:
                code = FailureCode.NO_TARGET
        return super().fail(f"{self._stage}: {reason}", code=code)

    def _key(self) -> tuple[int | None, float] | None:
        try:
            _, c, seg = self.wanted()
        except ValueError:
            return None
        return seg, round(c, 6)


def __getattr__(name: str) -> object:
    """Names that moved (PickBlocked to bt_gasket.planning.grasp; LAST_PLACE and PlaceResult
    to bt_gasket.blackboard); the old path works for one release."""
    if name == "PickBlocked":
        from bt_gasket.planning import grasp

        warnings.warn("skills.pick_place.PickBlocked is deprecated; import it from "
                      "bt_gasket.planning.grasp", DeprecationWarning, stacklevel=2)
        return grasp.PickBlocked
    if name in ("LAST_PLACE", "PlaceResult"):
        warnings.warn(f"bt_gasket.skills.pick_place.{name} moved to bt_gasket.blackboard.{name}",
                      DeprecationWarning, stacklevel=2)
        return getattr(bb, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
