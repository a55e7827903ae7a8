"""Typed blackboard keys: what perception, planning and the action skills share.

Values are pydantic models so every write can be validated and logged as JSON (the tick log
records blackboard writes); point arrays stay numpy arrays in memory and serialise as lists.
"""

from __future__ import annotations

import difflib
from enum import StrEnum
from typing import Annotated, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, PlainSerializer, PlainValidator, PrivateAttr
from pydantic_core import PydanticCustomError

from bt_gasket.geometry.channels import ChannelKind

FRAME = "/frame"
CHANNEL = "/channel"
GASKET = "/gasket"
PLAN = "/plan"
LAST_FAILURE = "/last_failure"
SEATED = "/seated"  # the latest check_seated verdict (SeatCheck)
LAST_PLACE = "/last_place"  # PlaceResult of the latest pick-place: where the gasket was laid
LAST_PRESS = "/last_press"  # PressResult of the latest press


class FailureCode(StrEnum):
    """Why something failed, in a word: the code on /last_failure that `failure_is` matches.

    String-valued, so tree files and tick logs keep the plain strings; a code that is not
    listed here is a load error of the tree, not a condition that silently never matches.
    """

    UNSPECIFIED = ""  # a failure that names no code
    # the executive, the skill base and the tree's nodes
    EXCEPTION = "exception"  # a skill or a node raised
    BACKEND = "backend"  # backend.advance raised
    MOTION_FAILED = "motion_failed"  # a backend motion ended in FAILURE
    TIMEOUT = "timeout"  # a `timeout` node fired
    # the arm's joint-space check refused a target before any motion (backends/arm/checks.py)
    OUT_OF_REACH = "out_of_reach"
    JOINT_LIMIT = "joint_limit"
    SINGULARITY = "singularity"
    COLLISION = "collision"
    # perception (perceive; bt_gasket.perception.errors)
    PERCEPTION_FAILED = "perception_failed"
    BAD_IMAGE = "bad_image"
    CHANNEL_NOT_FOUND = "channel_not_found"
    CHANNEL_OUT_OF_VIEW = "channel_out_of_view"
    CHANNEL_AMBIGUOUS = "channel_ambiguous"  # a nearly symmetric channel fits both ways round
    GASKET_NOT_FOUND = "gasket_not_found"
    GASKET_OCCLUDED = "gasket_occluded"
    GASKET_CROSSING = "gasket_crossing"
    GASKET_LOOP = "gasket_loop"
    GASKET_ENDPOINTS = "gasket_endpoints"
    GASKET_OUT_OF_VIEW = "gasket_out_of_view"
    CAMERA_MISMATCH = "camera_mismatch"  # the camera model does not fit the image
    # missing inputs on the blackboard
    NO_CHANNEL = "no_channel"
    NO_PERCEPTION = "no_perception"  # no /channel or /gasket
    NO_PLAN = "no_plan"
    NO_PRESS = "no_press"
    PLAN_DONE = "plan_done"  # next_step with no step left
    # pick-place
    GRASP_MISSED = "grasp_missed"
    WALL_BLOCKED = "wall_blocked"  # no pick where the open jaws clear the channel wall
    NO_TARGET = "no_target"  # no pick or place pose could be computed
    # press and check_seated
    PRESS_FAILED = "press_failed"  # the press never reached its force
    NOT_SEATED = "not_seated"  # stopped high: the rope is still on the mouth
    OFF_CENTRE = "off_centre"  # stopped high and to one side: it rests on a lip
    NO_GASKET = "no_gasket"  # stopped low: nothing under the jaws
    MISALIGNED = "misaligned"  # vision: the gasket is not in the channel there
    # slide, the end check, re-planning
    SLIDE_SNAGGED = "slide_snagged"
    NOT_ASSEMBLED = "not_assembled"
    REPLANS_EXHAUSTED = "replans_exhausted"
    POLICY_STALLED = "policy_stalled"  # a learned policy made no progress (diffusion_policy)


def failure_code(value: object) -> FailureCode:
    """value as a FailureCode; ValueError naming the nearest code and the allowed ones."""
    if isinstance(value, FailureCode):
        return value
    if isinstance(value, str):
        try:
            return FailureCode(value)
        except ValueError:
            pass
    names = [c.value for c in FailureCode if c.value]
    close = difflib.get_close_matches(str(value).lower(), names, n=1, cutoff=0.6)
    hint = f" (did you mean {close[0]}?)" if close else ""
    raise ValueError(f"unknown failure code {value!r}{hint}; allowed: {', '.join(names)}")


def failure_codes_param(value: object) -> FailureCode | list[FailureCode]:
    """A skill's code param (a code or a list) as FailureCodes, for a `mode="before"` field
    validator: a typo is a load error naming the nearest code, not a branch that never runs."""
    try:
        if isinstance(value, list):
            return [failure_code(v) for v in value]
        return failure_code(value)
    except ValueError as exc:  # without pydantic's "Value error, " before the message
        raise PydanticCustomError("failure_code", "{why}", {"why": str(exc)}) from None


