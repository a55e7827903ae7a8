"""Deprecated: the twin's calibration experiments moved to bt_gasket.bench.rope_calibration."""

from __future__ import annotations

import sys
import warnings

from bt_gasket.bench.rope_calibration import (  # noqa: F401
    ORDERS,
    SLIDES,
    VARIANTS,
    channel_tests,
    droop,
    markdown,
    sensitivity,
    strategies,
    strategy_trial,
)

warnings.warn("bt_gasket.backends.mujoco.calibration is deprecated; use "
              "bt_gasket.bench.rope_calibration", DeprecationWarning, stacklevel=2)

if __name__ == "__main__":
    from bt_gasket.bench import rope_calibration

    if len(sys.argv) > 1 and sys.argv[1] == "strategies":
        print(rope_calibration.strategies(int(sys.argv[2]) if len(sys.argv) > 2 else 4))
    else:
        print(rope_calibration.markdown(rope_calibration.sensitivity()))
