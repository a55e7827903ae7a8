"""Home: return above the workspace, clear of the overhead camera's view."""

from __future__ import annotations

from collections.abc import Iterator

from pydantic import BaseModel, ConfigDict, Field

from bt_gasket.backends import base
from bt_gasket.planning import speeds
from bt_gasket.skill import MotionSkill


class Home(MotionSkill):
    """Go to the home pose, so the overhead camera sees the whole scene."""

    class Params(BaseModel):
        model_config = ConfigDict(extra="forbid")
        speed: float = Field(speeds.HOME, gt=0, le=1.0, description="tool speed, m/s, on both "
                             "backends (the UR5's moveJ takes as long)")

    params: Params

    def motions(self) -> Iterator[base.Motion]:
        yield base.Home(speed=self.params.speed)
