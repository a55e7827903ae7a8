"""Deprecated: the anchored zipper moved to bt_gasket.planning.zipper (removed next release)."""

import warnings

from bt_gasket.planning.zipper import *  # noqa: F403

warnings.warn("bt_gasket.zipper is deprecated; import from bt_gasket.planning.zipper",
              DeprecationWarning, stacklevel=2)
