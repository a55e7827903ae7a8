"""What users see: golden text of the view, colours and NO_COLOR, one line per change, the
JSONL tick log, replay, `show`, `show --dot` and `schema`."""

from __future__ import annotations

import io
import json
import textwrap

import pytest
from conftest import make_fake
from rich.console import Console
from test_executive_tree import HERE, build, tick

from bt_gasket import blackboard as bb
from bt_gasket.backends.fake import FakeBackend
from bt_gasket.cli import main
from bt_gasket.events import TickFrame
from bt_gasket.executive import run_tree
from bt_gasket.ticklog import read_log, replay
from bt_gasket.view import LineView, LiveView, TreeModel, header_text, render
from bt_gasket.view import render_text as text_of

TRUST = ["--trust", HERE, "--trust", "test_executive_run"]  # the test behaviours' modules

TREE = f"""
root:
  sequence:
    name: Binary+
    children:
      - {HERE}:Probe: {{name: perceive}}
      - retry:
          num_failures: 3
          child: {{test_executive_run:Hold: {{name: press}}}}
      - {HERE}:Scripted: {{name: slide}}
"""

GOLDEN_MID_RUN = """\
tick 2 | backend 0.02 s | x5.0 real time | RUNNING
* Binary+ [sequence]
  ✓ perceive [probe]
  * retry -- running [status: 0 failure from 3]
    * press [hold] -- holding, probe=1.0
  - slide [scripted]

 channel       curved
 plan          binary_plus: 1 of 4 steps done
 last failure  press: force 12.0 N below 40 N
"""

BOARD = {bb.CHANNEL: {"kind": "curved"},
         bb.PLAN: {"strategy": "binary_plus", "steps": [{}, {}, {}, {}], "cursor": 1},
         bb.LAST_FAILURE: {"skill": "press", "reason": "force 12.0 N below 40 N"}}


def stripped(text: str) -> str:
    return "\n".join(line.rstrip() for line in text.splitlines()) + "\n"


def mid_run_model() -> TreeModel:
    root = build(TREE)
    assert tick(root, 2) == ["RUNNING", "RUNNING"]
    model = TreeModel.from_root(root)
    model.board = dict(BOARD)
    return model


def test_golden_view_mid_run() -> None:
    header = header_text(TickFrame(2, 0.02, 0.004, [], []), "RUNNING")
    assert stripped(text_of(mid_run_model(), header)) == GOLDEN_MID_RUN


def test_golden_view_reads_live_pydantic_values_too() -> None:
    model = mid_run_model()
    model.board = {bb.PLAN: bb.InsertionPlan(strategy="binary", steps=[
        bb.Press(channel_s=0.5), bb.Press(channel_s=0.25)], cursor=2),
        bb.LAST_FAILURE: bb.Failure(skill="grasp", reason="jaws closed on nothing")}
    text = stripped(text_of(model, "h"))
    assert " channel       -\n" in text
    assert " plan          binary: 2 of 2 steps done\n" in text
    assert " last failure  grasp: jaws closed on nothing\n" in text


def test_running_path_is_bold_and_statuses_are_coloured() -> None:
    console = Console(file=io.StringIO(), force_terminal=True, color_system="standard", width=100)
    console.print(render(mid_run_model(), "h"))
    out = console.file.getvalue()
    assert "\x1b[1;33mBinary+" in out  # RUNNING path: bold yellow
    assert "\x1b[1;33mpress" in out
    assert "\x1b[32m✓" in out  # SUCCESS glyph in green
    assert "\x1b[1;33mperceive" not in out


