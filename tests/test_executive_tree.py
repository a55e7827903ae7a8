"""The tree language through `load_tree_string`: every composite and decorator, tick by tick.

Leaves are `Scripted` behaviours loaded by dotted path from this module (the custom-behaviour
path users take); each returns the statuses of its script in turn, then its last one.
"""

from __future__ import annotations

import textwrap
from typing import ClassVar

import py_trees
import pytest
from conftest import make_fake
from py_trees.common import Status
from pydantic import BaseModel, ConfigDict, Field

from bt_gasket.events import walk
from bt_gasket.executive import run_tree
from bt_gasket.skill import Skill
from bt_gasket.tree import load_tree, load_tree_string
from bt_gasket.tree.registry import build_registry, skill_name_of, snake_case

HERE = __name__  # this module's import name, for dotted paths in the YAML below


class Scripted(py_trees.behaviour.Behaviour):
    """Returns its script's statuses one per update, then the last one forever."""

    def __init__(self, name: str = "scripted", script: tuple[str, ...] = ("SUCCESS",)) -> None:
        super().__init__(name=name)
        self.script = [Status[s] for s in script]
        self.updates = 0
        self.initialisations = 0
        self.terminations: list[str] = []

    def initialise(self) -> None:
        self.initialisations += 1

    def update(self) -> Status:
        status = self.script[min(self.updates, len(self.script) - 1)]
        self.updates += 1
        return status

    def terminate(self, new_status: Status) -> None:
        self.terminations.append(new_status.name)


class ProbeParams(BaseModel):
    model_config = ConfigDict(extra="forbid")
    level: float = Field(1.0, ge=0.0, description="value written to /probe")
    tag: str = ""


class Probe(Skill):
    """Write params.level to /probe and succeed."""

    Params = ProbeParams
    READS: ClassVar = {"/channel": "read when present"}
    WRITES: ClassVar = {"/probe": "the level"}

    def update(self) -> Status:
        self.write("/probe", self.params.level)
        return Status.SUCCESS


def leaf(name: str, *script: str) -> str:
    return f"{HERE}:Scripted: {{name: {name}, script: [{', '.join(script)}]}}"


def build(yaml_text: str) -> py_trees.behaviour.Behaviour:
    return load_tree_string(textwrap.dedent(yaml_text), file="test.yaml",
                            trust=[HERE, "test_executive_run"])


def nodes_by_name(root: py_trees.behaviour.Behaviour) -> dict[str, py_trees.behaviour.Behaviour]:
    return {node.name: node for _, node in walk(root)}


def tick(root: py_trees.behaviour.Behaviour, times: int) -> list[str]:
    statuses = []
    for _ in range(times):
        for _node in root.tick():
            pass
        statuses.append(root.status.name)
    return statuses


def composite(kind: str, children: list[str], **settings: object) -> str:
    extra = "".join(f"{k}: {v}, " for k, v in settings.items())
    return f"root: {{{kind}: {{{extra}children: [{{{'}, {'.join(children)}}}]}}}}"


# --- composites --------------------------------------------------------------------------


def test_sequence_with_memory_resumes_at_the_running_child() -> None:
    root = build(composite("sequence", [leaf("a", "RUNNING", "SUCCESS"),
                                        leaf("b", "RUNNING", "SUCCESS")]))
    assert tick(root, 3) == ["RUNNING", "RUNNING", "SUCCESS"]
    assert nodes_by_name(root)["a"].updates == 2  # not re-ticked once it succeeded


def test_reactive_sequence_rechecks_and_preempts() -> None:
    root = build(composite("reactive_sequence", [leaf("check", "SUCCESS", "FAILURE"),
                                                 leaf("act", "RUNNING")]))
    assert tick(root, 2) == ["RUNNING", "FAILURE"]
    n = nodes_by_name(root)
    assert n["check"].updates == 2
    assert n["act"].terminations == ["INVALID"]


def test_sequence_memory_false_is_reactive() -> None:
    root = build(composite("sequence", [leaf("a", "SUCCESS"), leaf("b", "RUNNING", "SUCCESS")],
                           memory="false"))
    assert tick(root, 2) == ["RUNNING", "SUCCESS"]
    assert nodes_by_name(root)["a"].updates == 2


