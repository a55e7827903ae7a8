"""Deprecated: the scene XML builder moved to bt_gasket.backends.mujoco.mjcf."""

from __future__ import annotations

import warnings

from bt_gasket.backends.mujoco.mjcf import (  # noqa: F401
    BACKDROP_RGBA,
    CHANNEL_RGBA,
    GRIPPER_RGBA,
    ROPE_RGBA,
    ROPE_START_Z,
    TABLE_RGBA,
    build_mjcf,
)

warnings.warn("bt_gasket.backends.mujoco.scene is deprecated; import from "
              "bt_gasket.backends.mujoco.mjcf", DeprecationWarning, stacklevel=2)
