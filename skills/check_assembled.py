"""CheckAssembled: the final verification, by vision: how much of the channel holds the gasket.

A strategy tree succeeds only when this passes, so a run whose plan ran to the end with points
left out reports FAILURE with the share it reached, never a silent success. Vision cannot tell
seated from resting on the mouth; the presses' depth checks covered that step by step.
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np
from py_trees.common import Status
from pydantic import BaseModel, ConfigDict, Field

from bt_gasket import blackboard as bb
from bt_gasket.blackboard import FailureCode
from bt_gasket.planning import ChannelPath, gasket_path
from bt_gasket.skill import Skill


class CheckAssembled(Skill):
    """SUCCESS when the perceived gasket lies along at least min_fraction of the channel."""

    class Params(BaseModel):
        model_config = ConfigDict(extra="forbid")
        min_fraction: float = Field(0.9, gt=0, le=1, description="share of the channel's "
                                    "length the gasket must lie in")
        tolerance: float = Field(0.006, gt=0, description="m: gasket centreline to channel")
        spacing: float = Field(0.005, gt=0, description="m between the channel points tested")

    params: Params

    READS: ClassVar[dict[str, str]] = {
        bb.CHANNEL: "the perceived channel",
        bb.GASKET: "the gasket perceived at the end",
    }

    def update(self) -> Status:
        channel, gasket = self.read(bb.CHANNEL), self.read(bb.GASKET)
        if channel is None or gasket is None:
            return self.fail("nothing to check: no /channel or /gasket",
                             code=FailureCode.NO_PERCEPTION)
        path, rope = ChannelPath.of(channel), gasket_path(gasket)
        n = max(int(path.length / self.params.spacing), 2)
        us = np.linspace(0.0, 1.0, n, endpoint=not path.closed)
        inside = [rope.distance(path.point(float(u))) <= self.params.tolerance for u in us]
        share = float(np.mean(inside))
        message = f"gasket in the channel along {100 * share:.0f}% of it"
        if share < self.params.min_fraction:
            return self.fail(f"{message} (need {100 * self.params.min_fraction:.0f}%)",
                             code=FailureCode.NOT_ASSEMBLED)
        self.feedback_message = message
        return Status.SUCCESS
