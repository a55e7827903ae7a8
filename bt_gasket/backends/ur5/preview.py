"""Deprecated: the stream preview moved to bt_gasket.backends.preview."""

from __future__ import annotations

import sys
import warnings

from bt_gasket.backends.preview import PreviewStep, main, preview  # noqa: F401

warnings.warn("bt_gasket.backends.ur5.preview is deprecated; use bt_gasket.backends.preview",
              DeprecationWarning, stacklevel=2)

if __name__ == "__main__":
    sys.exit(main())