@pytest.mark.parametrize("kind", ["selector", "fallback"])
def test_selector_succeeds_at_the_first_success(kind: str) -> None:
    root = build(composite(kind, [leaf("a", "FAILURE"), leaf("b", "RUNNING", "SUCCESS"),
                                  leaf("c", "SUCCESS")]))
    assert tick(root, 2) == ["RUNNING", "SUCCESS"]
    n = nodes_by_name(root)
    assert n["a"].updates == 1  # memory: the failed child is not retried while b runs
    assert n["c"].updates == 0


@pytest.mark.parametrize("kind", ["reactive_selector", "reactive_fallback"])
def test_reactive_selector_lets_a_higher_priority_preempt(kind: str) -> None:
    root = build(composite(kind, [leaf("urgent", "FAILURE", "SUCCESS"), leaf("work", "RUNNING")]))
    assert tick(root, 2) == ["RUNNING", "SUCCESS"]
    assert nodes_by_name(root)["work"].terminations == ["INVALID"]


def test_selector_fails_when_every_child_fails() -> None:
    root = build(composite("selector", [leaf("a", "FAILURE"), leaf("b", "FAILURE")]))
    assert tick(root, 1) == ["FAILURE"]


@pytest.mark.parametrize(("policy", "a", "b", "expected"), [
    ("success_on_all", ("SUCCESS",), ("RUNNING", "SUCCESS"), ["RUNNING", "SUCCESS"]),
    ("success_on_one", ("RUNNING",), ("RUNNING", "SUCCESS"), ["RUNNING", "SUCCESS"]),
    ("success_on_all", ("RUNNING", "FAILURE"), ("RUNNING",), ["RUNNING", "FAILURE"]),
])
def test_parallel_policies(policy: str, a: tuple[str, ...], b: tuple[str, ...],
                           expected: list[str]) -> None:
    root = build(composite("parallel", [leaf("a", *a), leaf("b", *b)], policy=policy))
    assert tick(root, len(expected)) == expected


def test_parallel_success_on_selected_by_name_and_index() -> None:
    for selected in ("[b]", "[1]"):
        root = build(composite("parallel", [leaf("a", "RUNNING"), leaf("b", "RUNNING", "SUCCESS")],
                               policy="success_on_selected", selected=selected))
        assert tick(root, 2) == ["RUNNING", "SUCCESS"]
        assert nodes_by_name(root)["a"].terminations == ["INVALID"]


# --- decorators --------------------------------------------------------------------------


def decorated(kind: str, child: str, **settings: object) -> str:
    extra = "".join(f"{k}: {v}, " for k, v in settings.items())
    return f"root: {{{kind}: {{{extra}child: {{{child}}}}}}}"


@pytest.mark.parametrize(("script", "expected"), [
    (("FAILURE", "FAILURE", "SUCCESS"), ["RUNNING", "RUNNING", "SUCCESS"]),
    (("FAILURE",), ["RUNNING", "RUNNING", "FAILURE"]),
])
def test_retry_counts_attempts_in_all(script: tuple[str, ...], expected: list[str]) -> None:
    root = build(decorated("retry", leaf("x", *script), num_failures=3))
    assert tick(root, 3) == expected


def test_repeat_until_num_success() -> None:
    root = build(decorated("repeat", leaf("x", "SUCCESS"), num_success=2))
    assert tick(root, 2) == ["RUNNING", "SUCCESS"]
    root = build(decorated("repeat", leaf("x", "SUCCESS", "FAILURE"), num_success=3))
    assert tick(root, 2) == ["RUNNING", "FAILURE"]


def test_one_shot_runs_its_child_once() -> None:
    root = build(decorated("one_shot", leaf("x", "FAILURE", "SUCCESS", "FAILURE")))
    assert tick(root, 3) == ["FAILURE", "SUCCESS", "SUCCESS"]
    assert nodes_by_name(root)["x"].updates == 2


def test_one_shot_on_completion_keeps_a_failure() -> None:
    root = build(decorated("one_shot", leaf("x", "FAILURE", "SUCCESS"), policy="on_completion"))
    assert tick(root, 2) == ["FAILURE", "FAILURE"]


