"""Deprecated: the vision scores moved to bt_gasket.evaluation.vision (removed next release)."""

import warnings

from bt_gasket.evaluation.vision import *  # noqa: F403

warnings.warn("bt_gasket.vision_metrics is deprecated; import from bt_gasket.evaluation.vision",
              DeprecationWarning, stacklevel=2)
