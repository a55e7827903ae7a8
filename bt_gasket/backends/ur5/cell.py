"""Deprecated: the arm's cell moved to bt_gasket.backends.arm.cell (the twin's arm shares it)."""

from __future__ import annotations

import warnings

from bt_gasket.backends.arm.cell import *  # noqa: F403

warnings.warn("bt_gasket.backends.ur5.cell is deprecated; import from "
              "bt_gasket.backends.arm.cell", DeprecationWarning, stacklevel=2)
