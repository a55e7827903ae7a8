"""What a user sees of a run: the live tree (rich), one line per change, the JSONL log, replay.

All views draw from one `TreeModel` (rows of depth, name, kind, status, feedback, plus the
blackboard values of the panel), filled either from the live behaviours or from a log, so a
replay looks exactly like the run it recorded. The live view redraws at most `refresh_hz`
times a second, so drawing never bounds the twin's speed.
"""

from __future__ import annotations

import dataclasses
import json
import sys
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

import numpy as np
import py_trees
from py_trees.behaviour import Behaviour
from pydantic import BaseModel
from rich.console import Console, Group, RenderableType
from rich.table import Table
from rich.text import Text

from bt_gasket import blackboard as bb
from bt_gasket.errors import BtGasketError
from bt_gasket.executive import RunResult, StatusChange, TickFrame, walk
from bt_gasket.printable import printable

LOG_VERSION = 1
GLYPHS = {"SUCCESS": ("✓", "green"), "FAILURE": ("✕", "red"), "RUNNING": ("*", "yellow"),
          "INVALID": ("-", "dim")}


# --- the model ------------------------------------------------------------------------------


@dataclass
class Row:
    """One node as drawn."""

    depth: int
    parent: int  # -1 for the root
    name: str
    kind: str
    status: str = "INVALID"
    feedback: str = ""
    seq: int = 0  # when its status last changed (the model's change count), for recency


@dataclass
class TreeModel:
    """The tree as drawn: one row per node in display order, and the panel's blackboard."""

    rows: list[Row]
    board: dict[str, Any] = field(default_factory=dict)
    changes_seen: int = 0

    @classmethod
    def from_root(cls, root: Behaviour) -> TreeModel:
        rows: list[Row] = []
        index: dict[int, int] = {}
        for depth, node in walk(root):
            parent = index.get(id(node.parent), -1) if node.parent is not None else -1
            index[id(node)] = len(rows)
            rows.append(Row(depth, parent, node.name, kind_of(node), node.status.name,
                            node.feedback_message))
        return cls(rows)

    @classmethod
    def from_log(cls, nodes: Sequence[Mapping[str, Any]]) -> TreeModel:
        return cls([Row(int(n["depth"]), int(n["parent"]), str(n["name"]), str(n["kind"]))
                    for n in nodes])

    def apply(self, changes: Iterable[StatusChange]) -> None:
        for change in changes:
            row = self.rows[change.node]
            if row.status != change.status:
                self.changes_seen += 1
                row.seq = self.changes_seen
            row.status, row.feedback = change.status, change.feedback


def kind_of(node: Behaviour) -> str:
    """The tag a node has in tree files (skills) or its type in snake_case (the rest)."""
    from bt_gasket.skill import Skill
    from bt_gasket.tree.registry import skill_name_of, snake_case

    if isinstance(node, Skill):
        return skill_name_of(type(node))
    if isinstance(node, py_trees.composites.Sequence | py_trees.composites.Selector) and \
            not node.memory:
        return "reactive_" + snake_case(type(node).__name__)
    return snake_case(type(node).__name__)


def panel_values(board: Mapping[str, Any]) -> list[tuple[str, str]]:
    """The panel: channel kind, plan cursor, last failure (models live, dicts in a replay)."""
    channel = board.get(bb.CHANNEL)
    plan = board.get(bb.PLAN)
    failure = board.get(bb.LAST_FAILURE)
    rows = [("channel", str(_field(channel, "kind", "-")))]
    if plan is None:
        rows.append(("plan", "-"))
    else:
        steps = _field(plan, "steps", [])
        cursor = _field(plan, "cursor", 0)
        strategy = _field(plan, "strategy", "?")
        rows.append(("plan", f"{strategy}: {cursor} of {len(steps)} steps done"))
    if failure is None:
        rows.append(("last failure", "-"))
    else:
        rows.append(("last failure", f"{_field(failure, 'skill', '?')}: "
                                     f"{_field(failure, 'reason', '')}"))
    return rows


def _field(value: Any, name: str, default: Any) -> Any:
    if value is None:
        return default
    if isinstance(value, Mapping):
        return value.get(name, default)
    return getattr(value, name, default)


def header_text(frame: TickFrame | None, status: str = "") -> str:
    if frame is None:
        return "tick 0"
    rate = f"x{frame.time / frame.wall:.1f} real time" if frame.wall > 0 else "x- real time"
    text = f"tick {frame.tick} | backend {frame.time:.2f} s | {rate}"
    return f"{text} | {status}" if status else text


