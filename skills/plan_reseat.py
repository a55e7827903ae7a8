"""PlanReseat: after a failed final check, a plan that presses in what stands proud of the rim.

The final check fails, naming the stretch, when the front view shows the gasket along the
channel but standing proud of the rim there (a stretch lying on the mouth, not pressed in).
This looks again the same way (the overhead frame on /frame, the front camera) and writes a
new /plan over each such stretch of an open channel: a press at its middle, then a slide
along it from a little before to a little after (the paper's seating moves), so the tree's
run_plan seats it and the check runs once more. With nothing proud to press (or a closed
channel, whose sides the corner plans seat) it fails without a failure of its own, so the
check's reason stays the run's.
"""

from __future__ import annotations

from typing import ClassVar

from py_trees.common import Status
from pydantic import BaseModel, ConfigDict, Field

from bt_gasket import blackboard as bb
from bt_gasket.errors import BtGasketError
from bt_gasket.evaluation.vision import MIN_SECTION, raised_sections
from bt_gasket.planning import ChannelPath
from bt_gasket.skill import Skill


class PlanReseat(Skill):
    """Write /plan: a press and a slide over each stretch standing proud of the rim."""

    class Params(BaseModel):
        model_config = ConfigDict(extra="forbid")
        front_camera: str = Field("front", description="the camera level with the rim")
        margin: float = Field(0.03, ge=0, description="m: slide this far past each end of a "
                              "proud stretch (its flanks rise below what the camera resolves)")
        min_proud: float = Field(MIN_SECTION, gt=0, description="m: shorter proud stretches "
                                 "are left as pixel noise")

    params: Params

    READS: ClassVar[dict[str, str]] = {
        bb.CHANNEL: "the perceived channel",
        bb.FRAME: "the overhead frame of the last look",
    }
    WRITES: ClassVar[dict[str, str]] = {bb.PLAN: "the re-press plan"}

    def update(self) -> Status:
        channel, overhead = self.read(bb.CHANNEL), self.read(bb.FRAME)
        if channel is None or overhead is None or channel.closed:
            self.feedback_message = "nothing to re-press: no open channel or overhead frame"
            return Status.FAILURE
        try:
            front = self.require_backend().capture(self.params.front_camera)
        except BtGasketError as exc:
            self.feedback_message = f"nothing to re-press: no {self.params.front_camera} view"
            self.feedback_message += f" ({exc})"
            return Status.FAILURE
        proud = raised_sections(overhead, front, channel, self.params.min_proud)
        if not proud:
            self.feedback_message = "nothing stands proud of the rim"
            return Status.FAILURE
        m = self.params.margin / max(ChannelPath.of(channel).length, 1e-6)
        steps: list[bb.Step] = []
        for a, b in proud:
            lo, hi = max(a - m, 0.0), min(b + m, 1.0)
            steps += [bb.Press(channel_s=(a + b) / 2), bb.SlideStep(from_s=lo, to_s=hi)]
        self.write(bb.PLAN, bb.InsertionPlan(strategy="reseat", steps=steps))
        self.feedback_message = "re-press " + ", ".join(f"s={a:.2f}-{b:.2f}" for a, b in proud)
        return Status.SUCCESS
