"""What a user sees of a run: the live tree (rich), one line per change, and the dot graph.

All views draw from one `TreeModel` (rows of depth, name, kind, status, feedback, plus the
blackboard values of the panel), filled either from the live behaviours or from a tick log
(bt_gasket.ticklog), so a replay looks exactly like the run it recorded. The live view redraws
at most `refresh_hz` times a second, so drawing never bounds the twin's speed.
"""

from __future__ import annotations

import io
import time
import warnings
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import py_trees
from py_trees.behaviour import Behaviour
from rich.console import Console, Group, RenderableType
from rich.table import Table
from rich.text import Text

from bt_gasket import blackboard as bb
from bt_gasket import events
from bt_gasket.events import NodeInfo, RunResult, StatusChange, TickFrame
from bt_gasket.printable import printable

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
        nodes = [node for _, node in events.walk(root)]
        return cls([Row(n.depth, n.parent, n.name, n.kind, node.status.name,
                        node.feedback_message)
                    for n, node in zip(events.describe(root), nodes, strict=True)])

    @classmethod
    def from_nodes(cls, nodes: Sequence[NodeInfo]) -> TreeModel:
        return cls([Row(n.depth, n.parent, n.name, n.kind) for n in nodes])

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
    RUNNING path is longer than the budget, the root and the path's deepest rows win: the
    running leaf shows, and the root says which tree it is.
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
    if len(path) > budget >= 2:
        path = [path[0], *path[-(budget - 1):]]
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
                      file=io.StringIO())
    console.print(render(model, header))
    return console.export_text()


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

    def start_replay(self, nodes: Sequence[NodeInfo]) -> None:
        self.start_model(TreeModel.from_nodes(nodes))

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

    def start_replay(self, nodes: Sequence[NodeInfo]) -> None:
        self.start_model(TreeModel.from_nodes(nodes))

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


_MOVED = {name: "bt_gasket.ticklog" for name in
          ("LOG_VERSION", "JsonlLog", "Log", "read_log", "replay", "to_json")}
_MOVED.update({name: "bt_gasket.events" for name in ("kind_of", "walk")})


def __getattr__(name: str) -> Any:
    """The tick log and replay moved to bt_gasket.ticklog; the old path warns for a release."""
    if name in _MOVED:
        import importlib

        warnings.warn(f"bt_gasket.view.{name} moved to {_MOVED[name]}.{name}",
                      DeprecationWarning, stacklevel=2)
        return getattr(importlib.import_module(_MOVED[name]), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
