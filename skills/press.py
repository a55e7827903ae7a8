"""Press: push the gasket into the channel at s until the tool feels the force threshold.

The paper's press (40 N; the authors' code used 50 N): closed jaws across the groove, lowered
at 1 cm/s until the force threshold; this press travels at the free-move speed to 2.5 cm
above the rim, comes down at 5 cm/s to just above where a rope resting on the mouth is met
(rim + 11 mm, planning/speeds.py) and at the contact speed only from there. The height
at which the threshold was reached is kept on /last_press, for check_seated's depth test.
"""

from __future__ import annotations

import math
import warnings
from typing import Any, ClassVar

from py_trees.common import Status
from pydantic import BaseModel, ConfigDict, Field

from bt_gasket import blackboard as bb
from bt_gasket.backends.base import MoveTo, Pose, PressUntil, Release
from bt_gasket.blackboard import FailureCode
from bt_gasket.planning import ChannelPath, speeds
from bt_gasket.skill import Motions, MotionSkill


class Press(MotionSkill):
    """Press the gasket into the channel at s until force_n (the paper's 40 N)."""

    class Params(BaseModel):
        model_config = ConfigDict(extra="forbid")
        force_n: float = Field(40.0, gt=0, le=120, description="N: stop at this force")
        channel_s: float | None = Field(None, ge=0, le=1, description="unset: the plan step's")
        segment: int | None = Field(None, ge=0, description="closed channels: the side")
        offset: float = Field(0.0, description="m along the channel from s (a press beside it)")
        approach: float = Field(0.025, gt=0, description="m above the rim to start from")
        speed: float = Field(speeds.PRESS_CONTACT, gt=0, le=0.05, description="m/s descent "
                             "near the contact (authors: 1 cm/s all the way)")
        slow_above: float | None = Field(speeds.PRESS_SLOW_ABOVE, gt=0, description="m above "
                                         "the rim: come down fast to here (no rope lies "
                                         "higher), then at speed; unset: at speed from the "
                                         "approach height")
        below_rim: float = Field(0.0015, ge=0, description="m: the tips go at most this far "
                                 "below the rim (the closed pads stay above it), so an empty "
                                 "groove ends the press without hitting the rim")
        corner_clearance: float = Field(0.016, ge=0, description="m: press no nearer a "
                                        "corner or a channel end (the jaws are 24 mm long)")
        jaw_width: float = Field(0.0, ge=0, description="m: jaw gap while pressing (closed)")
        open_before_lift: float | None = Field(0.03, ge=0, description="m: open the jaws to "
                                               "this gap before lifting (frees a rope caught "
                                               "under them); unset: lift closed")

    params: Params

    READS: ClassVar[dict[str, str]] = {
        bb.PLAN: "the current step (when no s is given)",
        bb.CHANNEL: "the perceived channel",
        bb.LAST_PLACE: "where the current pick-place step actually laid the gasket",
    }
    WRITES: ClassVar[dict[str, str]] = {bb.LAST_PRESS: "where the threshold was reached"}

    def where(self) -> tuple[float, int | None]:
        p = self.params
        if p.channel_s is not None:
            return p.channel_s, p.segment
        plan = self.read(bb.PLAN)
        step = plan.current if plan is not None else None
        if isinstance(step, bb.PickPlace | bb.Press):
            return step.channel_s, step.segment
        raise ValueError(f"{self.name}: no channel_s given and the current plan step is "
                         f"{getattr(step, 'op', 'missing')}, not pick_place or press")

    def initialise(self) -> None:
        self.result: bb.PressResult | None = None  # set by motions(), read by on_done
        super().initialise()

    def motions(self) -> Motions:
        p = self.params
        channel_est = self.perceived(bb.CHANNEL)
        channel = ChannelPath.of(channel_est)
        s, seg = self.where()
        # keep the 24 mm long jaws off a corner (closed) or the end wall (open channels)
        span = channel.side_lengths()[seg] if seg is not None and channel.closed else (
            channel.length)
        room = min(p.corner_clearance / max(span, 1e-6), 0.5)
        s = min(max(s, room), 1.0 - room)
        u = channel.u(s, seg)
        placed = self.read(bb.LAST_PLACE) if p.channel_s is None else None
        plan = self.read(bb.PLAN)
        step = plan.current if plan is not None else None
        if (placed is not None and isinstance(step, bb.PickPlace)
                and placed.segment == step.segment
                and abs(placed.channel_s - step.channel_s) < 1e-6):
            # seat the point where the pick-place laid it, not the nominal one: a pick moved
            # along the gasket (wall clearance, re-grasp shift) moved the place point with it,
            # still keeping the jaws off the corner or the end wall (jaws centred on an open
            # channel's end have rope under half of them at most)
            u = placed.channel_u
            if seg is not None or not channel.closed:
                a, b = channel.u(room, seg), channel.u(1.0 - room, seg)
                u = min(max(u, a), b)
        u = u + p.offset / max(channel.length, 1e-6)
        xy, t = channel.point(u), channel.tangent(u)
        yaw = math.atan2(t[1], t[0]) + math.pi / 2
        rim = channel_est.rim_height
        above = Pose(float(xy[0]), float(xy[1]), rim + p.approach, yaw)
        self.result = bb.PressResult(channel_u=u, segment=seg, channel_s=s, rim_height=rim,
                                  reached=False)
        yield Release(width=p.jaw_width)
        yield MoveTo(above, speeds.TRAVEL, joint_ok=True)  # the travel there: nothing carried
        start = p.approach
        if p.slow_above is not None and p.slow_above < p.approach:
            start = p.slow_above
            yield MoveTo(above.moved(dz=start - p.approach), speeds.NEAR)
        info = yield PressUntil(force_n=p.force_n, max_travel=start + p.below_rim,
                                speed=p.speed)
        self.result = record_reached_press(self, self.result, info)
        if p.open_before_lift is not None:
            yield Release(width=p.open_before_lift)
        yield MoveTo(above, speeds.TRAVEL)

    def fail(self, reason: str,
             code: FailureCode = FailureCode.UNSPECIFIED) -> Status:
        if self.result is not None and code == FailureCode.MOTION_FAILED:
            self.result, code = record_failed_press(self, self.result)
        return super().fail(reason, code=code)

    def on_done(self) -> Status:
        r = self.result
        if r is not None and r.contact_z is not None:
            self.feedback_message = (f"pressed s={r.channel_s:.3f}: {self.params.force_n:.0f} N "
                                     f"at {1000 * (r.contact_z - r.rim_height):+.1f} mm from rim")
        return Status.SUCCESS


