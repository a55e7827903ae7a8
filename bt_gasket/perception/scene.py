"""Channel and gasket from one frame, classifying the pixels once (what the skill and CLI run)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

from bt_gasket.blackboard import ChannelEstimate
from bt_gasket.errors import PerceptionError
from bt_gasket.geometry.camera import Frame
from bt_gasket.perception.channel import CentrelineSource, ChannelDetection, detect_channel
from bt_gasket.perception.colours import frame_colours
from bt_gasket.perception.errors import CameraMismatch
from bt_gasket.perception.gasket import MIN_VISIBLE, GasketDetection, detect_gasket
from bt_gasket.perception.landmarks import LandmarkResidual, landmark_residuals
from bt_gasket.perception.segmentation import (
    Method,
    SegmentationParams,
    check_image,
    segment,
    smooth,
)
from bt_gasket.perception.templates import Template

What = Literal["both", "channel", "gasket"]


@dataclass
class SceneResult:
    """What was found; `error` is the first failure (the channel's, else the gasket's)."""

    channel: ChannelDetection | None = None
    gasket: GasketDetection | None = None
    error: PerceptionError | None = None
    errors: tuple[str, ...] = ()
    landmarks: tuple[LandmarkResidual, ...] = ()  # the camera's fixed marks, when it has any


def perceive_scene(frame: Frame, what: What = "both", *, method: Method = "hsv",
                   centreline: CentrelineSource = "model",
                   params: SegmentationParams | None = None,
                   min_visible: float = MIN_VISIBLE,
                   channel: ChannelEstimate | None = None,
                   templates: Sequence[Template] | None = None) -> SceneResult:
    """Estimate what was asked; failures are returned (with reasons), never raised.

    The gasket is looked for even when the channel is not found (mapped to the table plane
    then), so one look reports everything that went wrong. `templates` limits the channels
    classified among (default: every registered one). With no `params`, the thresholds are
    the camera's (camera.yaml's `colours`), else measured on this frame (colours.py).
    """
    result = SceneResult()
    errors: list[PerceptionError] = []
    try:
        image = check_image(frame.image, frame.camera)
        params = params or frame_colours(frame, image)
        seg = segment(smooth(image, params), method, params)
    except PerceptionError as exc:
        return SceneResult(error=exc, errors=(str(exc),))
    result.landmarks = tuple(landmark_residuals(seg, frame.camera))
    moved = [r for r in result.landmarks if not r.ok]
    if moved:
        mismatch = CameraMismatch("the camera model does not fit this image: recalibrate ("
                                  + "; ".join(r.summary() for r in moved) + ")")
        result.error, result.errors = mismatch, (str(mismatch),)
        return result
    known = channel
    if what in ("both", "channel"):
        try:
            result.channel = detect_channel(frame, method=method, centreline=centreline,
                                            params=params, segmentation=seg,
                                            templates=templates)
            known = result.channel.estimate
        except PerceptionError as exc:
            errors.append(exc)
    if what in ("both", "gasket"):
        try:
            result.gasket = detect_gasket(frame, known, params=params, min_visible=min_visible,
                                          segmentation=seg)
        except PerceptionError as exc:
            errors.append(exc)
    result.error = errors[0] if errors else None
    result.errors = tuple(str(e) for e in errors)
    return result
