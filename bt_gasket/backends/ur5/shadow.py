"""Deprecated: the twin-shadowed dry run moved to bt_gasket.backends.shadow."""

from __future__ import annotations

import warnings

from bt_gasket.backends.shadow import ShadowHandle, TwinShadowBackend  # noqa: F401

warnings.warn("bt_gasket.backends.ur5.shadow is deprecated; import from "
              "bt_gasket.backends.shadow", DeprecationWarning, stacklevel=2)
