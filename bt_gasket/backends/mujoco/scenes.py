"""Deprecated: the randomised scene draw moved to bt_gasket.backends.mujoco.sampling."""

from __future__ import annotations

import warnings

from bt_gasket.backends.mujoco.sampling import (  # noqa: F401
    CHANNEL_CLEARANCE,
    EDGE_MARGIN,
    MAX_YAW,
    along_channel,
    channel_clearance,
    polygon_distance,
    resample_xy,
    sample_channel_pose,
    sample_gasket,
)

warnings.warn("bt_gasket.backends.mujoco.scenes is deprecated; import from "
              "bt_gasket.backends.mujoco.sampling", DeprecationWarning, stacklevel=2)