def _as_points(value: object) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.ndim != 2 or arr.shape[1] != 2:
        raise ValueError(f"expected an (N, 2) array of points, got shape {arr.shape}")
    return arr


Points = Annotated[
    np.ndarray,
    PlainValidator(_as_points),
    PlainSerializer(lambda a: np.round(a, 5).tolist(), return_type=list),
]


class _Model(BaseModel):
    model_config = ConfigDict(arbitrary_types_allowed=True, frozen=False)


class ChannelPose(_Model):
    x: float
    y: float
    yaw: float


class ChannelEstimate(_Model):
    """Where the channel is, in world metres, as perception sees it.

    `bt_gasket.planning.ChannelPath.of(estimate)` is its path for planning and the skills,
    built once per estimate (kept in `_path`; assigning a field drops it).
    """

    kind: ChannelKind
    pose: ChannelPose
    centreline: Points  # ordered; open: endpoint to endpoint; closed: from long-side corner 0
    length: float
    closed: bool
    rim_height: float  # from the channel definition of this kind, m
    endpoints: Points | None = None  # open channels, (2,2)
    corners: Points | None = None  # closed channels, (4,2), perimeter order from corner 0
    # closed channels: the index into centreline of each corner (corners[i] is
    # centreline[corner_index[i]]), so the sides need no projection; None: not known
    corner_index: list[int] | None = None
    segments: list[Points] = Field(default_factory=list)  # trapezoid sides in perimeter order
    segment_names: list[str] = Field(default_factory=list)
    score: float = 1.0  # template overlap (IoU) in [0, 1]
    _path: object = PrivateAttr(default=None)

    def __setattr__(self, name: str, value: object) -> None:
        super().__setattr__(name, value)
        if not name.startswith("_"):
            self._path = None


class GasketEstimate(_Model):
    """The gasket's ordered centreline in world metres."""

    centreline: Points
    endpoints: Points  # (2,2): centreline[0], centreline[-1]
    length: float


class PickPlace(_Model):
    op: Literal["pick_place"] = "pick_place"
    gasket_s: float = Field(ge=0.0, le=1.0)
    channel_s: float = Field(ge=0.0, le=1.0)
    segment: int | None = None  # trapezoid side; channel_s is then within that side
    shift: bool = False  # shift-place: slide along the surface instead of lifting
    seat: bool = True  # press and verify right after laying (False: a later slide seats it)


class Press(_Model):
    op: Literal["press"] = "press"
    channel_s: float = Field(ge=0.0, le=1.0)
    segment: int | None = None


class SlideStep(_Model):
    op: Literal["slide"] = "slide"
    from_s: float = Field(ge=0.0, le=1.0)
    to_s: float = Field(ge=0.0, le=1.0)
    segment: int | None = None


Step = Annotated[PickPlace | Press | SlideStep, Field(discriminator="op")]


class InsertionPlan(_Model):
    """The ordered steps of a strategy and the cursor of the next one to run."""

    strategy: str
    steps: list[Step]
    cursor: int = 0
    # Where the gasket end of fraction 0 lay when the plan was made (world xy), for plans
    # whose gasket fractions were chosen from perception (the zipper's anchor): until a
    # placement says otherwise, a gasket perceived the other way round is flipped by this.
    gasket_start: tuple[float, float] | None = None
    # Indices where the plan's sections start (the zipper: anchor, each arm, the reinforcing
    # slides), so a tree can give up on the rest of a section; empty: one section.
    sections: list[int] = Field(default_factory=list)

    def next_section(self) -> int:
        """Index of the first step of the section after the current one (len(steps): none)."""
        return next((i for i in sorted(self.sections) if i > self.cursor), len(self.steps))

    @property
    def done(self) -> bool:
        return self.cursor >= len(self.steps)

    @property
    def current(self) -> PickPlace | Press | SlideStep | None:
        return None if self.done else self.steps[self.cursor]


class Failure(_Model):
    """The latest failure, read by recovery subtrees and shown in the view."""

    skill: str
    reason: str
    time: float = 0.0
    code: FailureCode = FailureCode.UNSPECIFIED  # e.g. grasp_missed, not_seated


class SeatCheck(_Model):
    """check_seated's verdict at one channel point."""

    channel_s: float
    seated: bool
    by_depth: bool | None = None
    by_vision: bool | None = None
    detail: str = ""


class PlaceResult(_Model):
    """Where a pick-place laid the gasket: the plan point it served and the real channel u
    (a pick moved along the gasket to clear a wall moves the place point with it)."""

    segment: int | None = None
    channel_s: float
    channel_u: float


class PressResult(_Model):
    """What one press measured: where, and the tool height when the threshold was reached."""

    channel_u: float
    segment: int | None = None
    channel_s: float
    contact_z: float | None = None
    peak_force: float | None = None
    rim_height: float
    reached: bool
