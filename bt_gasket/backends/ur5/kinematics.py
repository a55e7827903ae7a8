"""Deprecated: the arm's kinematics moved to bt_gasket.backends.arm.kinematics."""

from __future__ import annotations

import warnings

from bt_gasket.backends.arm.kinematics import *  # noqa: F403

warnings.warn("bt_gasket.backends.ur5.kinematics is deprecated; import from "
              "bt_gasket.backends.arm.kinematics", DeprecationWarning, stacklevel=2)
