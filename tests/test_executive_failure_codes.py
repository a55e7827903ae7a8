"""Failure codes are one enum: a typo in `failure_is` is a load error, every writer's code is
listed, and the codes keep their plain strings in tree files and logs."""

from __future__ import annotations

import inspect

import py_trees
import pytest

import bt_gasket.perception.errors as perception_errors
from bt_gasket import blackboard as bb
from bt_gasket.blackboard import FailureCode
from bt_gasket.errors import TreeError
from bt_gasket.skill import Skill
from bt_gasket.tree import load_tree_string


@pytest.mark.parametrize(("code", "hint"), [
    ("misalinged", "did you mean misaligned?"),
    ("[misaligned, of_centre]", "did you mean off_centre?"),
])
def test_a_misspelt_code_is_a_load_error_at_its_line_and_column(code: str, hint: str) -> None:
    text = f"root:\n  selector:\n    children:\n      - failure_is: {{code: {code}}}\n"
    with pytest.raises(TreeError) as info:
        load_tree_string(text, file="codes.yaml")
    message = str(info.value)
    assert message.startswith("codes.yaml:4:28: failure_is: code: unknown failure code")
    assert hint in message and "allowed: exception, backend" in message
    assert "Value error" not in message


def test_failure_is_matches_the_enum_by_its_string() -> None:
    root = load_tree_string("root:\n  failure_is: {code: [misaligned, off_centre]}\n")
    py_trees.blackboard.Blackboard.set(bb.LAST_FAILURE, bb.Failure(
        skill="check", reason="on a lip", code="off_centre"))
    for _ in root.tick():
        pass
    assert root.status.name == "SUCCESS"
    assert root.params.code == [FailureCode.MISALIGNED, FailureCode.OFF_CENTRE]


def test_every_perception_error_code_is_a_failure_code() -> None:
    codes = {cls.code for _, cls in inspect.getmembers(perception_errors, inspect.isclass)
             if hasattr(cls, "code")}
    assert codes and codes <= {c.value for c in FailureCode}


def test_codes_serialise_as_their_plain_strings() -> None:
    failure = bb.Failure(skill="press", reason="x", code=FailureCode.NOT_SEATED)
    assert failure.model_dump(mode="json")["code"] == "not_seated"
    assert bb.Failure(skill="p", reason="x", code="grasp_missed").code is FailureCode.GRASP_MISSED


class Odd(Skill):
    """Fails with a code of its own making."""

    def update(self) -> py_trees.common.Status:
        return self.fail("odd", code="misalinged")  # type: ignore[arg-type]


def test_a_skill_failing_with_an_unknown_code_is_refused() -> None:
    with pytest.raises(ValueError, match=r"unknown failure code 'misalinged' \(did you mean "
                                         r"misaligned\?\)"):
        Odd(name="odd").update()


def test_docs_trees_lists_every_failure_code() -> None:
    from pathlib import Path

    doc = (Path(__file__).resolve().parent.parent / "docs" / "trees.md").read_text("utf-8")
    table = doc.split("### Failure codes", 1)[1].split("\n## ", 1)[0]
    missing = [c.value for c in FailureCode if c.value and f"`{c.value}`" not in table]
    assert not missing, missing
