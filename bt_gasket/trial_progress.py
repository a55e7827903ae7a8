"""Deprecated: moved to bt_gasket.trials.progress (this shim goes in the next release)."""

import sys
import warnings

import bt_gasket.trials.progress as _new

warnings.warn("bt_gasket.trial_progress moved to bt_gasket.trials.progress; "
              "the old path goes in the next release", DeprecationWarning, stacklevel=2)
sys.modules[__name__] = _new
