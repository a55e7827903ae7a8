"""Deprecated: the outcome measures moved to bt_gasket.evaluation.truth (removed next release)."""

import warnings

import numpy as np

from bt_gasket.evaluation.truth import *  # noqa: F403
from bt_gasket.evaluation.truth import SAMPLES
from bt_gasket.geometry.paths import resample

warnings.warn("bt_gasket.metrics is deprecated; import from bt_gasket.evaluation.truth",
              DeprecationWarning, stacklevel=2)


def resample_polyline(points: np.ndarray, n: int = SAMPLES, closed: bool = False) -> np.ndarray:
    """Deprecated: bt_gasket.geometry.paths.resample(points, n, closed=closed)."""
    return resample(points, n, closed=closed)