def running_path(rows: Sequence[Row]) -> set[int]:
    """Rows whose node is RUNNING and whose ancestors are all RUNNING: root to tip."""
    path: set[int] = set()
    for i, row in enumerate(rows):
        if row.status == "RUNNING" and (row.parent == -1 or row.parent in path):
            path.add(i)
    return path


def rows_to_show(rows: Sequence[Row], max_rows: int) -> list[int]:
    """At most max_rows rows, in tree order, chosen by what matters now.

    First the RUNNING path from the root to the running leaf (what the robot is doing), then
    the most recent failures (with their ancestors, so each sits in its place), then the other
    ticked nodes and the idle ones in tree order, until the budget is spent. When even the
    RUNNING path is longer than the budget, its deepest rows win: the running leaf shows.
    """
    if len(rows) <= max_rows:
        return list(range(len(rows)))
    budget = max(max_rows, 1)
    keep: list[int] = []
    chosen: set[int] = set()

    def take(index: int) -> None:
        chain = []
        while index != -1 and index not in chosen:
            chain.append(index)
            index = rows[index].parent
        if len(chosen) + len(chain) <= budget:
            chosen.update(chain)
            keep.extend(chain)

    path = sorted(running_path(rows))
    for i in path[-budget:]:
        chosen.add(i)
    failures = [i for i, r in enumerate(rows) if r.status == "FAILURE"]
    for i in sorted(failures, key=lambda i: rows[i].seq, reverse=True):
        take(i)
    ticked = [i for i, r in enumerate(rows) if r.status != "INVALID"]
    for i in (*ticked, *range(len(rows))):
        if len(chosen) >= budget:
            break
        take(i)
    return sorted(chosen)


def render(model: TreeModel, header: str, max_rows: int | None = None) -> RenderableType:
    """The tree with glyphs, colours, the RUNNING path in bold, feedback, and the panel.

    Names, kinds and feedback come from tree files and skills: they are drawn as plain Text
    with control characters escaped, never as markup or raw terminal codes.
    """
    rows = model.rows
    shown = list(range(len(rows)))
    if max_rows is not None:
        shown = rows_to_show(rows, max_rows)
    path = running_path(rows)
    one_line = max_rows is not None  # the live view: a row wrapped would push others off
    lines = [Text(printable(header), style="bold")]
    for i in shown:
        row = rows[i]
        glyph, colour = GLYPHS.get(row.status, ("?", ""))
        line = Text("  " * row.depth, no_wrap=one_line, overflow="ellipsis")
        line.append(glyph, style=colour)
        line.append(" ")
        line.append(printable(row.name), style=("bold " + colour) if i in path else colour)
        if row.kind != row.name:
            line.append(f" [{printable(row.kind)}]", style="dim")
        if row.feedback:
            line.append(f" -- {printable(row.feedback)}", style="italic")
        lines.append(line)
    if max_rows is not None and len(shown) < len(rows):
        lines.append(Text(f"  ({len(rows) - len(shown)} nodes not shown)", style="dim"))
    table = Table(show_header=False, box=None, padding=(0, 1))
    table.add_column(style="cyan")
    table.add_column()
    for key, value in panel_values(model.board):
        table.add_row(key, Text(printable(value)))
    return Group(*lines, Text(""), table)


def render_text(model: TreeModel, header: str, width: int = 100) -> str:
    """The rendered view as plain text (golden snapshots, `bt-gasket show`)."""
    console = Console(width=width, record=True, color_system=None, force_terminal=False,
                      file=_Null())
    console.print(render(model, header))
    return console.export_text()


class _Null:
    def write(self, text: str) -> int:
        return len(text)

    def flush(self) -> None:
        pass


# --- observers ------------------------------------------------------------------------------


class LiveView:
    """The rich live view; redraws at most refresh_hz times per second of wall time.

    The model follows the status and feedback changes of each frame (cheap: a few per tick),
    so a live run and its replay draw the same; the resets of the final shut-down are not
    drawn, so the last picture is the tree as the run ended.
    """

    def __init__(self, console: Console | None = None, refresh_hz: float = 10.0,
                 clock: Callable[[], float] = time.perf_counter) -> None:
        self.console = console or Console()
        self.interval = 1.0 / refresh_hz
        self.clock = clock  # wall time, for the refresh cap
        self.model: TreeModel | None = None
        self.live: Any = None
        self.frame: TickFrame | None = None
        self.last_draw = -1e9
        self.status = "RUNNING"
        self.draws = 0

    def start(self, root: Behaviour, nodes: Sequence[Behaviour]) -> None:
        model = TreeModel.from_root(root)
        model.board = py_trees.blackboard.Blackboard.storage
        self.start_model(model, live_board=True)

    def start_model(self, model: TreeModel, live_board: bool = False) -> None:
        from rich.live import Live

        self.model = model
        self.live_board = live_board
        self.live = Live(console=self.console, auto_refresh=False, transient=False,
                         vertical_overflow="crop")
        self.live.start()

    def tick(self, frame: TickFrame) -> None:
        if self.model is None or frame.halted:
            return
        self.frame = frame
        self.model.apply(frame.changes)
        if not self.live_board:  # replay: the log's writes are the blackboard
            for key, _, value in frame.writes:
                self.model.board[key] = value
        now = self.clock()
        if now - self.last_draw >= self.interval:
            self.draw()
            self.last_draw = now

    def draw(self) -> None:
        if self.model is None or self.live is None:
            return
        self.draws += 1
        height = max(self.console.size.height - 6, 8)
        self.live.update(render(self.model, header_text(self.frame, self.status), height),
                         refresh=True)

    def end(self, result: RunResult) -> None:
        self.status = result.status
        self.draw()
        if self.live is not None:
            self.live.stop()


