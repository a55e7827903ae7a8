"""Evaluation: how well a trial went, from ground truth (truth) or from the cameras (vision).

`bt_gasket.evaluation.truth` scores a backend's true state (the twin's); the camera-based
scores are in `bt_gasket.evaluation.vision`, imported on demand (it needs perception).
"""

from bt_gasket.evaluation.truth import BINS, Outcome, Truth, outcome, percent_bin, score

__all__ = ["BINS", "Outcome", "Truth", "outcome", "percent_bin", "score"]
