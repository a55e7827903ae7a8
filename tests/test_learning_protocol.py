"""The paper's protocol for the learned policy: `bt-gasket trials --pose fixed` builds every
trial's twin at the one fixed 0-degree channel pose the demonstrations were recorded at."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from bt_gasket.cli import main
from bt_gasket.learning.demos import fixed_pose

pytestmark = pytest.mark.twin


def poses(out: Path) -> list[tuple[float, float, float]]:
    rows = [json.loads(line) for line in (out / "trials.jsonl").open()]
    return [(r["channel_pose"]["x"], r["channel_pose"]["y"], r["channel_pose"]["yaw"])
            for r in sorted(rows, key=lambda r: r["seed"])]


def test_trials_at_the_fixed_pose_and_at_drawn_ones(tmp_path: Path) -> None:
    common = ["trials", "trees/common.yaml", "--channel", "straight", "-n", "2", "--jobs", "1",
              "--time-limit", "0.1", "--no-images", "--quiet"]
    assert main([*common, "--pose", "fixed", "--out", str(tmp_path / "fixed")]) == 0
    assert main([*common, "--out", str(tmp_path / "random")]) == 0
    fixed = pytest.approx(fixed_pose(), abs=1e-9)
    at_fixed = poses(tmp_path / "fixed")
    assert len(at_fixed) == 2 and all(pose == fixed for pose in at_fixed)
    drawn = poses(tmp_path / "random")
    assert len(drawn) == 2 and drawn[0] != drawn[1]
    assert not any(pose == fixed for pose in drawn)
