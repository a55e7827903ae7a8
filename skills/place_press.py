"""PlacePress: lay the gasket at s, release it with the tool still over it, press before lifting.

An elastic rope laid across a corner springs off the mouth within 20-50 ms of the jaws
opening, so a press that arrives from elsewhere comes too late; on the twin, holding the tool
over the corner as the jaws released it seated the corner where separate presses did not.
The pick and the low carry are the shift-place's (a corner's flanks are seated already, and a
high lift pulls them out); the press is skills/press.py's press-until-force, its settings
taken from the press skill's own parameter definitions, and it writes /last_press the same
way, so check_seated verifies it by depth and vision.
"""

from __future__ import annotations

from collections.abc import Generator
from typing import Any, ClassVar

from py_trees.common import Status
from pydantic import Field

from bt_gasket import blackboard as bb
from bt_gasket.backends.base import Motion, MoveTo, Pose, PressUntil, Release
from bt_gasket.blackboard import FailureCode

from . import pick_place, shift_place
from .press import Press, record_failed_press, record_reached_press

_PRESS = Press.Params.model_fields


def _as_press(name: str) -> Any:
    """The press skill's own field definition (default, bounds, description), reused."""
    return _PRESS[name]


class PlacePressParams(shift_place.ShiftPlaceParams):
    force_n: float = _as_press("force_n")
    press_speed: float = _as_press("speed")
    below_rim: float = _as_press("below_rim")
    open_before_lift: float | None = _as_press("open_before_lift")
    release_width: float = Field(0.02, gt=0, description="m: open the jaws only this far "
                                 "(a little wider than the rope), so the pads stay either "
                                 "side of it at the mouth")
    rise: float = Field(0.012, gt=0, description="m above the rim to close the jaws from: "
                        "just clear of a 13 mm rope resting in the mouth, so a rope that "
                        "springs up meets the pads at once")
    low_carry: bool = Field(True, description="carry low, as the shift-place (a corner's "
                            "flanks are seated); false: lift as the pick-place (a first point)")


class PlacePress(shift_place.ShiftPlace):
    """Lay the gasket at s, open the jaws there and press it in before the tool lifts."""

    Params = PlacePressParams
    params: PlacePressParams
    result: bb.PressResult | None = None  # what the press after the release measured
    WRITES: ClassVar[dict[str, str]] = {
        bb.LAST_PLACE: "where the gasket was laid (channel u)",
        bb.LAST_PRESS: "where the press after the release reached its force"}

    def motions(self) -> Generator[Motion, dict[str, Any], None]:
        p = self.params
        laid = super().motions()
        assert isinstance(laid, Generator)  # the pick-place's motions are a generator
        info: dict[str, Any] | None = None
        while True:
            try:
                motion = laid.send(info) if info is not None else next(laid)
            except StopIteration:
                return  # skipped: the gasket lay in the channel already
            if self._stage == "release" and isinstance(motion, MoveTo):
                laid.close()  # the pick-place's lift: this skill presses instead
                break
            if self._stage == "release" and isinstance(motion, Release):
                motion = Release(width=p.release_width)
            info = yield motion
        t = self.target
        assert t is not None  # compute_target ran before the first motion
        _, c, seg = self.wanted()
        rim = self.perceived(bb.CHANNEL).rim_height
        self._stage = "press"
        self.result = bb.PressResult(channel_u=t.channel_u, segment=seg, channel_s=c,
                                     rim_height=rim, reached=False)
        yield MoveTo(Pose(t.place.x, t.place.y, rim + p.rise, t.place.yaw), p.speed)
        yield Release(width=0.0)
        info = yield PressUntil(force_n=p.force_n, max_travel=p.rise + p.below_rim,
                                speed=p.press_speed)
        self.result = record_reached_press(self, self.result, info)
        if p.open_before_lift is not None:
            yield Release(width=p.open_before_lift)
        yield MoveTo(Pose(t.place.x, t.place.y, rim + p.approach, t.place.yaw), p.slow_speed)
        self._stage = "done"

    def initialise(self) -> None:
        self.result = None
        super().initialise()

    def carry_height(self, t: pick_place.Target) -> tuple[float, float]:
        if self.params.low_carry:
            return super().carry_height(t)
        return pick_place.PickPlace.carry_height(self, t)

    def fail(self, reason: str, code: FailureCode = FailureCode.UNSPECIFIED) -> Status:
        if (self._stage == "press" and self.result is not None
                and code == FailureCode.MOTION_FAILED):
            _, code = record_failed_press(self, self.result)
        return super().fail(reason, code=code)

    def on_done(self) -> Status:
        r = self.result
        if r is not None and r.contact_z is not None:
            self.feedback_message = (f"placed and pressed s={r.channel_s:.3f}: "
                                     f"{self.params.force_n:.0f} N at "
                                     f"{1000 * (r.contact_z - r.rim_height):+.1f} mm from rim")
        return Status.SUCCESS
