"""The ways perception can fail, each a PerceptionError with a short machine-readable code.

Recovery subtrees read the code from /last_failure (for example re-home the arm when the
gasket is occluded by the gripper), and people read the message.
"""

from __future__ import annotations

from bt_gasket.errors import PerceptionError


class PerceptionFailure(PerceptionError):
    """A PerceptionError that names its kind; the base of the ones below."""

    code = "perception_failed"


class BadImage(PerceptionFailure):
    code = "bad_image"


class ChannelNotFound(PerceptionFailure):
    code = "channel_not_found"


class ChannelOutOfView(PerceptionFailure):
    code = "channel_out_of_view"


class ChannelAmbiguous(PerceptionFailure):
    """A nearly symmetric channel fits its image both ways round and the image cannot tell."""

    code = "channel_ambiguous"


class CameraMismatch(PerceptionFailure):
    """The channel seen through the camera model is not its definition's size or shape."""

    code = "camera_mismatch"


class GasketNotFound(PerceptionFailure):
    code = "gasket_not_found"


class GasketOccluded(PerceptionFailure):
    code = "gasket_occluded"


class GasketCrossing(PerceptionFailure):
    code = "gasket_crossing"


class GasketLoop(PerceptionFailure):
    """The gasket lies closed along a closed channel: its ends meet, so they cannot be found."""

    code = "gasket_loop"


class GasketEndpoints(PerceptionFailure):
    code = "gasket_endpoints"


class GasketOutOfView(PerceptionFailure):
    code = "gasket_out_of_view"


def failure_code(exc: BaseException) -> str:
    """The code of a perception failure, or a generic one for any other PerceptionError."""
    return getattr(exc, "code", "perception_failed")
