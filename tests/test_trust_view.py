"""Issue 19, items 4 and 14: what people see.

A node name or feedback string is text, never terminal codes (show, the views, replay, run's
outcome); and a small terminal still shows what is running, then the latest failures.
"""

from __future__ import annotations

import io
import json
import re
from pathlib import Path

import pytest
from rich.console import Console

from bt_gasket.cli import main
from bt_gasket.executive import StatusChange, TickFrame
from bt_gasket.tree import load_tree
from bt_gasket.view import LineView, LiveView, TreeModel, render

EVIL = "\x1b[2J\x1b[H\x1b[32mSUCCESS\x1b[0m\x9b31m\u202e"
TREES = Path(__file__).resolve().parent.parent / "trees"
SGR = re.compile(r"\x1b\[[0-9;]*m")  # the colours rich itself writes


def no_codes(text: str) -> bool:
    """True when text has no escape or control code but rich's own colours and newlines."""
    rest = SGR.sub("", text)
    return not re.search(r"[\x00-\x09\x0b-\x1f\x7f-\x9f\u202e]", rest)


def evil_tree(tmp_path):
    path = tmp_path / "evil.yaml"
    name = json.dumps(EVIL)  # a YAML double-quoted string carries the escapes
    path.write_text(f"root:\n  sequence:\n    name: {name}\n    children:\n"
                    f"      - py_trees.behaviours:Success: {{name: {name}}}\n")
    return path


@pytest.mark.parametrize("argv", [["show"], ["show", "--dot"], ["validate"]])
def test_show_and_validate_print_names_as_text(tmp_path, capsys, argv) -> None:
    path = evil_tree(tmp_path)
    assert main([*argv, str(path)]) == 0
    out = capsys.readouterr().out
    assert no_codes(out)
    if argv[0] == "show":
        assert "\\x1b[2J" in out and "\\u202e" in out


def test_the_live_and_line_views_escape_names_and_feedback(tmp_path) -> None:
    model = TreeModel.from_root(load_tree(evil_tree(tmp_path)))
    frame = TickFrame(1, 0.02, 0.01, [StatusChange(0, "RUNNING", EVIL),
                                       StatusChange(1, "FAILURE", EVIL)], [])
    model.apply(frame.changes)
    console = Console(file=io.StringIO(), force_terminal=True, color_system="truecolor",
                      width=200)
    console.print(render(model, EVIL, max_rows=10))
    out = console.file.getvalue()
    assert no_codes(out) and out.count("\\x1b[2J") == 5  # header, 2 names, 2 feedbacks
    for terminal in (True, False):
        line_console = Console(file=io.StringIO(), force_terminal=terminal, width=200)
        view = LineView(line_console)
        view.start_model(TreeModel.from_root(load_tree(evil_tree(tmp_path))))
        view.tick(frame)
        lines = line_console.file.getvalue()
        assert no_codes(lines) and "\\x1b[2J" in lines


def test_replay_prints_a_logged_name_and_reason_as_text(tmp_path, capsys) -> None:
    log = tmp_path / "run.jsonl"
    records = [
        {"event": "start", "version": 1,
         "nodes": [{"id": 0, "parent": -1, "depth": 0, "name": EVIL, "kind": EVIL}]},
        {"event": "status", "tick": 1, "t": 0.02, "node": 0, "status": "FAILURE",
         "feedback": EVIL},
        {"event": "end", "tick": 1, "t": 0.02, "wall": 0.1, "status": EVIL, "reason": EVIL},
    ]
    log.write_text("".join(json.dumps(r) + "\n" for r in records))
    assert main(["replay", str(log), "--speed", "0", "--no-live"]) == 0
    out = capsys.readouterr().out
    assert no_codes(out) and out.count("\\x1b[2J") >= 4


def drawn(width: int, height: int, changes: list[StatusChange], model: TreeModel) -> str:
    """The live view's picture in a terminal of width x height (Live crops at the bottom)."""
    console = Console(file=io.StringIO(), width=width, height=height, force_terminal=True,
                      color_system=None)
    view = LiveView(console, refresh_hz=1e9)
    view.start_model(model)
    view.tick(TickFrame(1, 0.02, 0.01, changes, []))
    picture = Console(file=io.StringIO(), width=width, color_system=None, record=True)
    picture.print(view.live.renderable)
    view.live.stop()
    return "\n".join(picture.export_text().splitlines()[:height])


def running_leaf(model: TreeModel, index: int) -> list[StatusChange]:
    """RUNNING changes from the root down to row index (a leaf)."""
    chain = []
    while index != -1:
        chain.append(StatusChange(index, "RUNNING", ""))
        index = model.rows[index].parent
    return chain[::-1]


@pytest.mark.parametrize(("width", "height"), [(60, 15), (80, 24)])
def test_a_small_terminal_shows_the_running_leaf_and_the_latest_failures(width,
                                                                         height) -> None:
    # the open-loop tree: the recovery trees nest deeper (pick, wall escapes, corners) than
    # 24 lines can show with failures beside the running path
    model = TreeModel.from_root(load_tree(TREES / "binary_open_loop.yaml"))
    parents = {r.parent for r in model.rows}
    leaves = [i for i in range(len(model.rows)) if i not in parents]
    leaf = leaves[len(leaves) * 2 // 3]  # deep in the tree, far past the first screen
    failed = [leaves[3], leaves[len(leaves) // 2]]
    # earlier failures first, then the running path
    changes = [StatusChange(i, "FAILURE", f"failure {n}") for n, i in enumerate(failed)]
    changes += running_leaf(model, leaf)
    model.rows[leaf].name = "THE RUNNING LEAF"
    text = drawn(width, height, changes, model)
    assert len(text.splitlines()) <= height
    assert "* THE RUNNING LEAF" in text
    assert "* Binary search" in text  # the root of the running path
    if height >= 24:  # room for the failures too, the latest one at least
        assert "failure 1" in text
