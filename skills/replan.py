"""Replan: the global recovery. Re-place what came out, then carry on with the plan.

Run after a fresh perceive of the whole scene: every finished pick-place whose channel point
the gasket no longer covers is placed (and pressed) again before the remaining steps. The step
that failed has had its local recovery already: a pick-place is deferred after the other
placements of its side (they pull the gasket closer to it), any other step is dropped (the
reinforcing presses and slides come back to that point), and a step that fails again after
being deferred is dropped, so one stubborn point cannot use up the trial. Re-plans that
re-place and defer are bounded (max_replans); past that budget a failing step is simply
dropped, and once give_up_after steps have been dropped so (no step is left that the
recoveries can do) the re-plan fails at once with the reason, so a hopeless tail ends the
run instead of idling to the time limit. A gasket lying against the wall where no way out
reaches it ends sooner: after walled_after re-plans in a row that each followed a
wall-blocked failure with no step finished in between, the re-plan fails at once (each such
re-plan has already cost a whole round of the ways out). The reason is always on
/last_failure; the trial record's end_reason is then `gave_up`.
"""

from __future__ import annotations

from typing import ClassVar

from py_trees.common import Status
from pydantic import BaseModel, ConfigDict, Field

from bt_gasket import blackboard as bb
from bt_gasket.blackboard import FailureCode
from bt_gasket.planning import ChannelPath, gasket_path, misplaced_placements, replan
from bt_gasket.skill import Skill


class Replan(Skill):
    """Re-plan the remaining steps from a fresh perception (bounded global recovery)."""

    class Params(BaseModel):
        model_config = ConfigDict(extra="forbid")
        max_replans: int = Field(6, ge=0, description="re-plans that re-place or defer, in "
                                 "one run; past them a failing step is only dropped")
        tolerance: float = Field(0.006, gt=0, description="m: a placed point counts as out "
                                 "when the gasket passes farther than this from it")
        span: float = Field(0.02, ge=0, description="m: ... or from the channel this far "
                            "before or after it")
        max_redo: int = Field(4, ge=0, description="points re-placed per re-plan at most")
        give_up_after: int | None = Field(6, ge=0, description="steps dropped past the "
                                          "budget before the run ends with the reason; "
                                          "unset: drop to the plan's end")
        walled_after: int | None = Field(3, ge=1, description="re-plans in a row after a "
                                         "wall-blocked failure, with no step finished "
                                         "between them, before the run ends with the "
                                         "reason; unset: never for that alone")

    params: Params

    READS: ClassVar[dict[str, str]] = {
        bb.CHANNEL: "the perceived channel",
        bb.GASKET: "the freshly perceived gasket",
    }
    WRITES: ClassVar[dict[str, str]] = {bb.PLAN: "the plan with the re-placements queued"}

    def __init__(self, *args: object, **kwargs: object) -> None:
        super().__init__(*args, **kwargs)  # type: ignore[arg-type]
        self.replans = 0
        self.dropped = 0  # steps dropped past the budget
        self._failed_before: set[str] = set()
        self.walled = 0  # re-plans in a row after wall_blocked with no step finished
        self._walled_cursor: int | None = None

    def update(self) -> Status:
        plan, channel, gasket = (self.read(k) for k in (bb.PLAN, bb.CHANNEL, bb.GASKET))
        if plan is None or channel is None or gasket is None:
            return self.fail("nothing to re-plan: needs /plan, /channel and /gasket",
                             code=FailureCode.NO_PLAN)
        last = self.read(bb.LAST_FAILURE)
        why = f"{last.skill}: {last.reason}" if last is not None else "a step failed"
        step = plan.current
        walled = self._walled_in(plan, last)
        if self.replans >= self.params.max_replans:
            if step is None:
                return self.fail(f"gave up after {self.replans} re-plans; last: {why}",
                                 code=FailureCode.REPLANS_EXHAUSTED)
            limit = self.params.give_up_after
            if limit is not None and self.dropped >= limit:
                return self.fail(f"gave up: {self.dropped} steps dropped after "
                                 f"{self.replans} re-plans, {len(plan.steps) - plan.cursor} "
                                 f"left that the recoveries could not do; last: {why}",
                                 code=FailureCode.REPLANS_EXHAUSTED)
            if walled:
                return self._walled_out(why)
            # the budget is spent: no more re-placements, only move past the failing step
            self.dropped += 1
            self.write(bb.PLAN, replan(plan, [], drop_current=True))
            self.feedback_message = (f"re-plan budget ({self.params.max_replans}) spent: "
                                     f"drop the failing step (after {why})")
            return Status.SUCCESS
        if walled:
            return self._walled_out(why)
        self.replans += 1
        key = step.model_dump_json() if step is not None else ""
        again = key in self._failed_before
        self._failed_before.add(key)
        out = misplaced_placements(plan, ChannelPath.of(channel), gasket_path(gasket),
                                   self.params.tolerance, self.params.span)
        out = [i for i in out if i < plan.cursor][: self.params.max_redo]
        defer = isinstance(step, bb.PickPlace) and not again
        new_plan = replan(plan, out, drop_current=not defer, defer_current=defer)
        self.write(bb.PLAN, new_plan)
        self.feedback_message = (f"re-plan {self.replans}: re-place {len(out)} point(s)"
                                 f"{', defer' if defer else ', drop'} the failing step; "
                                 f"{len(new_plan.steps)} steps left (after {why})")
        return Status.SUCCESS

    def _walled_out(self, why: str) -> Status:
        return self.fail(f"gave up: the gasket lies against the wall where no way out "
                         f"reaches it ({self.walled} re-plans in a row after a wall-blocked "
                         f"pick, no step done between); last: {why}",
                         code=FailureCode.REPLANS_EXHAUSTED)

    def _walled_in(self, plan: bb.InsertionPlan, last: bb.Failure | None) -> bool:
        """Count this re-plan if a wall-blocked pick called it and no step was finished
        since the last such re-plan; True once walled_after are counted in a row."""
        if last is None or last.code != FailureCode.WALL_BLOCKED:
            self.walled, self._walled_cursor = 0, None
            return False
        fresh = self._walled_cursor is None or plan.cursor > self._walled_cursor
        self.walled = 1 if fresh else self.walled + 1
        self._walled_cursor = plan.cursor
        limit = self.params.walled_after
        return limit is not None and self.walled >= limit
