"""Deprecated: the randomised scene draw moved to bt_gasket.backends.mujoco.sampling."""

from __future__ import annotations

import warnings

import numpy as np

from bt_gasket.backends.mujoco.sampling import (  # noqa: F401
    CHANNEL_CLEARANCE,
    EDGE_MARGIN,
    MAX_YAW,
    along_channel,
    channel_clearance,
    polygon_distance,
    sample_channel_pose,
    sample_gasket,
)
from bt_gasket.geometry.paths import resample


def resample_xy(points: np.ndarray, n: int, length: float) -> np.ndarray:
    """Deprecated: bt_gasket.geometry.paths.resample(points, n, length=length)."""
    return resample(points, n, length=length)


warnings.warn("bt_gasket.backends.mujoco.scenes is deprecated; import from "
              "bt_gasket.backends.mujoco.sampling", DeprecationWarning, stacklevel=2)
