"""`bt-gasket table` on bad records and into pipes (issue 19, items 11 and 15): a NaN or an
impossible share is one skipped, counted record, never the whole table; piped output keeps
every cell."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

from bt_gasket.cli import main
from bt_gasket.trials.records import ResultsFile, TrialRecord

ROOT = Path(__file__).resolve().parents[1]


def record(tree: str, channel: str, seed: int, align: float, ins: float) -> dict:
    """A valid record's fields, then the given shares set as they are (maybe impossible)."""
    data = TrialRecord(
        key=f"{tree}/{channel}/{seed}", fingerprint="f", tree=tree, tree_path=f"{tree}.yaml",
        channel=channel, seed=seed, time_limit=600.0, period=0.02, status="FAILURE",
        alignment=0.5, insertion=0.5, backend_time=200.0, wall_time=30.0,
        vision={"alignment": 0.5, "insertion": 0.5},
    ).model_dump(mode="json")
    data.update(alignment=align, insertion=ins)
    data["vision"].update(alignment=align, insertion=ins)
    return data


def write_lines(folder: Path, lines: list[str]) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "trials.jsonl").write_text("".join(line + "\n" for line in lines))


def test_a_nan_record_is_skipped_and_counted_not_fatal(tmp_path: Path, capsys) -> None:
    good = record("binary", "curved", 0, 0.9, 0.8)
    nan = record("binary", "curved", 1, 0.5, 0.5)
    nan["alignment"] = nan["vision"]["alignment"] = float("nan")
    write_lines(tmp_path, [json.dumps(good), json.dumps(nan)])  # json writes NaN as NaN
    assert main(["table", str(tmp_path), "--format", "json"]) == 0
    captured = capsys.readouterr()
    (row,) = json.loads(captured.out)["rows"]
    assert row["n"] == 1 and row["alignment"] == [0, 0, 0, 1]
    assert "skipped 1 bad record(s) (first at line 2: alignment:" in captured.err


def test_shares_outside_0_1_are_bad_records(tmp_path: Path, capsys) -> None:
    lines = [json.dumps(record("binary", "straight", 0, 0.2, 0.1))]
    for seed, (align, ins) in enumerate([(-5.0, 0.1), (0.5, 1.5), (0.5, float("inf"))], 1):
        lines.append(json.dumps(record("binary", "straight", seed, align, ins)))
    write_lines(tmp_path, lines)
    assert main(["table", str(tmp_path), "--format", "json"]) == 0
    captured = capsys.readouterr()
    (row,) = json.loads(captured.out)["rows"]
    assert row["n"] == 1 and row["alignment"] == [1, 0, 0, 0]
    assert "skipped 3 bad record(s)" in captured.err
    assert len(ResultsFile(tmp_path).load(warn=False)) == 1


def test_a_plot_into_a_missing_folder_is_refused_and_creates_nothing(tmp_path: Path,
                                                                     capsys) -> None:
    write_lines(tmp_path / "r", [json.dumps(record("binary", "curved", 0, 0.9, 0.8))])
    target = tmp_path / "nonexistent" / "x.png"
    assert main(["table", str(tmp_path / "r"), "--plot", str(target)]) == 2
    err = capsys.readouterr().err
    assert f"--plot {target}: no folder {target.parent}" in err
    assert len(err.strip().splitlines()) == 1
    assert not target.parent.exists()


def many_rows(folder: Path) -> None:
    lines = []
    for t, tree in enumerate(("binary_plus_recovery_long_variant_name", "unidirectional",
                              "binary_search", "binary_plus_open_loop")):
        for c, channel in enumerate(("straight", "curved", "trapezoid")):
            for seed in range(3):
                share = ((t + c + seed) % 4) / 4 + 0.1
                lines.append(json.dumps(record(tree, channel, seed, share, share)))
    write_lines(folder, lines)


def test_piped_table_is_markdown_with_every_cell(tmp_path: Path) -> None:
    many_rows(tmp_path)
    done = subprocess.run([sys.executable, "-m", "bt_gasket.cli", "table", str(tmp_path)],
                          capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert done.returncode == 0, done.stderr
    lines = done.stdout.splitlines()
    assert lines[0].startswith("| Channel | Method | n | A 0-25 |")
    assert "…" not in done.stdout
    body = [line for line in lines if line.startswith("| straight | binary_plus_recovery")]
    cells = [c.strip() for c in body[0].strip("|").split("|")]
    assert cells[2] == "3" and sum(map(int, cells[3:7])) == 3 and sum(map(int, cells[7:11])) == 3


def test_rich_format_into_a_pipe_keeps_the_full_width(tmp_path: Path) -> None:
    many_rows(tmp_path)
    done = subprocess.run([sys.executable, "-m", "bt_gasket.cli", "table", str(tmp_path),
                           "--format", "rich"], capture_output=True, text=True, cwd=ROOT,
                          timeout=120)
    assert done.returncode == 0, done.stderr
    assert "…" not in done.stdout
    assert "binary_plus_recovery_long_variant_name" in done.stdout
