"""Plan: turn the perceived channel into the strategy's ordered steps (/plan)."""

from __future__ import annotations

from typing import ClassVar

from py_trees.common import Status
from pydantic import BaseModel, ConfigDict, Field

from bt_gasket import blackboard as bb
from bt_gasket.blackboard import FailureCode
from bt_gasket.planning import Strategy, make_plan
from bt_gasket.skill import Skill


class Plan(Skill):
    """Plan the strategy's pick-place, press and slide steps for the perceived channel."""

    class Params(BaseModel):
        model_config = ConfigDict(extra="forbid")
        strategy: Strategy = Field("binary_plus", description="insertion strategy")
        depth: float | None = Field(None, description="finest fraction: 1/8 open channels, "
                                    "1/4 per trapezoid side when unset")
        corner_guard: bool = Field(False, description="closed channels: press both sides of "
                                   "each corner, shift-place near corners, re-press sides")
        step: float | None = Field(None, gt=0.03, le=0.3, description="zipper: m between "
                                   "laid points (0.10 when unset)")

    params: Params

    READS: ClassVar[dict[str, str]] = {bb.CHANNEL: "the perceived channel",
                                       bb.GASKET: "the perceived gasket (zipper only)"}
    WRITES: ClassVar[dict[str, str]] = {bb.PLAN: "the ordered steps, cursor at 0"}

    def update(self) -> Status:
        channel = self.read(bb.CHANNEL)
        if channel is None:
            return self.fail("no /channel to plan on: run perceive first",
                             code=FailureCode.NO_CHANNEL)
        params = self.params
        try:
            plan = make_plan(params.strategy, channel, depth=params.depth,
                             corner_guard=params.corner_guard, gasket=self.read(bb.GASKET),
                             step=params.step)
        except ValueError as exc:
            return self.fail(str(exc), code=FailureCode.NO_PLAN)
        self.write(bb.PLAN, plan)
        self.feedback_message = f"{params.strategy} on {channel.kind}: {len(plan.steps)} steps"
        return Status.SUCCESS
