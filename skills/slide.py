"""Slide: run the closed jaws along the channel with a small down force to seal it.

The paper's slide (20 N; the authors' code used 15 N) from one fraction to another, the
binary slide being two of them from the middle. It comes down at the near speed to where a
rope could first be met (planning/speeds.py, PRESS_SLOW_ABOVE) and feels for the surface
slowly only from there. The backend holds the down force; the skill
gives it the perceived centreline path and fails when the force wandered (a raised loop
caught the jaws: on the twin the force std was 80-110 N then, against 1-2 N when clean).
"""

from __future__ import annotations

import math
from typing import Any, ClassVar

from py_trees.common import Status
from pydantic import BaseModel, ConfigDict, Field

from bt_gasket import blackboard as bb
from bt_gasket.backends import base
from bt_gasket.blackboard import FailureCode
from bt_gasket.planning import ChannelPath, speeds
from bt_gasket.skill import Motions, MotionSkill


class Slide(MotionSkill):
    """Slide along the channel from from_s to to_s holding down_force_n (the paper's 20 N)."""

    class Params(BaseModel):
        model_config = ConfigDict(extra="forbid")
        down_force_n: float = Field(20.0, gt=0, le=60, description="N held while sliding")
        from_s: float | None = Field(None, ge=0, le=1, description="unset: the plan step's")
        to_s: float | None = Field(None, ge=0, le=1, description="unset: the plan step's")
        segment: int | None = Field(None, ge=0, description="closed channels: the side")
        speed: float = Field(speeds.SLIDE, gt=0, le=0.2, description="m/s along the channel")
        approach: float = Field(0.025, gt=0, description="m above the rim before and after")
        slow_above: float | None = Field(speeds.PRESS_SLOW_ABOVE, gt=0, description="m above "
                                         "the rim: come down at the near speed to here (no "
                                         "rope lies higher), so the slide's own slow descent "
                                         "to its force starts there; unset: from the approach "
                                         "height")
        max_force_std: float | None = Field(None, gt=0, description="N: fail when the force "
                                            "varied more than this (a snag); unset: never")
        jaw_width: float = Field(0.0, ge=0, description="m: jaw gap while sliding (closed)")

    params: Params

    READS: ClassVar[dict[str, str]] = {
        bb.PLAN: "the current step (when no fractions are given)",
        bb.CHANNEL: "the perceived channel",
    }

    def span(self) -> tuple[float, float, int | None]:
        p = self.params
        if p.from_s is not None and p.to_s is not None:
            return p.from_s, p.to_s, p.segment
        plan = self.read(bb.PLAN)
        step = plan.current if plan is not None else None
        if not isinstance(step, bb.SlideStep):
            raise ValueError(f"{self.name}: no from_s/to_s given and the current plan step is "
                             f"{getattr(step, 'op', 'missing')}, not slide")
        return step.from_s, step.to_s, step.segment

    def initialise(self) -> None:
        self.slide_info: dict[str, Any] = {}
        super().initialise()

    def motions(self) -> Motions:
        p = self.params
        channel_est = self.perceived(bb.CHANNEL)
        a, b, seg = self.span()
        path = ChannelPath.of(channel_est).side_path(a, b, seg)
        direction = path[min(2, len(path) - 1)] - path[0]
        yaw = math.atan2(direction[1], direction[0]) + math.pi / 2
        rim = channel_est.rim_height
        self.feedback_message = f"slide {a:.2f} -> {b:.2f}"
        yield base.Release(width=p.jaw_width)
        above = base.Pose(float(path[0][0]), float(path[0][1]), rim + p.approach, yaw)
        yield base.MoveTo(above, speeds.TRAVEL)
        if p.slow_above is not None and p.slow_above < p.approach:
            # the slide feels for the rope at 1 cm/s: over the air above it that is 1.4 s lost
            yield base.MoveTo(above.moved(dz=p.slow_above - p.approach), speeds.NEAR)
        self.slide_info = yield base.Slide.along(path, down_force_n=p.down_force_n,
                                                 speed=p.speed)
        end = path[-1]
        yield base.MoveTo(base.Pose(float(end[0]), float(end[1]), rim + p.approach,
                                    self.require_backend().tcp_pose().yaw), speeds.TRAVEL)

    def on_done(self) -> Status:
        info = self.slide_info
        std = info.get("force_std")
        limit = self.params.max_force_std
        if limit is not None and std is not None and std > limit:
            return self.fail(f"slide snagged: force std {std:.0f} N over {limit:.0f} N",
                             code=FailureCode.SLIDE_SNAGGED)
        if std is not None:
            self.feedback_message = (f"slid at {info.get('mean_force', 0.0):.0f} N "
                                     f"(std {std:.1f} N)")
        return Status.SUCCESS
