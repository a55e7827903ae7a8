"""The shipped strategy trees: they load, validate and render through the CLI, and share one
perceive-act-verify structure whatever the strategy."""

from __future__ import annotations

from pathlib import Path

import pytest

from bt_gasket.cli import main
from bt_gasket.tree import load_tree

TREES = Path(__file__).resolve().parent.parent / "trees"
STRATEGY_TREES = ["unidirectional", "binary", "binary_plus"]
ALL_TREES = sorted(p.name for p in TREES.glob("*.yaml"))


@pytest.mark.parametrize("name", ALL_TREES)
def test_every_tree_file_validates(name: str, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["validate", str(TREES / name)]) == 0


def names(root) -> list[str]:
    return [node.name for node in root.iterate()]


@pytest.mark.parametrize("strategy", STRATEGY_TREES)
def test_strategy_trees_verify_and_recover(strategy: str) -> None:
    root = load_tree(TREES / f"{strategy}.yaml")
    got = names(root)
    for expected in ("plan", "check_seated", "local recovery", "global recovery", "replan",
                     "re-grasp", "nudge", "shift_place"):
        assert expected in got, f"{strategy}: no {expected!r} node"
    plans = [n for n in root.iterate() if type(n).__name__ == "Plan"]
    if strategy == "binary_plus":  # a closed channel gets the corners plan (issue 13)
        assert sorted(p.params.strategy for p in plans) == ["binary_plus", "corners"]
        return
    assert {p.params.strategy for p in plans} == {strategy}
    assert sorted(p.params.corner_guard for p in plans) == [False, True]


@pytest.mark.parametrize("strategy", STRATEGY_TREES)
def test_open_loop_trees_have_no_verification(strategy: str) -> None:
    root = load_tree(TREES / f"{strategy}_open_loop.yaml")
    kinds = {type(n).__name__ for n in root.iterate()}
    assert {"PickPlace", "Press", "Slide", "Plan"} <= kinds
    assert not kinds & {"CheckSeated", "Recovery", "Replan", "Nudge", "ShiftPlace"}
    plan = next(n for n in root.iterate() if type(n).__name__ == "Plan")
    assert plan.params.strategy == strategy and not plan.params.corner_guard


def test_show_draws_the_binary_plus_tree(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["show", str(TREES / "binary_plus.yaml")]) == 0
    out = capsys.readouterr().out
    for label in ("Binary+", "plan for the channel", "run the plan", "global recovery"):
        assert label in out
