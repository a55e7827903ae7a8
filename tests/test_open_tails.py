"""No hopeless tails (issue 16): a plan that cannot go on ends at once with the reason, and the
trial record says how each trial ended."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import py_trees
import pytest
from py_trees.common import Status

from bt_gasket import blackboard as bb
from bt_gasket.geometry.channels import channel_def
from bt_gasket.planning import plan_open
from bt_gasket.tree import load_tree_string
from bt_gasket.trials.records import ResultsFile, TrialRecord


@pytest.fixture(autouse=True)
def clean_blackboard():
    py_trees.blackboard.Blackboard.storage.clear()
    yield
    py_trees.blackboard.Blackboard.storage.clear()


def put(key: str, value: object) -> None:
    py_trees.blackboard.Blackboard.set(key, value)


def scene() -> None:
    spec = channel_def("straight")
    pts = spec.sample(101)
    put(bb.CHANNEL, bb.ChannelEstimate(kind="straight", pose=bb.ChannelPose(x=0, y=0, yaw=0),
                                       centreline=pts, length=spec.length, closed=False,
                                       rim_height=spec.height, endpoints=pts[[0, -1]]))
    far = pts + np.array([0.0, 0.1])  # the gasket lies beside the channel
    put(bb.GASKET, bb.GasketEstimate(centreline=far, endpoints=far[[0, -1]],
                                     length=spec.length))


def test_a_plan_whose_steps_keep_failing_ends_with_the_reason_not_at_the_time_limit() -> None:
    scene()
    plan = plan_open("binary")
    put(bb.PLAN, plan)
    put(bb.LAST_FAILURE, bb.Failure(skill="pick_place", reason="target: PickBlocked: ...",
                                    code=bb.FailureCode.WALL_BLOCKED))
    root = load_tree_string("version: 1\nroot:\n  replan: {max_replans: 0, give_up_after: 2}\n",
                            file="<test>")
    for _ in range(2):  # past the budget: the failing step is dropped, twice
        root.tick_once()
        assert root.status == Status.SUCCESS
    assert py_trees.blackboard.Blackboard.get(bb.PLAN).steps == plan.steps[2:]
    root.tick_once()  # a third: steps are left, but none the recoveries could do
    assert root.status == Status.FAILURE
    failure = py_trees.blackboard.Blackboard.get(bb.LAST_FAILURE)
    assert failure.code == bb.FailureCode.REPLANS_EXHAUSTED
    assert failure.reason.startswith("gave up: 2 steps dropped")
    assert "PickBlocked" in failure.reason  # the fault that started it


def test_a_gasket_walled_in_ends_after_three_re_plans_with_no_step_done() -> None:
    scene()
    plan = plan_open("binary")
    put(bb.PLAN, plan)
    walled = bb.Failure(skill="relay", reason="target: PickBlocked: no pick within 160 mm",
                        code=bb.FailureCode.WALL_BLOCKED)
    put(bb.LAST_FAILURE, walled)
    root = load_tree_string("version: 1\nroot:\n  replan: {}\n", file="<test>")
    root.tick_once()
    root.tick_once()
    assert root.status == Status.SUCCESS  # two re-plans: the failing steps deferred
    # a step finished in between: the count starts again
    now = py_trees.blackboard.Blackboard.get(bb.PLAN)
    put(bb.PLAN, now.model_copy(update={"cursor": now.cursor + 1}))
    put(bb.LAST_FAILURE, walled)
    root.tick_once()
    root.tick_once()
    assert root.status == Status.SUCCESS
    put(bb.LAST_FAILURE, walled)
    root.tick_once()  # the third in a row with no step done
    assert root.status == Status.FAILURE
    failure = py_trees.blackboard.Blackboard.get(bb.LAST_FAILURE)
    assert failure.code == bb.FailureCode.REPLANS_EXHAUSTED
    assert failure.reason.startswith("gave up: the gasket lies against the wall"), failure
    assert "PickBlocked" in failure.reason
    record_ = record("FAILURE", f"replan: {failure.reason}")
    assert record_.end_reason == "gave_up"


def test_a_failure_that_is_not_the_wall_does_not_count_as_walled_in() -> None:
    scene()
    put(bb.PLAN, plan_open("binary"))
    root = load_tree_string("version: 1\nroot:\n  replan: {}\n", file="<test>")
    for code in ("wall_blocked", "wall_blocked", "grasp_missed", "wall_blocked",
                 "wall_blocked"):
        put(bb.LAST_FAILURE, bb.Failure(skill="x", reason="why", code=code))
        root.tick_once()
        assert root.status == Status.SUCCESS, code


def record(status: str, reason: str | None, **extra: object) -> TrialRecord:
    return TrialRecord(key=f"t/straight/{status}", fingerprint="f", tree="t", tree_path="t.yaml",
                       channel="straight", seed=1, time_limit=600, period=0.02, status=status,
                       reason=reason, **extra)


@pytest.mark.parametrize(("status", "reason", "end"), [
    ("SUCCESS", None, "assembled"),
    ("FAILURE", "check_assembled: gasket in the channel along 40 % of it", "not_assembled"),
    ("FAILURE", "replan: gave up: 6 steps dropped after 6 re-plans", "gave_up"),
    ("TIMEOUT", "time limit 600 s reached", "time_limit"),
    ("FAILURE", "perceive: no channel in view", "failed"),
    ("CRASH", "watchdog: no answer", "crash"),
])
def test_the_record_says_how_the_trial_ended(tmp_path: Path, status: str, reason: str | None,
                                             end: str) -> None:
    store = ResultsFile(tmp_path)
    store.append(record(status, reason))
    (back,) = store.load()
    assert back.end_reason == end
    # a record that says it itself keeps its word
    assert record(status, reason, end_reason="replanned").end_reason == "replanned"
