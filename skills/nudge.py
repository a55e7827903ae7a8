"""Nudge: push a gasket resting on one lip of the groove sideways into the mouth.

The twin's commonest placement fault: released a few millimetres off the centreline, the rope
comes to rest on one lip, and a 40 N press there only pins it down. The closed jaws are set on
the rim beside the rope, on the far side from the groove, and swept across until the rope's
axis is over the centreline; the press that follows seats it. The side comes from vision.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from typing import ClassVar

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from bt_gasket import blackboard as bb
from bt_gasket.backends.base import Motion, MoveTo, Pose, Release
from bt_gasket.geometry.channels import GasketSpec
from bt_gasket.planning import ChannelPath, gasket_path, speeds
from bt_gasket.skill import MotionSkill


class NudgeRefused(ValueError):
    """The scene does not allow a sideways push (the reason says why)."""


class Nudge(MotionSkill):
    """Sweep the closed jaws across the rim to push an off-centre gasket into the groove."""

    class Params(BaseModel):
        model_config = ConfigDict(extra="forbid")
        channel_s: float | None = Field(None, ge=0, le=1, description="unset: the plan step's")
        segment: int | None = Field(None, ge=0, description="closed channels: the side")
        height: float = Field(0.002, ge=0, description="m: jaw tips above the rim")
        tip_half_width: float = Field(0.0045, gt=0, description="m: half the closed tips")
        clearance: float = Field(0.003, ge=0, description="m: start this far beside the rope")
        overshoot: float = Field(0.001, ge=0, description="m: push the axis past the centre")
        min_offset: float = Field(0.001, ge=0, description="m: below this, push from the "
                                  "side the rope leans to anyway")
        speed: float = Field(0.01, gt=0, le=0.05, description="m/s of the sweep")
        max_angle: float = Field(15.0, gt=0, le=90, description="deg: refuse when the gasket "
                                 "crosses the channel at a steeper angle")

    params: Params

    READS: ClassVar[dict[str, str]] = {
        bb.PLAN: "the current step (when no s is given)",
        bb.CHANNEL: "the perceived channel",
        bb.GASKET: "the perceived gasket (which side it leans to)",
    }

    def motions(self) -> Iterator[Motion]:
        p = self.params
        channel_est, gasket_est = self.perceived(bb.CHANNEL), self.perceived(bb.GASKET)
        s, seg = p.channel_s, p.segment
        if s is None:
            plan = self.read(bb.PLAN)
            step = plan.current if plan is not None else None
            if not isinstance(step, bb.PickPlace | bb.Press):
                raise ValueError(f"{self.name}: no channel_s given and the current step is "
                                 f"{getattr(step, 'op', 'missing')}")
            s, seg = step.channel_s, step.segment
        channel = ChannelPath.of(channel_est)
        u = channel.u(s, seg)
        centre, tangent = channel.point(u), channel.tangent(u)
        normal = np.array([-tangent[1], tangent[0]])
        gasket = gasket_path(gasket_est)
        g_u, _ = gasket.nearest(centre)
        offset = float((gasket.point(g_u) - centre) @ normal)
        g_t = gasket.tangent(g_u)
        angle = math.degrees(math.acos(min(abs(float(g_t @ tangent)), 1.0)))
        if angle > p.max_angle:
            raise NudgeRefused(f"the gasket crosses the channel at {angle:.0f} deg here; a "
                               "sideways push cannot lay it in")
        side = 1.0 if offset >= 0 else -1.0
        r = GasketSpec().diameter / 2
        start = side * (max(abs(offset), p.min_offset) + r + p.tip_half_width + p.clearance)
        end = -side * p.overshoot + side * (r + p.tip_half_width)
        z = channel_est.rim_height + p.height
        yaw = math.atan2(tangent[1], tangent[0]) + math.pi / 2
        a, b = centre + start * normal, centre + end * normal
        if gasket.distance(a) < r + p.tip_half_width + 0.002:
            raise NudgeRefused("the gasket lies where the jaws would come down to push it")
        self.feedback_message = f"nudge {1000 * offset:+.1f} mm off-centre gasket"
        yield Release(width=0.0)
        yield MoveTo(Pose(float(a[0]), float(a[1]), z + 0.025, yaw), speeds.TRAVEL,
                     joint_ok=True)  # the travel there: nothing carried
        yield MoveTo(Pose(float(a[0]), float(a[1]), z, yaw), p.speed)
        yield MoveTo(Pose(float(b[0]), float(b[1]), z, yaw), p.speed)
        yield MoveTo(Pose(float(b[0]), float(b[1]), z + 0.025, yaw), speeds.NEAR)
