"""ReseatCorner: press again the part of a corner that came out, a flank before the corner.

The corner's recovery: whatever check_corner would find out now (a flank a corner pulled out,
or the corner off the mouth) is pressed where it belongs, the flanks first (a corner only
stays in between seated flanks), the corner with the jaws across its bisector. With nothing
out (a check that failed on an older look) the corner is pressed. One part per run; the tree
bounds the runs (a `recovery` node's number_of_retries).
"""

from __future__ import annotations

from typing import ClassVar

from py_trees.common import Status
from pydantic import Field

from bt_gasket import blackboard as bb
from bt_gasket.blackboard import FailureCode

from .check_corner import CornerParams, parts_out, the_corner
from .press import Press


class ReseatCornerParams(Press.Params, CornerParams):
    corner_clearance: float = Field(0.0, ge=0, description="m: the corner press lands on "
                                    "the corner (its jaws across the bisector)")


class ReseatCorner(Press):
    """Press the first part of the corner that is out of the channel (flanks, then corner)."""

    Params = ReseatCornerParams
    params: ReseatCornerParams
    READS: ClassVar[dict[str, str]] = {
        bb.PLAN: "the current step (when no corner is given)",
        bb.CHANNEL: "the perceived channel",
        bb.GASKET: "the gasket as last perceived",
        bb.LAST_PRESS: "the corner press (its depth)",
    }

    def initialise(self) -> None:
        # the params name the corner; each run presses one of its parts as an explicit point
        base = getattr(self, "_corner_params", None) or self.params
        self._corner_params = base
        corner = base.model_copy(update={"channel_s": None, "segment": base.segment})
        out, why = parts_out(self, corner)
        self.part = out[0] if out else the_corner(self, corner)[1][-1]
        self.why = why[0] if why else "the corner check failed"
        self.params = base.model_copy(update={"channel_s": self.part.channel_s,
                                              "segment": self.part.segment})
        super().initialise()
        self.feedback_message = f"re-press the {self.part.name}"

    def fail(self, reason: str, code: FailureCode = FailureCode.UNSPECIFIED) -> Status:
        part = getattr(self, "part", None)
        if part is not None:  # say which part of which corner, and why it was pressed
            reason = f"re-pressing the {part.name} ({self.why}): {reason}"
        return super().fail(reason, code=code)
