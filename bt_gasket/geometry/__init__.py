"""The geometry floor: poses, cameras, polylines, channel definitions and the workspace.

Everything else builds on these and they import nothing above them (numpy, scipy only).
"""

from bt_gasket.geometry.camera import CameraModel, Frame
from bt_gasket.geometry.channels import (
    CHANNEL_KINDS,
    INCH,
    ChannelDef,
    ChannelKind,
    GasketSpec,
    channel_def,
    curved,
    straight,
    trapezoid,
)
from bt_gasket.geometry.frames import Pose, Pose2D, wrap_angle
from bt_gasket.geometry.paths import Polyline, covered, cumulative_length, resample

__all__ = [
    "CHANNEL_KINDS",
    "INCH",
    "CameraModel",
    "ChannelDef",
    "ChannelKind",
    "Frame",
    "GasketSpec",
    "Polyline",
    "Pose",
    "Pose2D",
    "channel_def",
    "covered",
    "cumulative_length",
    "curved",
    "resample",
    "straight",
    "trapezoid",
    "wrap_angle",
]
