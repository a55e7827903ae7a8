"""CheckCorner: verify a corner and both its flanks, by vision and by the corner press's depth.

A corner that pops out leaves the gasket off the channel at the corner (vision) or stops the
corner press high (depth); a corner that pulls a seated side out shows as a flank the gasket
no longer covers. Either is reported on /last_failure with which part it is, so
`reseat_corner` presses that part, and a tree bounds how often.
"""

from __future__ import annotations

from typing import ClassVar

from py_trees.common import Status
from pydantic import BaseModel, ConfigDict, Field

from bt_gasket import blackboard as bb
from bt_gasket.blackboard import FailureCode
from bt_gasket.planning import ChannelPath, covered, gasket_path
from bt_gasket.planning.closed import FLANK, CornerPart, corner_parts
from bt_gasket.skill import Skill


class CornerParams(BaseModel):
    model_config = ConfigDict(extra="forbid")
    segment: int | None = Field(None, ge=0, description="the side the corner starts or ends; "
                                "unset: the current plan step's")
    corner_s: float | None = Field(None, description="0: the side's first corner, 1: its "
                                   "last; unset: the current plan step's")
    flank: float = Field(FLANK, gt=0, le=0.06, description="m either side of the corner")
    vision_tolerance: float = Field(0.006, gt=0, description="m: gasket centreline to "
                                    "channel point")
    vision_span: float = Field(0.008, ge=0, description="m: ... also this far before and "
                               "after each point")
    above_tolerance: float = Field(0.003, gt=0, description="m: a corner press stopped "
                                   "higher than this above the rim left the rope on the mouth")


def the_corner(skill: Skill, p: CornerParams) -> tuple[ChannelPath, list[CornerPart]]:
    """The perceived channel and the parts of the corner the params or the plan step name."""
    path = ChannelPath.of(skill.perceived(bb.CHANNEL))
    if not path.closed:
        raise ValueError("corners exist on closed channels only; this channel is open")
    seg, s = p.segment, p.corner_s
    if seg is None or s is None:
        plan = skill.read(bb.PLAN)
        step = plan.current if plan is not None else None
        seg = getattr(step, "segment", None) if seg is None else seg
        s = getattr(step, "channel_s", None) if s is None else s
    if seg is None or s not in (0.0, 1.0):
        raise ValueError(f"{skill.name}: no corner given and the current plan step is not "
                         "at one (s = 0 or 1 of a side)")
    return path, corner_parts(path.side_lengths(), seg, float(s), p.flank)


def parts_out(skill: Skill, p: CornerParams) -> tuple[list[CornerPart], list[str]]:
    """(the parts that are out, why each is), from /gasket and /last_press."""
    path, parts = the_corner(skill, p)
    gasket = gasket_path(skill.perceived(bb.GASKET))
    out: list[CornerPart] = []
    why: list[str] = []
    for part in parts:
        u = path.u(part.channel_s, part.segment)
        if not covered(path, gasket, u, p.vision_tolerance, p.vision_span):
            gap = gasket.distance(path.point(u))
            out.append(part)
            why.append(f"{part.name} out of the channel ({1000 * gap:.1f} mm off)")
    corner = parts[-1]
    press = skill.read(bb.LAST_PRESS)
    corner_u = path.u(corner.channel_s, corner.segment)
    if (press is not None and press.contact_z is not None and corner not in out
            and abs(press.channel_u - corner_u) * path.length < 0.005):
        dz = press.contact_z - press.rim_height
        if dz > p.above_tolerance:
            out.append(corner)
            why.append(f"corner press stopped {1000 * dz:.1f} mm above the rim (on the mouth)")
    return out, why


class CheckCorner(Skill):
    """SUCCESS when the corner and both flanks lie in the channel and the corner press sank."""

    Params = CornerParams
    params: CornerParams
    READS: ClassVar[dict[str, str]] = {
        bb.PLAN: "the current step (when no corner is given)",
        bb.CHANNEL: "the perceived channel",
        bb.GASKET: "the gasket perceived after the corner was pressed",
        bb.LAST_PRESS: "the corner press (its depth)",
    }
    WRITES: ClassVar[dict[str, str]] = {bb.SEATED: "the verdict at the corner (SeatCheck)"}

    def update(self) -> Status:
        try:
            out, why = parts_out(self, self.params)
            _, parts = the_corner(self, self.params)
        except ValueError as exc:
            return self.fail(str(exc), code=FailureCode.NO_PLAN)
        corner = parts[-1]
        where = f"corner at side {corner.segment}"
        detail = "; ".join(why) if why else "corner and both flanks in the channel"
        self.write(bb.SEATED, bb.SeatCheck(channel_s=corner.channel_s, seated=not out,
                                           by_vision=not any("out of" in w for w in why),
                                           detail=detail))
        if out:
            code = (FailureCode.MISALIGNED if any("out of" in w for w in why)
                    else FailureCode.NOT_SEATED)
            return self.fail(f"{where}: {detail}", code=code)
        self.feedback_message = f"{where}: {detail}"
        return Status.SUCCESS
