"""CheckAssembled: the final verification, by vision: how much of the channel holds the gasket.

A strategy tree succeeds only when this passes, so a run whose plan ran to the end with points
left out reports FAILURE with the share it reached, never a silent success. From above, a
seated gasket and one lying on the mouth look alike; so, where the backend has a front camera
(the twin's, or a cell's), the check also looks from the front, level with the rim, and fails
on any stretch of the channel where the gasket stands proud of it, naming the stretch (the
finish's re-press takes it from there). A backend without that camera is checked from above
alone, and the verdict says so.
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np
from py_trees.common import Status
from pydantic import BaseModel, ConfigDict, Field

from bt_gasket import blackboard as bb
from bt_gasket.blackboard import FailureCode
from bt_gasket.errors import BtGasketError
from bt_gasket.evaluation.vision import MIN_SECTION, channel_length, channel_line, raised_sections
from bt_gasket.planning import ChannelPath, gasket_path
from bt_gasket.skill import Skill


class CheckAssembled(Skill):
    """SUCCESS when the perceived gasket lies along at least min_fraction of the channel and
    no stretch of it stands proud of the rim in the front view."""

    class Params(BaseModel):
        model_config = ConfigDict(extra="forbid")
        min_fraction: float = Field(0.9, gt=0, le=1, description="share of the channel's "
                                    "length the gasket must lie in")
        tolerance: float = Field(0.006, gt=0, description="m: gasket centreline to channel")
        spacing: float = Field(0.005, gt=0, description="m between the channel points tested")
        front_camera: str | None = Field("front", description="the camera level with the "
                                         "rim that shows a gasket standing proud of it; "
                                         "unset, or one the backend lacks: from above only")
        min_proud: float = Field(MIN_SECTION, gt=0, description="m: a proud stretch shorter "
                                 "than this is left as pixel noise")

    params: Params

    READS: ClassVar[dict[str, str]] = {
        bb.CHANNEL: "the perceived channel",
        bb.GASKET: "the gasket perceived at the end",
        bb.FRAME: "the overhead frame of that look (for the front view's check)",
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
        proud, note = self.proud_sections(channel)
        if proud:
            where = ", ".join(f"s={a:.2f}-{b:.2f}" for a, b in proud)
            # the length raised_sections tested against min_proud
            mm = sum(b - a for a, b in proud) * channel_length(channel_line(channel)) * 1000
            return self.fail(f"{message}, but it stands proud of the rim at {where} "
                             f"({mm:.0f} mm): not pressed in there",
                             code=FailureCode.NOT_ASSEMBLED)
        self.feedback_message = message + note
        return Status.SUCCESS

    def proud_sections(self, channel: bb.ChannelEstimate) -> tuple[list[tuple[float, float]],
                                                                    str]:
        """The stretches (from_s, to_s) standing proud in the front view, and a note for the
        verdict when no front view could be had."""
        camera = self.params.front_camera
        overhead = self.read(bb.FRAME)
        if camera is None:
            return [], " (from above only)"
        if overhead is None or overhead.name != "overhead":
            return [], " (no overhead frame on /frame: from above only)"
        try:
            front = self.require_backend().capture(camera)
        except BtGasketError as exc:
            return [], f" (no {camera} view, {exc}: from above only)"
        return raised_sections(overhead, front, channel, self.params.min_proud), ""
