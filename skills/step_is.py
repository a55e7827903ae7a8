"""StepIs: a condition on the kind of /plan's current step, to dispatch it in a tree."""

from __future__ import annotations

from typing import ClassVar, Literal

from py_trees.common import Status
from pydantic import BaseModel, ConfigDict, Field, model_validator

from bt_gasket import blackboard as bb
from bt_gasket.blackboard import FailureCode
from bt_gasket.skill import Skill


class StepIs(Skill):
    """SUCCESS when the current plan step is of kind op (and, if given, its shift flag)."""

    class Params(BaseModel):
        model_config = ConfigDict(extra="forbid")
        op: Literal["pick_place", "press", "slide"] = Field(description="step kind")
        shift: bool | None = Field(None, description="pick_place only: require this shift "
                                   "flag (shift-place near corners)")
        seat: bool | None = Field(None, description="pick_place only: require this seat "
                                  "flag (False: a later slide seats the point)")

        @model_validator(mode="after")
        def _flags_only_for_pick_place(self) -> StepIs.Params:
            if self.op != "pick_place" and (self.shift is not None or self.seat is not None):
                raise ValueError("shift and seat apply to op pick_place only")
            return self

    params: Params

    READS: ClassVar[dict[str, str]] = {bb.PLAN: "the plan"}

    def update(self) -> Status:
        plan = self.read(bb.PLAN)
        if plan is None:
            return self.fail("no /plan: run plan first", code=FailureCode.NO_PLAN)
        step = plan.current
        if step is None:
            self.feedback_message = "plan done"
            return Status.FAILURE
        match = step.op == self.params.op
        for flag in ("shift", "seat"):
            wanted = getattr(self.params, flag)
            if match and wanted is not None:
                match = bool(getattr(step, flag)) == wanted
        self.feedback_message = f"step {plan.cursor}: {step.op}"
        return Status.SUCCESS if match else Status.FAILURE
