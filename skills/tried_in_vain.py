"""TriedInVain and NoteInVain: a run's memory of which ways out failed, and where.

A way out of a wall-blocked pick that failed at one place tends to fail there again: on the
curved channel a rope along the arc barely rolls (about 1.5 mm a roll on the twin), so two
rolls and the pick after them cost about 28 s of robot time and leave the pick as blocked as
before, chain after chain. `note_in_vain` ends such a way out: when the pick after it still
failed with the code given, it writes the current point's channel arc length under the way
out's name on /tried_in_vain. `tried_in_vain` is the condition that reads it: SUCCESS when
that way out already failed within `within` metres of the current point in this run, so the
tree tries another way out first there (wall_escape: the re-lay before the rolls; the rolls
still follow if it fails, as they are then the only move that changes the rope) and keeps the
usual order anywhere else. The blackboard is cleared at the start of every run, so the memory
is the run's own.
"""

from __future__ import annotations

from typing import ClassVar

from py_trees.common import Status
from pydantic import BaseModel, ConfigDict, Field, field_validator

from bt_gasket import blackboard as bb
from bt_gasket.blackboard import FailureCode
from bt_gasket.planning.channel_path import ChannelPath
from bt_gasket.skill import Skill

TRIED_IN_VAIN = "/tried_in_vain"  # InVain: where each way out failed in this run


class InVain(BaseModel):
    """Channel arc lengths (m, from the channel's start) where each way out failed."""

    model_config = ConfigDict(extra="forbid")
    places: dict[str, list[float]] = Field(default_factory=dict)


def point_arc_length(plan: bb.InsertionPlan | None,
                     channel: bb.ChannelEstimate | None) -> tuple[float, float] | None:
    """(arc length of the plan's current point, the channel's length), m; None when there is
    no plan, no channel or the current step is not at one point (a slide)."""
    step = plan.current if plan is not None else None
    if channel is None or not isinstance(step, bb.PickPlace | bb.Press):
        return None
    path = ChannelPath.of(channel)
    return path.u(step.channel_s, step.segment) * path.length, path.length


class _What(BaseModel):
    model_config = ConfigDict(extra="forbid")
    what: str = Field(min_length=1, description="the way out's name in the memory (e.g. roll)")


class TriedInVain(Skill):
    """SUCCESS when the way out `what` already failed within `within` m (channel arc length)
    of the current point in this run (another way out goes first there); FAILURE otherwise."""

    class Params(_What):
        within: float = Field(0.04, gt=0, le=0.5, description="m of channel arc length either "
                              "side of a place where it failed that count as the same place")

    params: Params
    READS: ClassVar[dict[str, str]] = {
        TRIED_IN_VAIN: "where each way out failed in this run",
        bb.PLAN: "the current step's point",
        bb.CHANNEL: "the perceived channel (its length)",
    }

    def update(self) -> Status:
        here = point_arc_length(self.read(bb.PLAN), self.read(bb.CHANNEL))
        if here is None:
            self.feedback_message = "no current point"
            return Status.FAILURE
        s, length = here
        memory: InVain = self.read(TRIED_IN_VAIN) or InVain()
        closed = bool(getattr(self.read(bb.CHANNEL), "closed", False))
        gaps = [abs(s - f) for f in memory.places.get(self.params.what, [])]
        if closed:  # the perimeter wraps: its start and end are one place
            gaps = [min(g % length, length - g % length) for g in gaps]
        if gaps and min(gaps) <= self.params.within:
            self.feedback_message = (f"{self.params.what} failed {1000 * min(gaps):.0f} mm "
                                     f"from here (s {1000 * s:.0f} mm)")
            return Status.SUCCESS
        self.feedback_message = f"{self.params.what} not yet failed near s {1000 * s:.0f} mm"
        return Status.FAILURE


class NoteInVain(Skill):
    """Note on /tried_in_vain that the way out `what` failed at the current point, when the
    latest failure has one of the codes given; FAILURE always, so the way out still fails."""

    class Params(_What):
        code: list[FailureCode] = Field(default_factory=lambda: [FailureCode.WALL_BLOCKED],
                                        description="failure codes that count as in vain")

        @field_validator("code", mode="before")
        @classmethod
        def _known(cls, value: object) -> object:
            return bb.failure_codes_param(value if isinstance(value, list) else [value])

    params: Params
    READS: ClassVar[dict[str, str]] = {
        TRIED_IN_VAIN: "where each way out failed in this run",
        bb.PLAN: "the current step's point",
        bb.CHANNEL: "the perceived channel (its length)",
        bb.LAST_FAILURE: "how the way out's last pick failed",
    }
    WRITES: ClassVar[dict[str, str]] = {TRIED_IN_VAIN: "the place added"}

    def update(self) -> Status:
        failure = self.read(bb.LAST_FAILURE)
        here = point_arc_length(self.read(bb.PLAN), self.read(bb.CHANNEL))
        if failure is None or failure.code not in self.params.code or here is None:
            self.feedback_message = "nothing to note"
            return Status.FAILURE  # /last_failure stays the way out's own
        memory: InVain = self.read(TRIED_IN_VAIN) or InVain()
        places = {**memory.places}
        places[self.params.what] = [*places.get(self.params.what, []), round(here[0], 4)]
        self.write(TRIED_IN_VAIN, InVain(places=places))
        self.feedback_message = (f"{self.params.what} in vain at s {1000 * here[0]:.0f} mm "
                                 f"({failure.code})")
        return Status.FAILURE