class LineView:
    """One line per status change (to SUCCESS, FAILURE or RUNNING), for logs and pipes."""

    def __init__(self, console: Console | None = None) -> None:
        self.console = console or Console(highlight=False)
        self.model: TreeModel | None = None

    def start(self, root: Behaviour, nodes: Sequence[Behaviour]) -> None:
        self.model = TreeModel.from_root(root)

    def start_model(self, model: TreeModel) -> None:
        self.model = model

    def tick(self, frame: TickFrame) -> None:
        if self.model is None:
            return
        for change in frame.changes:
            if not change.changed or change.status == "INVALID":
                continue
            row = self.model.rows[change.node]
            glyph, colour = GLYPHS.get(change.status, ("?", ""))
            line = Text(f"[{frame.time:9.3f} s] tick {frame.tick:6d}  ")
            line.append(f"{glyph} {printable(change.status):<7} ", style=colour)
            line.append("  " * row.depth + printable(row.name))
            if row.kind != row.name:
                line.append(f" [{printable(row.kind)}]", style="dim")
            if change.feedback:
                line.append(f" -- {printable(change.feedback)}")
            if self.console.is_terminal:
                self.console.print(line, soft_wrap=True)
            else:  # a pipe or a file: plain text, and much cheaper than rich's layout
                self.console.file.write(line.plain + "\n")

    def end(self, result: RunResult) -> None:
        pass


