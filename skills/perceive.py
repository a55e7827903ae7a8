"""Perceive: look with the overhead camera and estimate the channel and the gasket.

The only way a skill learns the scene (as in the paper, perception runs after every step).
It writes /frame always, /channel and /gasket when they are found, and fails with the
reason and a code (channel_not_found, gasket_occluded, gasket_crossing, ...) when they are
not, leaving the previous estimates in place. Looking for the gasket alone (what: gasket)
uses the /channel already on the blackboard, to know where the rope lies on the rim.
"""

from __future__ import annotations

from typing import ClassVar, Literal

from py_trees.common import Status
from pydantic import BaseModel, ConfigDict, Field

from bt_gasket import blackboard as bb
from bt_gasket.blackboard import FailureCode
from bt_gasket.perception.segmentation import SegmentationParams
from bt_gasket.skill import Skill


class Perceive(Skill):
    """Capture an overhead frame; write /frame, /channel and /gasket, or fail with why not."""

    class Params(BaseModel):
        model_config = ConfigDict(extra="forbid")
        camera: str = Field("overhead", description="the backend camera to capture")
        what: Literal["both", "channel", "gasket"] = Field(
            "both", description="what to estimate")
        method: Literal["hsv", "edges"] = Field(
            "hsv", description="channel segmentation: HSV colour (default) or the paper's "
            "Canny edge path")
        centreline: Literal["model", "skeleton"] = Field(
            "model", description="channel centreline: the definition at the fitted pose, or "
            "the paper's skeleton of the aligned template")
        segmentation: SegmentationParams | None = Field(
            None, description="HSV thresholds; default: the camera's (camera.yaml colours, "
            "from calibrate-colours), else measured on each frame")
        min_visible: float = Field(0.85, gt=0.0, le=1.0, description="share of the gasket's "
                                   "length that must be seen; below 0.85 a gasket running out "
                                   "of the image is accepted too (its end there is the edge)")

    params: Params

    READS: ClassVar[dict[str, str]] = {bb.CHANNEL: "the channel, when only the gasket is sought"}
    WRITES: ClassVar[dict[str, str]] = {
        bb.FRAME: "the captured frame",
        bb.CHANNEL: "the channel estimate (ChannelEstimate)",
        bb.GASKET: "the gasket estimate (GasketEstimate)",
    }

    def update(self) -> Status:
        from bt_gasket.perception import perceive_scene
        from bt_gasket.perception.errors import failure_code

        backend = self.require_backend()
        frame = backend.capture(self.params.camera)
        self.write(bb.FRAME, frame)
        p = self.params
        known = self.read(bb.CHANNEL) if p.what == "gasket" else None
        result = perceive_scene(frame, what=p.what, method=p.method, centreline=p.centreline,
                                params=p.segmentation, min_visible=p.min_visible,
                                channel=known)
        if result.channel is not None:
            self.write(bb.CHANNEL, result.channel.estimate)
        if result.gasket is not None:
            self.write(bb.GASKET, result.gasket.estimate)
        if result.error is not None:
            return self.fail(str(result.error), code=FailureCode(failure_code(result.error)))
        parts = []
        if result.channel is not None:
            est = result.channel.estimate
            parts.append(f"{est.kind} channel (overlap {est.score:.2f})")
        if result.gasket is not None:
            partial = " (runs out of view)" if result.gasket.partial else ""
            parts.append(f"gasket {result.gasket.estimate.length * 1000:.0f} mm{partial}")
        self.feedback_message = ", ".join(parts)
        return Status.SUCCESS