def record_reached_press(skill: MotionSkill, result: Any, info: dict[str, Any]) -> Any:
    """A press that reached its force: /last_press gets where it met the rope and how hard."""
    result = result.model_copy(update={"contact_z": info.get("contact_z"),
                                       "peak_force": info.get("peak_force"), "reached": True})
    skill.write(bb.LAST_PRESS, result)
    return result


def record_failed_press(skill: MotionSkill, result: Any) -> tuple[Any, FailureCode]:
    """A press that stopped short: /last_press gets where it met what, and the code says
    whether anything was under the jaws (it went all the way down: nothing was)."""
    info = skill.handle.info if skill.handle is not None else {}
    result = result.model_copy(update={"contact_z": info.get("contact_z"),
                                       "peak_force": info.get("peak_force")})
    skill.write(bb.LAST_PRESS, result)
    z = skill.require_backend().tcp_pose().z
    code = FailureCode.NO_GASKET if z < result.rim_height - 0.001 else FailureCode.PRESS_FAILED
    return result, code


def __getattr__(name: str) -> Any:
    """LAST_PRESS and PressResult moved to bt_gasket.blackboard; the old path warns."""
    if name in ("LAST_PRESS", "PressResult"):
        warnings.warn(f"bt_gasket.skills.press.{name} moved to bt_gasket.blackboard.{name}",
                      DeprecationWarning, stacklevel=2)
        return getattr(bb, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
