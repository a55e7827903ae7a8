"""PlanDone: a condition, SUCCESS once every step of /plan has run."""

from __future__ import annotations

from typing import ClassVar

from py_trees.common import Status

from bt_gasket import blackboard as bb
from bt_gasket.blackboard import FailureCode
from bt_gasket.skill import Skill


class PlanDone(Skill):
    """SUCCESS when /plan's cursor is past its last step, else FAILURE (not a fault)."""

    READS: ClassVar[dict[str, str]] = {bb.PLAN: "the plan"}

    def update(self) -> Status:
        plan = self.read(bb.PLAN)
        if plan is None:
            return self.fail("no /plan: run plan first", code=FailureCode.NO_PLAN)
        self.feedback_message = f"{plan.cursor}/{len(plan.steps)} steps"
        return Status.SUCCESS if plan.done else Status.FAILURE