class JsonlLog:
    """Every status change and blackboard write, one JSON object a line, with backend time."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self.file: IO[str] | None = None

    def _write(self, record: dict[str, Any]) -> None:
        if self.file is not None:
            self.file.write(json.dumps(record, default=_json_default) + "\n")

    def start(self, root: Behaviour, nodes: Sequence[Behaviour]) -> None:
        try:
            self.file = self.path.open("w", encoding="utf-8")
        except OSError as exc:
            raise BtGasketError(f"cannot write the log {self.path}: {exc.strerror}") from None
        model = TreeModel.from_root(root)
        self._write({"event": "start", "version": LOG_VERSION, "nodes": [
            {"id": i, "parent": r.parent, "depth": r.depth, "name": r.name, "kind": r.kind}
            for i, r in enumerate(model.rows)]})

    def tick(self, frame: TickFrame) -> None:
        t = round(frame.time, 6)
        for c in frame.changes:
            record: dict[str, Any] = {"event": "status" if c.changed else "feedback",
                                      "tick": frame.tick, "t": t, "node": c.node,
                                      "status": c.status, "feedback": c.feedback}
            if frame.halted:
                record["halted"] = True
            self._write(record)
        for key, writer, value in frame.writes:
            self._write({"event": "write", "tick": frame.tick, "t": t, "key": key,
                         "by": writer, "value": to_json(value)})
        if self.file is not None and (frame.changes or frame.writes):
            self.file.flush()  # a run killed mid-way still leaves a log to replay

    def end(self, result: RunResult) -> None:
        self._write({"event": "end", "tick": result.ticks, "t": round(result.backend_time, 6),
                     "wall": round(result.wall_time, 6), "status": result.status,
                     "reason": result.reason, "summary": to_json(result.summary),
                     "counters": result.counters})
        if self.file is not None:
            self.file.close()
            self.file = None


def to_json(value: Any) -> Any:
    """A JSON-able form: pydantic models dumped, big arrays summarised by shape."""
    if isinstance(value, BaseModel):
        try:
            return value.model_dump(mode="json")
        except Exception:  # a model with a field pydantic cannot dump
            return repr(value)
    if isinstance(value, np.ndarray):
        if value.size <= 64:
            return np.round(value, 6).tolist() if value.dtype.kind == "f" else value.tolist()
        return {"array": list(value.shape), "dtype": str(value.dtype)}
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {"type": type(value).__name__, **{
            f.name: to_json(getattr(value, f.name)) for f in dataclasses.fields(value)}}
    if isinstance(value, Mapping):
        return {str(k): to_json(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [to_json(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    if value is None or isinstance(value, str | int | float | bool):
        return value
    return repr(value)


def _json_default(value: Any) -> Any:
    return repr(value)


# --- replay ---------------------------------------------------------------------------------


@dataclass
class Log:
    nodes: list[dict[str, Any]]
    frames: list[TickFrame]
    end: dict[str, Any] | None


def read_log(path: str | Path) -> Log:
    """Parse a tick log; BtGasketError (one line, with the line number) when it is malformed."""
    path = Path(path)
    try:
        lines = path.read_text(encoding="utf-8").splitlines()
    except OSError as exc:
        raise BtGasketError(f"cannot read the log {path}: {exc.strerror}") from None
    nodes: list[dict[str, Any]] | None = None
    frames: dict[tuple[int, bool], TickFrame] = {}
    end = None
    for number, line in enumerate(lines, 1):
        if not line.strip():
            continue
        try:
            record = json.loads(line)
            event = record["event"]
            if event == "start":
                nodes = list(record["nodes"])
            elif event in ("status", "feedback", "write"):
                tick = int(record["tick"])
                halted = bool(record.get("halted", False))
                frame = frames.setdefault((tick, halted), TickFrame(
                    tick, float(record["t"]), 0.0, [], [], halted))
                if event != "write":
                    node = int(record["node"])
                    if nodes is None or not 0 <= node < len(nodes):
                        raise ValueError(f"node {node} is not in the tree")
                    frame.changes.append(StatusChange(node, str(record["status"]),
                                                      str(record.get("feedback", "")),
                                                      event == "status"))
                else:
                    frame.writes.append((str(record["key"]), str(record.get("by", "")),
                                         record.get("value")))
            elif event == "end":
                end = record
        except (ValueError, KeyError, TypeError) as exc:
            raise BtGasketError(f"{path}:{number}: not a bt-gasket tick log line ({exc})") from None
    if nodes is None:
        raise BtGasketError(f"{path}: no start record; is this a `bt-gasket run --log` file?")
    return Log(nodes, [frames[k] for k in sorted(frames)], end)


def replay(log: Log, observer: Any, speed: float = 1.0, pause_at_failures: bool = False,
           wait: Any = None) -> None:
    """Feed the logged ticks to observer at speed x backend time (0: as fast as possible)."""
    observer.start_model(TreeModel.from_log(log.nodes))
    previous = log.frames[0].time if log.frames else 0.0
    started = time.perf_counter()
    for frame in log.frames:
        if speed > 0 and frame.time > previous:
            time.sleep((frame.time - previous) / speed)
        previous = frame.time
        frame.wall = time.perf_counter() - started
        observer.tick(frame)
        if pause_at_failures and any(c.status == "FAILURE" for c in frame.changes):
            if hasattr(observer, "draw"):
                observer.draw()
            (wait or _wait_for_enter)(frame)
    if log.end is not None:
        observer.end(RunResult(str(log.end.get("status", "?")), str(log.end.get("reason", "")),
                               int(log.end.get("tick", 0)), float(log.end.get("t", 0.0)),
                               float(log.end.get("wall", 0.0)), dict(log.end.get("summary") or {}),
                               dict(log.end.get("counters") or {})))


def _wait_for_enter(frame: TickFrame) -> None:
    if sys.stdin.isatty():
        input(f"paused at a failure (tick {frame.tick}, {frame.time:.2f} s); Enter to go on ")



def dot_text(model: TreeModel, title: str = "tree") -> str:
    """Graphviz dot text of the tree: skills as boxes, composites and decorators as ellipses."""

    def quote(text: str) -> str:
        text = printable(text)
        return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'

    lines = [f"digraph {quote(title)} {{", "  graph [ordering=out];",
             "  node [fontname=Helvetica, fontsize=11];"]
    has_children = {row.parent for row in model.rows}
    for i, row in enumerate(model.rows):
        label = row.name if row.kind == row.name else f"{row.name}\\n[{row.kind}]"
        shape = "ellipse" if i in has_children else "box"
        lines.append(f"  n{i} [label={quote(label).replace(chr(92) * 2 + 'n', chr(92) + 'n')}, "
                     f"shape={shape}];")
    for i, row in enumerate(model.rows):
        if row.parent >= 0:
            lines.append(f"  n{row.parent} -> n{i};")
    lines.append("}")
    return "\n".join(lines) + "\n"
