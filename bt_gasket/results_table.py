"""Deprecated: moved to bt_gasket.trials.table (this shim goes in the next release)."""

import sys
import warnings

import bt_gasket.trials.table as _new

warnings.warn("bt_gasket.results_table moved to bt_gasket.trials.table; "
              "the old path goes in the next release", DeprecationWarning, stacklevel=2)
sys.modules[__name__] = _new
