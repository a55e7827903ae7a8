"""Deprecated: moved to bt_gasket.trials.records (this shim goes in the next release)."""

import sys
import warnings

import bt_gasket.trials.records as _new

warnings.warn("bt_gasket.trial_records moved to bt_gasket.trials.records; "
              "the old path goes in the next release", DeprecationWarning, stacklevel=2)
sys.modules[__name__] = _new
