"""Node substitution by path, through `bt-gasket run --substitute` and `substitute(...)`."""

from __future__ import annotations

import textwrap

import pytest
from conftest import CliBackends, make_fake
from py_trees.behaviour import Behaviour
from py_trees.common import Status
from test_executive_tree import HERE, Scripted

from bt_gasket.cli import main
from bt_gasket.errors import ConfigError
from bt_gasket.events import walk
from bt_gasket.executive import run_tree
from bt_gasket.tree import load_tree_string
from bt_gasket.tree.substitution import StandIn, node_paths, substitute

# press fails; a fallback would never be reached; the slide succeeds
TREE = textwrap.dedent(f"""
    root:
      sequence:
        name: Binary+
        children:
          - {HERE}:Scripted: {{name: perceive}}
          - sequence:
              name: run the plan
              children:
                - sequence:
                    name: step
                    children:
                      - {HERE}:Scripted: {{name: press, script: [FAILURE]}}
                      - {HERE}:Scripted: {{name: slide}}
""")


def tree() -> Behaviour:
    return load_tree_string(TREE, file="sub.yaml", trust=[HERE])


def statuses(root: Behaviour) -> dict[str, str]:
    return {node.name: node.status.name for _, node in walk(root)}


def test_node_paths_join_the_names_from_the_root() -> None:
    paths = [path for path, _ in node_paths(tree())]
    assert "Binary+/run the plan/step/press" in paths and paths[0] == "Binary+"


def test_a_substituted_press_makes_the_run_succeed_through_the_api() -> None:
    assert run_tree(tree(), make_fake()).status == "FAILURE"
    root = substitute(tree(), {"Binary+/run the plan/*/press": "always_success"})
    result = run_tree(root, make_fake())
    assert result.status == "SUCCESS"
    press = next(n for _, n in walk(root) if n.name == "press")
    assert isinstance(press, StandIn)


def test_a_substituted_slide_makes_it_fail_with_the_stand_in_as_reason() -> None:
    root = substitute(tree(), {"*/press": "always_success", "*/slide": "failure_after:2"})
    result = run_tree(root, make_fake())
    assert (result.status, result.ticks) == ("FAILURE", 3)  # RUNNING twice, then FAILURE
    assert result.reason == "slide: stand-in (failure_after:2)"


def test_a_factory_builds_the_replacement_from_the_original() -> None:
    seen: list[str] = []

    def factory(original: Behaviour) -> Behaviour:
        seen.append(original.name)
        return Scripted(name=original.name, script=("RUNNING", "SUCCESS"))

    root = substitute(tree(), {"*/*/*/press": factory})
    assert seen == ["press"]
    result = run_tree(root, make_fake())
    assert (result.status, result.ticks) == ("SUCCESS", 2)


def test_star_matches_across_levels_and_question_mark_one_character() -> None:
    root = substitute(tree(), {"Binary+/*/press": "always_success"})  # two levels down
    assert run_tree(root, make_fake()).status == "SUCCESS"
    root = substitute(tree(), {"Binary+/run the plan/step/pres?": "always_success"})
    assert run_tree(root, make_fake()).status == "SUCCESS"
    with pytest.raises(ConfigError, match="matches no node"):
        substitute(tree(), {"run the plan/*/press": "always_success"})  # not from the root


def test_the_root_itself_can_be_replaced() -> None:
    root = substitute(tree(), {"Binary+": "running"})
    assert isinstance(root, StandIn) and root.name == "Binary+"
    assert run_tree(root, make_fake(), time_limit=0.1).status == "TIMEOUT"


def test_a_node_under_a_decorator_is_replaced() -> None:
    root = load_tree_string(f"root: {{retry: {{num_failures: 2, child: "
                            f"{{{HERE}:Scripted: {{name: grip, script: [FAILURE]}}}}}}}}",
                            trust=[HERE])
    root = substitute(root, {"*/grip": "success_after:1"})
    assert root.decorated.name == "grip" and root.children == [root.decorated]
    assert run_tree(root, make_fake()).status == "SUCCESS"


@pytest.mark.parametrize(("spec", "ticks", "final"), [
    ("always_success", 1, Status.SUCCESS),
    ("always_failure", 1, Status.FAILURE),
    ("success_after:3", 4, Status.SUCCESS),
    ("failure_after:0", 1, Status.FAILURE),
])
def test_stand_ins_run_for_their_ticks_then_return_their_status(spec: str, ticks: int,
                                                                final: Status) -> None:
    root = substitute(tree(), {"Binary+": spec})
    seen = []
    for _ in range(ticks):
        for _node in root.tick():
            pass
        seen.append(root.status)
    assert seen == [Status.RUNNING] * (ticks - 1) + [final]


def test_a_pattern_matching_nothing_or_an_unknown_spec_is_an_error() -> None:
    with pytest.raises(ConfigError, match=r"'\*/pres' matches no node .*did you mean "
                                          r"'Binary\+/run the plan/step/press'"):
        substitute(tree(), {"*/pres": "always_success"})
    with pytest.raises(ConfigError, match=r"unknown stand-in 'always_sucess' \(did you mean "
                                          r"always_success\?\)"):
        substitute(tree(), {"*/press": "always_sucess"})


# --- through the CLI ------------------------------------------------------------------------


@pytest.fixture
def tree_file(tmp_path):
    path = tmp_path / "sub.yaml"
    path.write_text(TREE)
    return path


def test_run_substitute_makes_the_run_succeed(tree_file, capsys, cli_backends: CliBackends):
    assert main(["run", str(tree_file), "--trust", HERE, "--no-live"]) == 1
    assert main(["run", str(tree_file), "--trust", HERE, "--no-live",
                 "--substitute", "Binary+/run the plan/*/press=always_success"]) == 0
    out = capsys.readouterr().out
    assert "SUCCESS:" in out and "press [stand_in] -- stand-in (always_success)" in out


def test_run_substitute_is_repeatable_and_can_make_it_fail(tree_file, capsys,
                                                           cli_backends: CliBackends):
    code = main(["run", str(tree_file), "--trust", HERE, "--no-live",
                 "--substitute", "*/press=always_success",
                 "--substitute", "*/slide=failure_after:1"])
    assert code == 1
    assert "reason: slide: stand-in (failure_after:1)" in capsys.readouterr().out


@pytest.mark.parametrize(("rule", "message"), [
    ("*/pres=always_success", "substitution pattern '*/pres' matches no node"),
    ("*/press=sometimes", "unknown stand-in 'sometimes'"),
    ("*/press", "--substitute takes PATTERN=SPEC"),
])
def test_run_substitute_errors_are_one_line_with_exit_2(tree_file, capsys, rule, message,
                                                        cli_backends: CliBackends):
    assert main(["run", str(tree_file), "--trust", HERE, "--no-live", "--substitute", rule]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1 and "Traceback" not in err
    assert cli_backends.made == []  # refused before any backend started
