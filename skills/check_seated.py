"""CheckSeated: verify a point by two independent tests, press depth and vision.

Depth: the groove is as deep as the rope is thick, so a rope seated on the channel floor stops
the press with the tool at the rim; a rope left on the mouth stops it higher, and an empty
groove lets the closed jaws come down onto the rim, lower still. The failure code tells the
local recovery what to do: not_seated (press again), off_centre (stopped high and a few mm
to one side: it rests on a lip, nudge it), misaligned or no_gasket (place it again).
Vision: the freshly perceived gasket runs within a few millimetres of the channel at the point
and a little before and after it (it cannot tell seated from resting on the mouth, which is
why both tests run). Either test may be switched off.
One more use keeps a seated point from being pressed again: `point: step` checks the current
plan step's point by vision alone, for a press step on an open channel whose point an earlier
pick-place step of the plan laid and seated (that step ended only when its own press after
the jaws lifted, and a look, verified it): a reinforcing press where a fresh look still shows
the gasket in the channel has nothing left to do (the slides press along it later; a point
only laid, as in the zipper, is never passed this way).
"""

from __future__ import annotations

from typing import ClassVar, Literal

from py_trees.common import Status
from pydantic import BaseModel, ConfigDict, Field

from bt_gasket import blackboard as bb
from bt_gasket.blackboard import FailureCode
from bt_gasket.planning import ChannelPath, covered, gasket_path
from bt_gasket.skill import Skill