def test_condition_waits_for_the_status() -> None:
    root = build(decorated("condition", leaf("x", "SUCCESS", "FAILURE"), status="failure"))
    assert tick(root, 2) == ["RUNNING", "SUCCESS"]


@pytest.mark.parametrize(("kind", "child", "expected"), [
    ("inverter", "SUCCESS", "FAILURE"),
    ("inverter", "FAILURE", "SUCCESS"),
    ("failure_is_success", "FAILURE", "SUCCESS"),
    ("failure_is_running", "FAILURE", "RUNNING"),
    ("running_is_failure", "RUNNING", "FAILURE"),
    ("running_is_success", "RUNNING", "SUCCESS"),
    ("success_is_failure", "SUCCESS", "FAILURE"),
    ("success_is_running", "SUCCESS", "RUNNING"),
    ("pass_through", "FAILURE", "FAILURE"),
    ("pass_through", "RUNNING", "RUNNING"),
])
def test_status_rewrites(kind: str, child: str, expected: str) -> None:
    assert tick(build(decorated(kind, leaf("x", child))), 1) == [expected]


def test_eternal_guard_halts_its_child_when_the_condition_fails() -> None:
    root = build(f"""
        root:
          eternal_guard:
            condition: {{{leaf("ok", "SUCCESS", "SUCCESS", "FAILURE")}}}
            child: {{{leaf("work", "RUNNING")}}}
        """)
    assert tick(root, 3) == ["RUNNING", "RUNNING", "FAILURE"]
    n = nodes_by_name(root)
    assert n["work"].updates == 2
    assert n["work"].terminations == ["INVALID"]


def test_timeout_counts_backend_time_not_wall_time() -> None:
    root = build(decorated("timeout", leaf("slow", "RUNNING"), duration=0.05))
    backend = make_fake()
    result = run_tree(root, backend, period=0.02, time_limit=10.0)
    # ticks at t = 0, 0.02, 0.04 are within 0.05 s; the tick at t = 0.06 times out
    assert result.status == "FAILURE"
    assert result.ticks == 4
    assert result.backend_time == pytest.approx(0.06)
    assert "timed out" in result.reason
    assert result.counters["timeouts"] == 1
    assert nodes_by_name(root)["slow"].terminations[-1] == "INVALID"
    assert py_trees.blackboard.Blackboard.storage["/last_failure"].code == "timeout"


# --- RecoveryNode (Nav2) -----------------------------------------------------------------


def recovery(action: tuple[str, ...], fix: tuple[str, ...], retries: int = 1) -> str:
    return (f"root: {{recovery: {{number_of_retries: {retries}, children: "
            f"[{{{leaf('action', *action)}}}, {{{leaf('fix', *fix)}}}]}}}}")


def test_recovery_succeeds_with_the_action_and_never_runs_the_recovery() -> None:
    root = build(recovery(("SUCCESS",), ("SUCCESS",)))
    assert tick(root, 1) == ["SUCCESS"]
    assert nodes_by_name(root)["fix"].updates == 0


def test_recovery_runs_the_recovery_then_the_action_again() -> None:
    root = build(recovery(("FAILURE", "SUCCESS"), ("SUCCESS",)))
    assert tick(root, 1) == ["SUCCESS"]
    n = nodes_by_name(root)
    assert (n["action"].updates, n["fix"].updates) == (2, 1)


def test_recovery_fails_once_its_retries_are_used() -> None:
    root = build(recovery(("FAILURE",), ("SUCCESS",), retries=2))
    assert tick(root, 1) == ["FAILURE"]
    n = nodes_by_name(root)
    assert (n["action"].updates, n["fix"].updates) == (3, 2)


def test_recovery_fails_when_the_recovery_fails() -> None:
    root = build(recovery(("FAILURE",), ("FAILURE",), retries=5))
    assert tick(root, 1) == ["FAILURE"]
    assert nodes_by_name(root)["action"].updates == 1


def test_recovery_across_ticks_with_running_children() -> None:
    root = build(recovery(("RUNNING", "FAILURE", "SUCCESS"), ("RUNNING", "SUCCESS")))
    assert tick(root, 3) == ["RUNNING", "RUNNING", "SUCCESS"]


