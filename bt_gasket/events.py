"""What a run tells its observers: tick frames, status changes, the result, and its counters.

The executive produces these and the views, the tick log and the counters consume them; none
of those imports the others, so a new observer (a metrics exporter, a trial recorder) needs
only this module. The counters are observers too: `RunCounters` counts retries, recoveries,
timeouts and skill runs, `PlanProgress` reads how far /plan got, and both fill
`RunResult.counters` at the end, before any other observer sees the result.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol

import py_trees
from py_trees.behaviour import Behaviour

from bt_gasket import blackboard as bb

__all__ = [
    "NodeInfo",
    "Observer",
    "PlanProgress",
    "ReplayObserver",
    "RunCounters",
    "RunResult",
    "StatusChange",
    "TickFrame",
    "default_counters",
    "describe",
    "kind_of",
    "walk",
]


@dataclass
class RunResult:
    """How a run ended, how long it took, and what the backend and the tree report."""

    status: str  # SUCCESS | FAILURE | TIMEOUT | INTERRUPTED
    reason: str
    ticks: int
    backend_time: float
    wall_time: float
    summary: dict[str, Any] = field(default_factory=dict)
    counters: dict[str, int] = field(default_factory=dict)

    @property
    def exit_code(self) -> int:
        return {"SUCCESS": 0, "INTERRUPTED": 130}.get(self.status, 1)


@dataclass(frozen=True)
class StatusChange:
    """A node's new status or feedback; `changed` is false when only the feedback changed."""

    node: int  # index in walk(root) order
    status: str
    feedback: str
    changed: bool = True


@dataclass
class TickFrame:
    """What happened in one tick, as observers see it."""

    tick: int
    time: float  # backend time since the run started, s
    wall: float  # wall time since the run started, s
    changes: list[StatusChange]
    writes: list[tuple[str, str, Any]]  # (key, writer, value)
    halted: bool = False  # the resets of the shut-down after the last tick
    # (node, status) of every yield that ended a node's run during the tick, once per yield
    # (a node recovered and re-run in one tick appears twice though its status did not
    # change); for the counters, not logged
    finished: list[tuple[int, str]] = field(default_factory=list)


@dataclass(frozen=True)
class NodeInfo:
    """A node as observers and the tick log name it: its place in the tree and its kind."""

    depth: int
    parent: int  # index of the parent in walk order; -1 for the root
    name: str
    kind: str


class Observer(Protocol):
    """The live view, the line printer, the JSONL log and the counters all implement this."""

    def start(self, root: Behaviour, nodes: Sequence[Behaviour]) -> None: ...

    def tick(self, frame: TickFrame) -> None: ...

    def end(self, result: RunResult) -> None: ...


class ReplayObserver(Protocol):
    """An observer that can also follow a logged run, which has node descriptions, no root."""

    def start_replay(self, nodes: Sequence[NodeInfo]) -> None: ...

    def tick(self, frame: TickFrame) -> None: ...

    def end(self, result: RunResult) -> None: ...


def walk(root: Behaviour) -> Iterator[tuple[int, Behaviour]]:
    """(depth, node) in display order: a node, then its children."""
    stack: list[tuple[int, Behaviour]] = [(0, root)]
    while stack:
        depth, node = stack.pop()
        yield depth, node
        stack.extend((depth + 1, c) for c in reversed(node.children))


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


def describe(root: Behaviour) -> list[NodeInfo]:
    """Every node of the tree in walk order, with its parent's index and its kind."""
    infos: list[NodeInfo] = []
    index: dict[int, int] = {}
    for depth, node in walk(root):
        parent = index.get(id(node.parent), -1) if node.parent is not None else -1
        index[id(node)] = len(infos)
        infos.append(NodeInfo(depth, parent, node.name, kind_of(node)))
    return infos


class RunCounters:
    """Retries, recoveries and timeouts (the nodes' own counts) and skill runs and failures."""

    def __init__(self) -> None:
        self.nodes: list[Behaviour] = []
        self.skills: set[int] = set()
        self.skill_runs = 0
        self.skill_failures = 0

    def start(self, root: Behaviour, nodes: Sequence[Behaviour]) -> None:
        from bt_gasket.skill import Skill

        self.nodes = list(nodes)
        self.skills = {i for i, n in enumerate(self.nodes) if isinstance(n, Skill)}
        self.skill_runs = self.skill_failures = 0

    def tick(self, frame: TickFrame) -> None:
        skills = self.skills
        for i, status in frame.finished:
            if i in skills:
                self.skill_runs += 1
                self.skill_failures += status == "FAILURE"

    def end(self, result: RunResult) -> None:
        counters = {"retries": 0, "recoveries": 0, "timeouts": 0,
                    "skill_runs": self.skill_runs, "skill_failures": self.skill_failures}
        for node in self.nodes:
            name = getattr(node, "COUNTER", "")
            if name:
                counters[name] = counters.get(name, 0) + int(getattr(node, "used", 0))
        result.counters.update(counters)


class PlanProgress:
    """plan_steps_done and plan_steps, when the run left an /plan on the blackboard."""

    def start(self, root: Behaviour, nodes: Sequence[Behaviour]) -> None:
        pass

    def tick(self, frame: TickFrame) -> None:
        pass

    def end(self, result: RunResult) -> None:
        plan = py_trees.blackboard.Blackboard.storage.get(bb.PLAN)
        if isinstance(plan, bb.InsertionPlan):
            result.counters["plan_steps_done"] = plan.cursor
            result.counters["plan_steps"] = len(plan.steps)


def default_counters() -> list[Observer]:
    """The counters every run reports, in the order they fill `RunResult.counters`."""
    return [RunCounters(), PlanProgress()]