class CheckSeated(Skill):
    """Verify the last pressed point: seated by press depth, in the channel by vision."""

    class Params(BaseModel):
        model_config = ConfigDict(extra="forbid")
        depth: bool = Field(True, description="test the press depth")
        vision: bool = Field(True, description="test the perceived gasket")
        seated_dz: float = Field(0.0, description="m: contact height above the rim when "
                                 "seated")
        above_tolerance: float = Field(0.003, gt=0, description="m: higher than this above "
                                       "the seated height means the rope is still on the mouth")
        below_tolerance: float = Field(0.0012, gt=0, description="m: lower than this below "
                                       "it means the jaws met the rim: no rope under them")
        vision_tolerance: float = Field(0.006, gt=0, description="m: gasket centreline to "
                                        "channel point")
        vision_span: float = Field(0.015, ge=0, description="m: the gasket must also lie in "
                                   "the channel this far before and after the point (a "
                                   "gasket crossing the channel at an angle does not count)")
        off_centre: float = Field(0.002, ge=0, description="m: a rope stopped high and this "
                                  "far off the centreline rests on a lip (code off_centre)")
        rim_contact_gap: float = Field(0.013, gt=0, description="m: a press that stopped "
                                       "at seated depth with the perceived gasket farther than "
                                       "this (a rope diameter) from the point met a rim, not "
                                       "the rope: not seated by depth either")
        point: Literal["press", "step"] = Field("press", description="what to verify: the "
                                               "last press (/last_press), or the current plan "
                                               "step's point by vision alone (no press)")
        end_margin: float = Field(0.02, ge=0, description="m: on an open channel, look this "
                                  "far in from the ends (the rope's cut end and the channel's "
                                  "end wall blur there)")

    params: Params

    READS: ClassVar[dict[str, str]] = {
        bb.LAST_PRESS: "the press to verify",
        bb.PLAN: "the current step (point: step)",
        bb.CHANNEL: "the perceived channel",
        bb.GASKET: "the gasket perceived after the press",
    }
    WRITES: ClassVar[dict[str, str]] = {bb.SEATED: "the verdict (SeatCheck)"}

    def update(self) -> Status:
        p = self.params
        if p.point == "step":
            press = self.step_point()
            if press is None:
                return self.fail("the current step is no press at a point an earlier "
                                 "pick-place seated", code=FailureCode.NO_PRESS)
        else:
            press = self.read(bb.LAST_PRESS)
        if press is None:
            return self.fail("nothing to verify: no press has run", code=FailureCode.NO_PRESS)
        if p.point == "step":
            p = p.model_copy(update={"depth": False})
        by_depth = by_vision = None
        details: list[str] = []
        code = FailureCode.UNSPECIFIED
        if p.depth:
            if press.contact_z is None:
                by_depth, code = False, FailureCode.PRESS_FAILED
                details.append("the press never reached its force")
            else:
                dz = press.contact_z - press.rim_height - p.seated_dz
                by_depth = -p.below_tolerance <= dz <= p.above_tolerance
                details.append(f"contact {1000 * dz:+.1f} mm from seated")
                if dz > p.above_tolerance:
                    code = FailureCode.NOT_SEATED
                elif dz < -p.below_tolerance:
                    code = FailureCode.NO_GASKET
        if p.vision:
            channel, gasket = self.read(bb.CHANNEL), self.read(bb.GASKET)
            if channel is None or gasket is None:
                return self.fail("no /channel or /gasket to verify against: run perceive",
                                 code=FailureCode.NO_PERCEPTION)
            path = ChannelPath.of(channel)
            u = press.channel_u
            g = gasket_path(gasket)
            du = p.vision_span / max(path.length, 1e-6)
            us = [u - du, u, u + du]
            if not path.closed:
                # the span too stays end_margin in from the ends: a rope seated up to a few
                # mm short of the end wall is no rope crossing the channel at an angle, and
                # pressing it again changes nothing
                m = p.end_margin / max(path.length, 1e-6)
                u, us = min(max(u, m), 1.0 - m), [min(max(x, m), 1.0 - m) for x in us]
            gap = g.distance(path.point(u))
            by_vision = all(covered(path, g, x, p.vision_tolerance) for x in us)
            details.append(f"gasket {1000 * gap:.1f} mm off the channel"
                           + ("" if by_vision or gap > p.vision_tolerance
                              else " but crossing it at an angle"))
            if not by_vision:
                code = FailureCode.MISALIGNED
            elif code == FailureCode.NOT_SEATED and gap >= p.off_centre:
                code = FailureCode.OFF_CENTRE
            if by_depth and gap > p.rim_contact_gap:
                # near a corner the jaws can stop on the other side's rim at seated depth
                # with no rope under them: depth alone would call that seated
                by_depth = False
                details.append("the press met a rim, not the rope")
        seated = all(v is not False for v in (by_depth, by_vision))
        detail = "; ".join(details)
        self.write(bb.SEATED, bb.SeatCheck(channel_s=press.channel_s, seated=seated,
                                           by_depth=by_depth, by_vision=by_vision, detail=detail))
        where = f"s={press.channel_s:.3f}" + (f" side {press.segment}"
                                              if press.segment is not None else "")
        if not seated:
            return self.fail(f"not seated at {where}: {detail}", code=code)
        self.feedback_message = f"seated at {where}: {detail}"
        return Status.SUCCESS

    def _step(self) -> bb.PickPlace | bb.Press | None:
        plan = self.read(bb.PLAN)
        step = plan.current if plan is not None else None
        return step if isinstance(step, bb.PickPlace | bb.Press) else None

    def step_point(self) -> bb.PressResult | None:
        """The current press step's point as a press that measured nothing (vision checks
        it); None unless an earlier pick-place step of the plan seated that point."""
        plan, step, channel = self.read(bb.PLAN), self._step(), self.read(bb.CHANNEL)
        if not isinstance(step, bb.Press) or plan is None or channel is None or channel.closed:
            return None  # closed channels: the corner plans' presses are not measured this way
        if not any(isinstance(e, bb.PickPlace) and e.seat and e.segment == step.segment
                   and abs(e.channel_s - step.channel_s) < 1e-6
                   for e in plan.steps[:plan.cursor]):
            return None
        u = ChannelPath.of(channel).u(step.channel_s, step.segment)
        return bb.PressResult(channel_u=u, segment=step.segment, channel_s=step.channel_s,
                              rim_height=channel.rim_height, reached=False)