def test_recovery_count_restarts_after_a_success() -> None:
    root = build(recovery(("FAILURE", "SUCCESS", "FAILURE", "SUCCESS"), ("SUCCESS",)))
    assert tick(root, 2) == ["SUCCESS", "SUCCESS"]


def test_recovery_needs_exactly_two_children() -> None:
    with pytest.raises(Exception, match="exactly 2 child"):
        build(f"root: {{recovery: {{children: [{{{leaf('a', 'SUCCESS')}}}]}}}}")


# --- RoundRobin (Nav2) -------------------------------------------------------------------


def round_robin(scripts: list[tuple[str, ...]], wrap: bool = False) -> py_trees.behaviour.Behaviour:
    children = [leaf(chr(ord("a") + i), *s) for i, s in enumerate(scripts)]
    return build(composite("round_robin", children, wrap_around=str(wrap).lower()))


def updates(root: py_trees.behaviour.Behaviour) -> list[int]:
    n = nodes_by_name(root)
    return [n[k].updates for k in ("a", "b", "c")]


def test_round_robin_moves_on_after_each_success_and_fails_after_the_last() -> None:
    root = round_robin([("SUCCESS",)] * 3)
    assert tick(root, 1) == ["SUCCESS"] and updates(root) == [1, 0, 0]
    assert tick(root, 2) == ["SUCCESS", "SUCCESS"] and updates(root) == [1, 1, 1]
    assert tick(root, 1) == ["FAILURE"] and updates(root) == [1, 1, 1]  # no wrap-around
    assert tick(root, 1) == ["SUCCESS"] and updates(root) == [2, 1, 1]  # starts over


def test_round_robin_with_wrap_around_goes_back_to_the_first_child() -> None:
    root = round_robin([("SUCCESS",)] * 3, wrap=True)
    assert tick(root, 4) == ["SUCCESS"] * 4
    assert updates(root) == [2, 1, 1]


def test_round_robin_passes_a_failure_to_the_next_child_in_the_same_tick() -> None:
    root = round_robin([("FAILURE",), ("SUCCESS",), ("SUCCESS",)])
    assert tick(root, 1) == ["SUCCESS"] and updates(root) == [1, 1, 0]
    assert tick(root, 1) == ["SUCCESS"] and updates(root) == [1, 1, 1]


def test_round_robin_fails_when_every_child_fails() -> None:
    root = round_robin([("SUCCESS", "FAILURE"), ("FAILURE",), ("FAILURE",)], wrap=True)
    assert tick(root, 1) == ["SUCCESS"]
    assert tick(root, 1) == ["FAILURE"]
    assert updates(root) == [2, 1, 1]  # b, c, then a again (wrapped), all failed


def test_round_robin_counts_failures_across_ticks_when_children_run() -> None:
    # Nav2 keeps its failure count across ticks: children that run before failing must not
    # make a wrapping RoundRobin loop for ever.
    root = round_robin([("RUNNING", "FAILURE")] * 3, wrap=True)
    assert tick(root, 4) == ["RUNNING", "RUNNING", "RUNNING", "FAILURE"]
    assert updates(root) == [2, 2, 2]


def test_round_robin_halted_while_running_starts_over() -> None:
    root = round_robin([("SUCCESS",), ("RUNNING",), ("SUCCESS",)])
    assert tick(root, 2) == ["SUCCESS", "RUNNING"]
    root.stop(Status.INVALID)
    assert tick(root, 1) == ["SUCCESS"] and updates(root) == [2, 1, 0]


# --- subtrees, includes, defaults, remapping, registry -----------------------------------


def test_subtree_params_are_substituted_whole_value() -> None:
    root = build(f"""
        version: 1
        subtrees:
          probe_twice:
            params: {{level: 0.5, label: first}}
            tree:
              sequence:
                children:
                  - {HERE}:Probe: {{name: $label, level: $level}}
                  - {HERE}:Probe: {{name: literal, tag: $$level}}
        root:
          sequence:
            children:
              - probe_twice: {{level: 2}}
              - probe_twice: {{name: custom, label: second}}
        """)
    n = nodes_by_name(root)
    assert n["first"].params.level == 2.0
    assert n["second"].params.level == 0.5
    assert n["literal"].params.tag == "$level"
    assert [c.name for c in root.children] == ["probe_twice", "custom"]


