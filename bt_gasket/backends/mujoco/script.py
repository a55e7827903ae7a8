"""Deprecated: the scripted motion helpers moved to bt_gasket.bench.scripted."""

from __future__ import annotations

import warnings

from bt_gasket.bench.scripted import (  # noqa: F401
    APPROACH_CLEARANCE,
    GRASP_BELOW_AXIS,
    PERIOD,
    PLACE_ABOVE_RIM,
    Result,
    across,
    home,
    pick_place,
    press_at,
    run_motion,
    slide_along,
)

warnings.warn("bt_gasket.backends.mujoco.script is deprecated; import from "
              "bt_gasket.bench.scripted", DeprecationWarning, stacklevel=2)
