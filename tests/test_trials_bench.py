"""`bt-gasket bench trials --json`: the figures' shape, on a tiny tree so the test stays short."""

from __future__ import annotations

import json
import os
from pathlib import Path

from bt_gasket.cli import main


def test_bench_trials_reports_seconds_per_trial_per_channel_and_trials_per_hour(
        tmp_path: Path, capsys, monkeypatch) -> None:
    tree = tmp_path / "quick.yaml"
    tree.write_text("version: 1\nroot:\n  py_trees.behaviours:Success: {name: done}\n")
    monkeypatch.setenv("BT_GASKET_BENCH_TREE", str(tree))
    assert main(["bench", "trials", "--json", "-n", "1", "--jobs", "2"]) == 0
    figures = json.loads(capsys.readouterr().out)
    assert figures["tree"] == "quick.yaml"
    assert figures["jobs"] == min(2, len(os.sched_getaffinity(0)))  # capped at the CPUs
    assert sorted(figures["channels"]) == ["curved", "straight", "trapezoid"]
    for channel in figures["channels"].values():
        assert channel["trials"] == 1 and channel["successes"] == 1
        assert channel["wall_s_per_trial"] > 0
    assert figures["trials_per_hour"] > 0
    assert figures["crashed"] == 0 and figures["lost"] == 0
    projected = 90 / figures["trials_per_hour"] * 60
    assert abs(figures["table_90_trials_min"] - projected) <= 0.05 * projected + 0.1
