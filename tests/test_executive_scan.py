"""The executive reports every status change, the resets a parent makes outside a node's
own tick included: after each tick an observer that applies the frame's changes holds the
status of every node, whichever way it changed (the scan reads only the nodes stopped since
the last tick, so this checks that nothing else changes a status unseen)."""

from __future__ import annotations

from collections.abc import Sequence

import py_trees
from conftest import make_fake
from py_trees.behaviour import Behaviour
from py_trees.common import ParallelPolicy, Status

from bt_gasket.events import RunResult, TickFrame
from bt_gasket.executive import run_tree


class Scripted(Behaviour):
    """Returns its script's statuses one per update, then the last one forever."""

    def __init__(self, name: str, *script: str) -> None:
        super().__init__(name=name)
        self.script = [Status[s] for s in script]
        self.updates = 0

    def update(self) -> Status:
        status = self.script[min(self.updates, len(self.script) - 1)]
        self.updates += 1
        return status


class Mirror:
    """The tree's statuses as the frames tell them, checked against the tree each tick."""

    def start(self, root: Behaviour, nodes: Sequence[Behaviour]) -> None:
        self.nodes = list(nodes)
        self.told = ["INVALID"] * len(self.nodes)
        self.wrong: list[tuple[int, str, str, str]] = []
        self.resets = 0

    def tick(self, frame: TickFrame) -> None:
        for change in frame.changes:
            self.resets += change.status == "INVALID"
            self.told[change.node] = change.status
        for i, node in enumerate(self.nodes):
            if node.status.name != self.told[i]:
                self.wrong.append((frame.tick, node.name, node.status.name, self.told[i]))

    def end(self, result: RunResult) -> None:
        pass


def tree() -> Behaviour:
    """Preemption by a reactive selector, a memory sequence halted mid-run, a parallel that
    halts its runners, a retry and a timeout: every way py_trees resets a node."""
    work = py_trees.composites.Sequence("work", memory=True, children=[
        Scripted("a", "RUNNING", "SUCCESS"), Scripted("b", "RUNNING", "RUNNING", "RUNNING")])
    urgent = Scripted("urgent", "FAILURE", "FAILURE", "FAILURE", "SUCCESS", "FAILURE",
                      "FAILURE", "FAILURE", "FAILURE", "SUCCESS")
    reactive = py_trees.composites.Selector("reactive", memory=False, children=[urgent, work])
    both = py_trees.composites.Parallel("both", policy=ParallelPolicy.SuccessOnOne(), children=[
        Scripted("runs", "RUNNING"), Scripted("ends", "RUNNING", "RUNNING", "SUCCESS")])
    retry = py_trees.decorators.Retry("retry", Scripted("flaky", "FAILURE", "SUCCESS"), 3)
    slow = py_trees.decorators.Timeout("slow", Scripted("forever", "RUNNING"), duration=1e-9)
    never = py_trees.decorators.FailureIsSuccess("never", slow)
    return py_trees.composites.Sequence("root", memory=True,
                                        children=[reactive, both, reactive_again(), retry, never])


def reactive_again() -> Behaviour:
    halted = Scripted("halted", "RUNNING")
    flip = Scripted("flip", "FAILURE", "FAILURE", "SUCCESS")
    return py_trees.composites.Selector("again", memory=False, children=[flip, halted])


def test_every_reset_reaches_the_observers_in_its_tick() -> None:
    mirror = Mirror()
    root = tree()
    result = run_tree(root, make_fake(), view=mirror, time_limit=5.0)
    assert result.status == "SUCCESS", result.reason
    assert mirror.wrong == []
    assert mirror.resets >= 4  # the preempted, the halted and the timed-out were reported
    # the watch on stop() is gone after the run, and the tree runs again as before
    assert not any("stop" in vars(node) for node in mirror.nodes)
    again = Mirror()
    assert run_tree(root, make_fake(), view=again, time_limit=5.0).status == "SUCCESS"
    assert again.wrong == []


def test_a_node_whose_stop_is_replaced_still_has_its_resets_reported() -> None:
    root = tree()
    halted = next(n for n in root.iterate() if n.name == "halted")
    calls: list[Status] = []
    method = halted.stop

    def stop(new_status: Status = Status.INVALID) -> None:
        calls.append(new_status)
        method(new_status)

    vars(halted)["stop"] = stop  # someone else's instance hook: the scan reads every node
    mirror = Mirror()
    assert run_tree(root, make_fake(), view=mirror, time_limit=5.0).status == "SUCCESS"
    assert mirror.wrong == [] and Status.INVALID in calls
    assert vars(halted)["stop"] is stop  # left as it was
