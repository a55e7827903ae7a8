"""Deprecated: moved to bt_gasket.trials.pools (this shim goes in the next release)."""

import sys
import warnings

import bt_gasket.trials.pools as _new

warnings.warn("bt_gasket.executors moved to bt_gasket.trials.pools; "
              "the old path goes in the next release", DeprecationWarning, stacklevel=2)
sys.modules[__name__] = _new
