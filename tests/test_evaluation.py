"""Evaluation from ground truth through `score(truth)`, and the old import paths' shims."""

from __future__ import annotations

import importlib
import sys
from dataclasses import dataclass

import numpy as np
import pytest

from bt_gasket.evaluation import Outcome, Truth, score
from bt_gasket.evaluation.truth import outcome
from bt_gasket.geometry.channels import ChannelDef, Pose2D, channel_def
from bt_gasket.planning.grasp import PickBlocked

R = 0.00635
POSE = Pose2D(0.05, -0.02, 0.3)


@dataclass(frozen=True)
class _State:
    vertices: np.ndarray
    channel: ChannelDef
    pose: Pose2D
    rope_radius: float


def _state(z: float, shift: float = 0.0) -> _State:
    ch = channel_def("straight")
    xy = ch.point_at(np.linspace(0.0, 1.0, 60), POSE) + shift
    return _State(np.column_stack([xy, np.full(len(xy), z)]), ch, POSE, R)


def test_score_of_a_true_state_is_its_outcome_and_bins() -> None:
    ch = channel_def("straight")
    seated = _state(ch.floor_z + R)
    assert isinstance(seated, Truth)
    assert score(seated) == Outcome(1.0, 1.0, 1.0, "75-100", "75-100")
    on_rim = _state(ch.height + R)  # aligned but lying on the mouth, not in
    assert score(on_rim) == Outcome(1.0, 0.0, 0.0, "75-100", "0-25")
    beside = _state(R, shift=0.1)
    assert score(beside).alignment == 0.0
    assert score(seated) == outcome(seated.vertices, ch, POSE, R)


@pytest.mark.parametrize(("old", "new"), [
    ("bt_gasket.metrics", "bt_gasket.evaluation.truth"),
    ("bt_gasket.vision_metrics", "bt_gasket.evaluation.vision"),
    ("bt_gasket.zipper", "bt_gasket.planning.zipper"),
])
def test_moved_modules_still_import_with_a_deprecation_warning(old: str, new: str) -> None:
    sys.modules.pop(old, None)
    with pytest.warns(DeprecationWarning, match=new.replace(".", r"\.")):
        shim = importlib.import_module(old)
    moved = importlib.import_module(new)
    for name in moved.__all__:
        assert getattr(shim, name) is getattr(moved, name)


def test_old_resample_polyline_and_pick_blocked_paths_still_work() -> None:
    sys.modules.pop("bt_gasket.metrics", None)
    with pytest.warns(DeprecationWarning):
        metrics = importlib.import_module("bt_gasket.metrics")
    ell = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]])
    assert metrics.resample_polyline(ell, 3) == pytest.approx(ell)
    from bt_gasket.skills import pick_place

    with pytest.warns(DeprecationWarning, match="planning.grasp"):
        assert pick_place.PickBlocked is PickBlocked
