"""ChannelIs: a condition on the perceived channel's kind, to branch a tree by channel."""

from __future__ import annotations

from typing import ClassVar

from py_trees.common import Status
from pydantic import BaseModel, ConfigDict, Field

from bt_gasket import blackboard as bb
from bt_gasket.blackboard import FailureCode
from bt_gasket.geometry.channels import ChannelKind
from bt_gasket.skill import Skill


class ChannelIs(Skill):
    """SUCCESS when /channel is of the given kind (or one of several), else FAILURE."""

    class Params(BaseModel):
        model_config = ConfigDict(extra="forbid")
        kind: ChannelKind | list[ChannelKind] = Field(description="straight, curved, trapezoid")

    params: Params

    READS: ClassVar[dict[str, str]] = {bb.CHANNEL: "the perceived channel"}

    def update(self) -> Status:
        channel = self.read(bb.CHANNEL)
        if channel is None:
            return self.fail("no /channel: run perceive first", code=FailureCode.NO_CHANNEL)
        kinds = self.params.kind if isinstance(self.params.kind, list) else [self.params.kind]
        self.feedback_message = f"channel is {channel.kind}"
        return Status.SUCCESS if channel.kind in kinds else Status.FAILURE
