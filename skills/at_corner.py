"""AtCorner: a condition, SUCCESS when /plan's current step lies on a corner of a closed channel."""

from __future__ import annotations

from typing import ClassVar

from py_trees.common import Status

from bt_gasket import blackboard as bb
from bt_gasket.blackboard import FailureCode
from bt_gasket.planning import is_corner_step
from bt_gasket.skill import Skill


class AtCorner(Skill):
    """SUCCESS when the current plan step is at s = 0 or 1 of a side (a corner)."""

    READS: ClassVar[dict[str, str]] = {bb.PLAN: "the plan"}

    def update(self) -> Status:
        plan = self.read(bb.PLAN)
        if plan is None:
            return self.fail("no /plan: run plan first", code=FailureCode.NO_PLAN)
        step = plan.current
        at = step is not None and is_corner_step(step)
        self.feedback_message = f"step {plan.cursor}: {'at a corner' if at else 'not a corner'}"
        return Status.SUCCESS if at else Status.FAILURE
