"""`bt-gasket table`: Table 1 from records, beside the paper's, as text, JSON and a plot."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from bt_gasket.cli import main
from bt_gasket.trials.records import ResultsFile, TrialRecord


def write(out: Path, tree: str, channel: str, values: list[tuple[float, float]],
          time_s: float = 200.0) -> None:
    results = ResultsFile(out)
    for seed, (align, ins) in enumerate(values):
        results.append(TrialRecord(
            key=f"{tree}/{channel}/{seed}", fingerprint="f", tree=tree, tree_path=f"{tree}.yaml",
            channel=channel, seed=seed, time_limit=600.0, period=0.02,
            status="SUCCESS" if ins >= 0.75 else "FAILURE", alignment=align, insertion=ins,
            backend_time=time_s, wall_time=40.0,
            vision={"alignment": min(1.0, align + 0.05), "insertion": ins},
        ))


def table_json(capsys, *argv: str) -> dict:
    assert main(["table", *argv, "--format", "json"]) == 0
    return json.loads(capsys.readouterr().out)


def test_counts_per_bin_use_the_papers_quartiles_and_sit_beside_its_rows(
        tmp_path: Path, capsys) -> None:
    write(tmp_path, "binary_plus", "curved",
          [(1.0, 0.9), (0.75, 0.75), (0.74, 0.5), (0.3, 0.25), (0.1, 0.0)], time_s=180.0)
    write(tmp_path, "binary_plus_open_loop", "curved", [(0.2, 0.1)])
    data = table_json(capsys, str(tmp_path))
    rows = {r["tree"]: r for r in data["rows"]}
    plus = rows["binary_plus"]
    assert plus["alignment"] == [1, 1, 1, 2]  # .75 is in 75-100, .74 in 50-75, .25 in 25-50
    assert plus["insertion"] == [1, 1, 1, 2]
    assert plus["successes"] == 2 and plus["n"] == 5
    assert plus["mean_time"] == pytest.approx(180.0)
    assert plus["paper"]["alignment"] == [0, 0, 1, 9]  # Table 1, trials 61-70
    assert plus["paper"]["insertion"] == [0, 0, 1, 9]
    assert rows["binary_plus_open_loop"]["method"] == "Binary+"
    assert rows["binary_plus_open_loop"]["variant"] == "open loop"
    agreement = data["vision_agreement"]
    assert agreement["n"] == 6
    assert agreement["insertion_mad"] == pytest.approx(0.0)
    assert 0.0 < agreement["alignment_mad"] <= 0.05


def test_markdown_puts_the_paper_row_after_the_twin_rows_of_its_method(
        tmp_path: Path, capsys) -> None:
    write(tmp_path, "unidirectional", "trapezoid", [(0.1, 0.0)] * 3, time_s=410.0)
    write(tmp_path, "binary", "straight", [(1.0, 1.0)] * 2)
    assert main(["table", str(tmp_path), "--format", "markdown"]) == 0
    lines = [ln for ln in capsys.readouterr().out.splitlines() if ln.startswith("| ")]
    assert lines[0].startswith("| Channel | Method | n | A 0-25 |")
    body = [[c.strip(" *") for c in ln.strip("|").split("|")] for ln in lines[1:]]
    assert body[0][:3] == ["straight", "binary", "2"]
    assert body[0][3:11] == ["0", "0", "0", "2", "0", "0", "0", "2"]
    assert body[1][:3] == ["straight", "Binary Search (paper)", "10"]
    assert body[1][3:11] == ["0", "0", "0", "10", "0", "0", "0", "10"]
    assert body[2][:3] == ["trapezoid", "unidirectional", "3"]
    assert body[2][13] == "6:50"
    assert body[3][1] == "Unidirectional (paper)" and body[3][13] == "~7:00"


def test_plot_and_rich_output(tmp_path: Path, capsys) -> None:
    write(tmp_path / "r", "binary", "curved", [(0.9, 0.6), (0.8, 0.2)])
    png = tmp_path / "table.png"
    assert main(["table", str(tmp_path / "r"), "--format", "rich", "--plot", str(png)]) == 0
    out = capsys.readouterr().out
    assert "Binary Search (paper)" in out and "Table 1" in out
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 10_000


def test_table_of_nothing_is_a_one_line_error(tmp_path: Path, capsys) -> None:
    assert main(["table", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "no trials.jsonl" in err and len(err.strip().splitlines()) == 1
    assert main(["table", str(tmp_path / "nope")]) == 2
    assert "no such results folder" in capsys.readouterr().err


def test_reasons_group_like_failures_with_their_numbers_blanked(tmp_path: Path,
                                                               capsys) -> None:
    results = ResultsFile(tmp_path)
    reasons = ["replan: gave up after 6 re-plans; last: check_seated: not seated at s=0.500: "
               "contact +11.8 mm", "replan: gave up after 5 re-plans; last: check_seated: not "
               "seated at s=0.125: contact +3.0 mm", "perceive: no channel matched: best 0.4"]
    for seed, reason in enumerate(reasons):
        results.append(TrialRecord(
            key=f"binary/curved/{seed}", fingerprint="f", tree="binary", tree_path="b.yaml",
            channel="curved", seed=seed, time_limit=600.0, period=0.02, status="FAILURE",
            reason=reason, alignment=0.5, insertion=0.1))
    assert main(["table", str(tmp_path), "--format", "markdown", "--reasons"]) == 0
    out = capsys.readouterr().out
    assert ("- curved / binary: 2x gave up re-planning, last check_seated: not seated at s=#: "
            "contact # mm; "
            "1x perceive: no channel matched") in out
