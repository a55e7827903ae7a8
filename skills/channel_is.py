"""ChannelIs: a condition on the perceived channel (its kind or its shape), to branch a tree."""

from __future__ import annotations

from typing import ClassVar

from py_trees.common import Status
from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from bt_gasket import blackboard as bb
from bt_gasket.blackboard import FailureCode
from bt_gasket.geometry.channels import ChannelDef, ChannelKind, channel_def
from bt_gasket.skill import Skill


class ChannelIs(Skill):
    """SUCCESS when /channel meets every condition given (kind, closed, corners, bends)."""

    class Params(BaseModel):
        model_config = ConfigDict(extra="forbid")
        kind: ChannelKind | list[ChannelKind] | None = Field(
            None, description="a registered channel name (straight, curved, trapezoid, a "
            "channel file's name) or several")
        closed: bool | None = Field(None, description="a closed (true) or open (false) channel")
        corners: int | None = Field(None, ge=0, description="exactly this many corners")
        min_corners: int | None = Field(None, ge=0, description="at least this many corners")
        tighter_than: float | None = Field(
            None, gt=0, description="its tightest bend has a radius under this, m (a sharp "
            "corner has radius 0)")

        @field_validator("kind")
        @classmethod
        def _registered(cls, value: object) -> object:
            from bt_gasket.geometry.channel_registry import names

            for name in value if isinstance(value, list) else [value]:
                if name is not None and name not in names():
                    raise ValueError(f"unknown channel {name!r}; registered: {list(names())} "
                                     "(a channel file's name is registered by --channel FILE "
                                     "or BT_GASKET_CHANNELS; `closed:`/`corners:` need none)")
            return value

        @model_validator(mode="after")
        def _some(self) -> ChannelIs.Params:
            if all(getattr(self, k) is None for k in type(self).model_fields):
                raise ValueError("give at least one of kind, closed, corners, min_corners, "
                                 "tighter_than")
            return self

    params: Params

    READS: ClassVar[dict[str, str]] = {bb.CHANNEL: "the perceived channel"}

    def update(self) -> Status:
        channel = self.read(bb.CHANNEL)
        if channel is None:
            return self.fail("no /channel: run perceive first", code=FailureCode.NO_CHANNEL)
        p = self.params
        definition: ChannelDef = channel_def(channel.kind)
        checks: list[tuple[bool, str]] = []
        if p.kind is not None:
            kinds = p.kind if isinstance(p.kind, list) else [p.kind]
            checks.append((channel.kind in kinds, f"is {channel.kind}"))
        if p.closed is not None:
            checks.append((channel.closed == p.closed,
                           "is closed" if channel.closed else "is open"))
        if p.corners is not None or p.min_corners is not None:
            n = definition.n_corners
            ok = (p.corners is None or n == p.corners) and (p.min_corners is None
                                                           or n >= p.min_corners)
            checks.append((ok, f"has {n} corners"))
        if p.tighter_than is not None:
            r = definition.tightest_bend
            checks.append((r < p.tighter_than, f"bends at radius {r * 1000:.0f} mm at the "
                           "tightest"))
        self.feedback_message = f"channel {channel.kind} " + ", ".join(w for _, w in checks)
        return Status.SUCCESS if all(ok for ok, _ in checks) else Status.FAILURE
