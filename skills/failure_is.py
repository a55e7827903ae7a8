"""FailureIs: a condition on /last_failure's code, so a recovery can fit the fault."""

from __future__ import annotations

from typing import ClassVar

from py_trees.common import Status
from pydantic import BaseModel, ConfigDict, Field, field_validator

from bt_gasket import blackboard as bb
from bt_gasket.blackboard import FailureCode
from bt_gasket.skill import Skill


class FailureIs(Skill):
    """SUCCESS when the latest failure's code is one of codes (e.g. not_seated, grasp_missed)."""

    class Params(BaseModel):
        model_config = ConfigDict(extra="forbid")
        code: FailureCode | list[FailureCode] = Field(description="failure code(s) to match")

        @field_validator("code", mode="before")
        @classmethod
        def _known(cls, value: object) -> object:
            return bb.failure_codes_param(value)

    params: Params

    READS: ClassVar[dict[str, str]] = {bb.LAST_FAILURE: "the latest failure"}

    def update(self) -> Status:
        failure = self.read(bb.LAST_FAILURE)
        codes = self.params.code if isinstance(self.params.code, list) else [self.params.code]
        if failure is None:
            self.feedback_message = "no failure yet"
            return Status.FAILURE
        self.feedback_message = f"last failure: {failure.code or '?'} ({failure.skill})"
        return Status.SUCCESS if failure.code in codes else Status.FAILURE