def test_no_color_drops_colours(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("NO_COLOR", "1")
    console = Console(file=io.StringIO(), force_terminal=True, width=100)
    console.print(render(mid_run_model(), "h"))
    out = console.file.getvalue()
    assert "\x1b[33m" not in out and "\x1b[32m" not in out and "\x1b[1;33m" not in out
    assert "✓ perceive" in out


def test_large_trees_show_the_visited_part_when_they_do_not_fit() -> None:
    children = ", ".join(f"{{{HERE}:Scripted: {{name: n{i}}}}}" for i in range(30))
    root = build(f"root: {{selector: {{children: [{{{HERE}:Probe: {{}}}}, {children}]}}}}")
    tick(root, 1)
    text = text_of(TreeModel.from_root(root), "h")
    assert text.count("\n") > 30
    console = Console(file=io.StringIO(), width=80, color_system=None)
    console.print(render(TreeModel.from_root(root), "h", max_rows=10))
    out = console.file.getvalue()
    # the visited rows first, then idle ones in tree order while the budget lasts
    assert "(22 nodes not shown)" in out and "n7" in out and "n8" not in out


def run_logged(tmp_path, view=None):
    root = build(TREE.replace("test_executive_run:Hold: {name: press}",
                              f"{HERE}:Scripted: {{name: press, script: [RUNNING, FAILURE, "
                              f"SUCCESS]}}"))
    path = tmp_path / "run.jsonl"
    result = run_tree(root, make_fake(), period=0.1, log_path=path, view=view)
    return result, path


def test_line_view_prints_one_line_per_change(tmp_path) -> None:
    out = io.StringIO()
    result, _ = run_logged(tmp_path, LineView(Console(file=out, width=200, color_system=None)))
    assert result.status == "SUCCESS"
    lines = out.getvalue().splitlines()
    assert lines[0] == "[    0.000 s] tick      1  ✓ SUCCESS   perceive [probe]"
    assert "[    0.100 s] tick      2  ✕ FAILURE     press [scripted]" in lines
    assert lines[-1] == "[    0.200 s] tick      3  ✓ SUCCESS Binary+ [sequence]"
    assert len(lines) == 9  # tick 1: four starts; tick 2: the failure; tick 3: four ends


def test_the_log_records_status_changes_and_writes_with_backend_time(tmp_path) -> None:
    result, path = run_logged(tmp_path)
    records = [json.loads(line) for line in path.read_text().splitlines()]
    assert records[0]["event"] == "start"
    assert [n["name"] for n in records[0]["nodes"]] == ["Binary+", "perceive", "retry", "press",
                                                        "slide"]
    writes = [r for r in records if r["event"] == "write"]
    assert writes == [{"event": "write", "tick": 1, "t": 0.0, "key": "/probe", "by": "perceive",
                       "value": 1.0}]
    failure = next(r for r in records if r.get("status") == "FAILURE")
    assert (failure["tick"], failure["t"], failure["node"]) == (2, 0.1, 3)
    assert records[-1]["event"] == "end" and records[-1]["status"] == "SUCCESS"
    assert records[-1]["counters"]["retries"] == 1 == result.counters["retries"]


def test_replay_shows_what_the_run_showed(tmp_path) -> None:
    live = io.StringIO()
    _, path = run_logged(tmp_path, LineView(Console(file=live, width=200, color_system=None)))
    again = io.StringIO()
    paused: list[int] = []
    replay(read_log(path), LineView(Console(file=again, width=200, color_system=None)),
           speed=0, pause_at_failures=True, wait=lambda frame: paused.append(frame.tick))
    assert again.getvalue() == live.getvalue()
    assert paused == [2]


def test_replay_in_the_live_view_ends_on_the_final_tree(tmp_path) -> None:
    _, path = run_logged(tmp_path)
    out = io.StringIO()
    view = LiveView(Console(file=out, width=100, color_system=None, force_terminal=False))
    replay(read_log(path), view, speed=0)
    final = out.getvalue()
    assert "✓ Binary+ [sequence]" in final and "SUCCESS" in final
    assert view.model is not None and view.model.board["/probe"] == 1.0


def test_live_view_draws_the_run(tmp_path) -> None:
    out = io.StringIO()
    view = LiveView(Console(file=out, width=100, color_system=None, force_terminal=False))
    result, _ = run_logged(tmp_path, view)
    assert result.status == "SUCCESS"
    text = out.getvalue()
    assert "tick 3 | backend 0.20 s" in text and "| SUCCESS" in text
    assert "✓ press [scripted]" in text


def test_replay_command(tmp_path, capsys) -> None:
    _, path = run_logged(tmp_path)
    assert main(["replay", str(path), "--speed", "0", "--no-live"]) == 0
    out = capsys.readouterr().out
    assert "✕ FAILURE     press [scripted]" in out
    assert out.splitlines()[-1] == "SUCCESS: 3 ticks, 0.20 s backend time"


def test_replay_rejects_a_file_that_is_not_a_log(tmp_path, capsys) -> None:
    bad = tmp_path / "bad.jsonl"
    bad.write_text('{"event": "start", "nodes": []}\n{"event": "status", "tick": 1}\n')
    assert main(["replay", str(bad)]) == 1
    err = capsys.readouterr().err
    assert err.startswith(f"bt-gasket: {bad}:2: not a bt-gasket tick log line")
    assert "Traceback" not in err
    assert main(["replay", str(tmp_path / "missing.jsonl")]) == 1


def write_tree(tmp_path, text: str = TREE):
    path = tmp_path / "tree.yaml"
    path.write_text(textwrap.dedent(text))
    return path


def test_show_draws_the_static_tree(tmp_path, capsys) -> None:
    path = write_tree(tmp_path)
    assert main(["show", str(path), *TRUST]) == 0
    out = stripped(capsys.readouterr().out)
    assert f"{path}: 5 nodes\n- Binary+ [sequence]\n  - perceive [probe]\n  - retry\n" in out


def test_show_dot_is_graphviz_text(tmp_path, capsys) -> None:
    path = write_tree(tmp_path)
    assert main(["show", "--dot", str(path), *TRUST]) == 0
    out = capsys.readouterr().out
    assert out.startswith(f'digraph "{path}" {{')
    assert 'n0 [label="Binary+\\n[sequence]", shape=ellipse];' in out
    assert 'n1 [label="perceive\\n[probe]", shape=box];' in out
    assert "n0 -> n1;" in out and "n2 -> n3;" in out
    assert out.rstrip().endswith("}")


def test_schema_accepts_valid_trees_and_rejects_bad_ones(tmp_path, capsys) -> None:
    jsonschema = pytest.importorskip("jsonschema")
    import yaml

    path = write_tree(tmp_path, """
        version: 1
        subtrees:
          pair:
            params: {s: 0.5}
            tree: {sequence: {children: [plan, {plan: {strategy: binary}}]}}
        root:
          sequence:
            children:
              - pair: {s: 0.25}
              - retry: {num_failures: 2, child: {plan: {}}}
              - recovery: {number_of_retries: 1, children: [plan, plan]}
        """)
    assert main(["schema", str(path)]) == 0
    schema = json.loads(capsys.readouterr().out)
    validator = jsonschema.Draft202012Validator(schema)
    tree = yaml.safe_load(path.read_text())
    assert not list(validator.iter_errors(tree))
    tree["root"]["sequence"]["children"][1]["retry"]["num_failures"] = "two"
    assert list(validator.iter_errors(tree))
    tree = yaml.safe_load(path.read_text())
    tree["root"]["sequence"]["children"][0] = {"plan": {"strategy": "zigzag"}}
    assert list(validator.iter_errors(tree))


def test_skills_lists_params_reads_and_writes(capsys) -> None:
    code = main(["skills", "--json"])
    data = json.loads(capsys.readouterr().out)
    assert code == (1 if data["errors"] else 0)
    names = [s["name"] for s in data["skills"]]
    assert names == sorted(names) and "plan" in names
    plan = next(s for s in data["skills"] if s["name"] == "plan")
    assert "/plan" in plan["writes"] and plan["doc"]
    assert any(p["name"] == "strategy" for p in plan["params"])


def test_live_view_keeps_the_final_picture_after_a_timeout() -> None:
    out = io.StringIO()
    view = LiveView(Console(file=out, width=100, color_system=None, force_terminal=False))
    root = build("root: {sequence: {name: top, children: [test_executive_run:Hold]}}")
    result = run_tree(root, make_fake(), time_limit=0.1, view=view)
    assert result.status == "TIMEOUT"
    last = out.getvalue().split("tick 5 | backend 0.10 s")[-1]
    assert "| TIMEOUT\n* top [sequence]\n  * hold -- holding, probe=None" in last


def test_bench_executive_reports_per_tick_figures(capsys) -> None:
    assert main(["bench", "executive", "--json", "--quick", "-n", "60"]) == 0
    figures = json.loads(capsys.readouterr().out)
    assert figures["nodes"] == 200 and figures["ticks"] == 60
    assert set(figures["us_per_tick"]) == {"no_view", "live_view", "line_view", "jsonl_log"}
    assert all(v > 0 for v in figures["us_per_tick"].values())


def test_live_view_redraws_at_most_ten_times_a_second() -> None:
    wall = [0.0]
    console = Console(file=io.StringIO(), width=100, color_system=None)
    view = LiveView(console, clock=lambda: wall[0])
    root = build(f"root: {{{HERE}:Scripted: {{script: [RUNNING]}}}}")

    class Ticking(FakeBackend):
        def advance(self, dt: float) -> None:
            super().advance(dt)
            wall[0] += 0.001  # 1 ms of wall time per tick: 1,000 ticks a second

    result = run_tree(root, Ticking(), period=0.02, time_limit=10.0, view=view)
    assert result.ticks == 500  # half a second of wall time on the scripted clock
    assert view.draws == 6 + 1  # at 0, 0.1, ... 0.5 s of wall time, and the final picture


def test_show_keeps_a_long_path_on_its_header_line(tmp_path, capsys) -> None:
    deep = tmp_path / ("a_long_folder_name_" * 5)
    deep.mkdir()
    path = write_tree(deep)
    assert main(["show", str(path), *TRUST]) == 0
    assert f"{path}: 5 nodes\n- Binary+ [sequence]\n" in stripped(capsys.readouterr().out)
