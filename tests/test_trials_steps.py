"""`bt-gasket steps`: a batch's truth traces read back as the paper tells its failures."""

from __future__ import annotations

import json
from pathlib import Path

from bt_gasket.cli import main


def _entry(t: float, skill: str, insertion: float) -> dict[str, object]:
    return {"t": t, "tick": int(t * 50), "skill": skill, "name": skill, "status": "SUCCESS",
            "alignment": 1.0, "insertion": insertion, "eighths": [insertion] * 8,
            "moved_mm": 5.0}


def _write(out: Path, seed: int, steps: list[dict[str, object]]) -> None:
    out.mkdir(exist_ok=True)
    record = {"key": f"uni/straight/{seed}", "fingerprint": "f", "tree": "uni",
              "tree_path": "trees/uni.yaml", "channel": "straight", "seed": seed,
              "time_limit": 600.0, "period": 0.02, "status": "FAILURE",
              "insertion": steps[-1]["insertion"], "truth_steps": steps}
    with (out / "trials.jsonl").open("a") as f:
        f.write(json.dumps(record) + "\n")


def test_each_trial_gets_its_peak_and_the_step_that_lost_most(tmp_path: Path, capsys) -> None:
    out = tmp_path / "r"
    # a slide that dragged a seated gasket out, the paper's unidirectional failure
    _write(out, 1, [_entry(0, "start", 0.0), _entry(10, "press", 0.4), _entry(20, "press", 0.7),
                    _entry(30, "slide", 0.1), _entry(40, "slide", 0.15)])
    _write(out, 2, [_entry(0, "start", 0.0), _entry(10, "press", 0.5), _entry(20, "slide", 1.0)])
    assert main(["steps", str(out)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0] == ("uni/straight/1: peak 0.70 after press at 20 s, last 0.15; "
                        "worst step slide at 30 s (0.70 -> 0.10)")
    assert lines[1] == "uni/straight/2: peak 1.00 after slide at 20 s, last 1.00"


def test_one_trials_whole_trace_and_bad_keys(tmp_path: Path, capsys) -> None:
    out = tmp_path / "r"
    _write(out, 1, [_entry(0, "start", 0.0), _entry(12.5, "press", 0.25)])
    assert main(["steps", str(out), "--key", "uni/straight/1"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert len(lines) == 2 and lines[1].split()[:3] == ["12.5", "s", "press"]
    assert "I 0.25" in lines[1] and lines[1].endswith("[" + " ".join(["0.25"] * 8) + "]")
    assert main(["steps", str(out), "--key", "uni/straight/9"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no trial 'uni/straight/9'" in err[0]
    empty = tmp_path / "empty"
    empty.mkdir()
    (empty / "trials.jsonl").write_text("")
    assert main(["steps", str(empty)]) == 2


def test_a_closed_channels_sides_are_scored_each_in_perimeter_order() -> None:
    import numpy as np

    from bt_gasket.geometry.channels import Pose2D, trapezoid
    from bt_gasket.geometry.paths import resample
    from bt_gasket.trials.truth_steps import side_coverage

    channel, pose = trapezoid(), Pose2D(0.5, 0.1, 0.3)
    v = channel.vertices
    long_side = pose.apply(resample(np.vstack([v[0], v[1]]), 200))
    sides = side_coverage(long_side, channel, pose)
    assert list(sides) == ["long", "medium", "short", "medium 2"]
    assert sides["long"] == 1.0 and sides["short"] == 0.0
    assert sides["medium"] < 0.2 and sides["medium 2"] < 0.2  # only a groove width past a corner
    whole = pose.apply(resample(channel.polyline(), 400))
    assert set(side_coverage(whole, channel, pose).values()) == {1.0}
    assert side_coverage(whole, channel, Pose2D(0.9, 0.1, 0.3))["long"] < 0.2  # elsewhere
