"""Deprecated: moved to bt_gasket.trials.preload (this shim goes in the next release)."""

import sys
import warnings

import bt_gasket.trials.preload as _new

warnings.warn("bt_gasket.trial_preload moved to bt_gasket.trials.preload; "
              "the old path goes in the next release", DeprecationWarning, stacklevel=2)
sys.modules[__name__] = _new