def test_defaults_apply_per_skill_type_and_node_params_win(tmp_path) -> None:
    (tmp_path / "lib.yaml").write_text(textwrap.dedent(f"""
        defaults:
          {HERE}:Probe: {{level: 7}}
        subtrees:
          lib_probe:
            {HERE}:Probe: {{name: from_lib}}
        """))
    (tmp_path / "main.yaml").write_text(textwrap.dedent(f"""
        include: [lib.yaml]
        defaults:
          {HERE}:Probe: {{tag: main}}
        root:
          sequence:
            children:
              - {HERE}:Probe: {{name: own, level: 3}}
              - {HERE}:Probe: {{name: defaulted}}
              - lib_probe: {{}}
        """))
    n = nodes_by_name(load_tree(tmp_path / "main.yaml", trust=[HERE]))
    assert (n["own"].params.level, n["own"].params.tag) == (3.0, "main")
    assert (n["defaulted"].params.level, n["defaulted"].params.tag) == (1.0, "main")
    assert (n["from_lib"].params.level, n["from_lib"].params.tag) == (7.0, "main")


def test_remap_redirects_a_skill_write() -> None:
    root = build(f"""
        root:
          sequence:
            children:
              - {HERE}:Probe: {{level: 4, remap: {{/probe: /probe_b}}}}
        """)
    result = run_tree(root, make_fake())
    assert result.status == "SUCCESS"
    storage = py_trees.blackboard.Blackboard.storage
    assert storage["/probe_b"] == 4.0
    assert "/probe" not in storage


def test_bare_string_node_and_null_settings() -> None:
    root = build(f"root: {{sequence: {{children: [{HERE}:Probe, {{{HERE}:Probe: }}]}}}}")
    assert [c.name for c in root.children] == ["probe", "probe"]


def test_snake_case_and_skill_names() -> None:
    assert snake_case("PickPlace") == "pick_place"
    assert snake_case("HTTPPing") == "http_ping"
    assert skill_name_of(Probe) == "probe"


def test_the_shipped_registry_has_unique_names_that_load_as_tags() -> None:
    registry = build_registry()
    assert not [e for e in registry.errors if "used twice" in e]
    for name, cls in registry.skills.items():
        assert skill_name_of(cls) == name
        assert issubclass(cls, Skill)


def test_entry_point_skills_are_registered(tmp_path, monkeypatch) -> None:
    dist = tmp_path / "probe_plugin-0.1.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: probe-plugin\nVersion: 0.1\n")
    (dist / "entry_points.txt").write_text(f"[bt_gasket.skills]\nprobe = {HERE}:Probe\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    registry = build_registry()
    assert registry.skills["probe"] is Probe
    assert "entry point probe" in registry.origins["probe"]


def test_plain_behaviours_take_enum_arguments_by_name() -> None:
    root = build("root: {py_trees.behaviours:StatusQueue: {name: q, queue: [running, SUCCESS], "
                 "eventually: FAILURE}}")
    assert tick(root, 3) == ["RUNNING", "SUCCESS", "FAILURE"]
    with pytest.raises(Exception, match=r"unknown Status 'sucess' \(did you mean SUCCESS\?\)"):
        build("root: {py_trees.behaviours:StatusQueue: {queue: [sucess], eventually: ~}}")


def test_includes_are_relative_to_their_file_and_read_once(tmp_path) -> None:
    (tmp_path / "lib").mkdir()
    (tmp_path / "lib" / "base.yaml").write_text(f"subtrees:\n  probe3: {{{HERE}:Probe: "
                                                "{level: 3}}\n")
    (tmp_path / "lib" / "left.yaml").write_text("include: [base.yaml]\nsubtrees:\n"
                                                "  left: {probe3: {name: from left}}\n")
    (tmp_path / "lib" / "right.yaml").write_text("include: base.yaml\nsubtrees:\n"
                                                 "  right: {probe3: {name: from right}}\n")
    (tmp_path / "main.yaml").write_text("include: [lib/left.yaml, lib/right.yaml]\n"
                                        "root: {sequence: {children: [left, right]}}\n")
    n = nodes_by_name(load_tree(tmp_path / "main.yaml", trust=[HERE]))
    assert n["from left"].params.level == n["from right"].params.level == 3.0
