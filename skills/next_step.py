"""NextStep: move the plan's cursor past the step just done."""

from __future__ import annotations

from typing import ClassVar

from py_trees.common import Status
from pydantic import BaseModel, ConfigDict, Field

from bt_gasket import blackboard as bb
from bt_gasket.blackboard import FailureCode
from bt_gasket.skill import Skill


class NextStep(Skill):
    """Advance /plan's cursor to the next step (FAILURE when the plan is already done)."""

    class Params(BaseModel):
        model_config = ConfigDict(extra="forbid")
        section: bool = Field(False, description="skip the rest of the current section "
                              "(the zipper's arm) instead of one step")

    params: Params

    READS: ClassVar[dict[str, str]] = {bb.PLAN: "the plan"}
    WRITES: ClassVar[dict[str, str]] = {bb.PLAN: "the plan with its cursor advanced"}

    def update(self) -> Status:
        plan = self.read(bb.PLAN)
        if plan is None:
            return self.fail("no /plan: run plan first", code=FailureCode.NO_PLAN)
        if plan.done:
            return self.fail("the plan has no step left to advance past",
                             code=FailureCode.PLAN_DONE)
        if self.params.section:
            skipped = plan.next_section() - plan.cursor
            plan = plan.model_copy(update={"cursor": plan.cursor + skipped})
            self.write(bb.PLAN, plan)
            self.feedback_message = (f"gave up on {skipped} step(s) of this section; at step "
                                     f"{plan.cursor} of {len(plan.steps)}")
            return Status.SUCCESS
        plan = plan.model_copy(update={"cursor": plan.cursor + 1})
        self.write(bb.PLAN, plan)
        self.feedback_message = f"step {plan.cursor} of {len(plan.steps)} done"
        return Status.SUCCESS
