"""Malformed trees: one `FILE:LINE:COL: message` line, exit 2, never a traceback.

The property test mutates valid trees (characters, lines, words, indentation) and checks that
loading either succeeds or raises TreeError naming a line of the mutated text.
"""

from __future__ import annotations

import textwrap

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from bt_gasket.cli import main
from bt_gasket.errors import TreeError
from bt_gasket.tree import load_tree_string

P = "test_executive_tree:Probe"
S = "test_executive_tree:Scripted"
TRUST = ["test_executive_tree", "nosuch"]  # the modules the dotted paths below may import

CASES = [
    # (yaml, line, col, fragment of the message)
    ("root: [1, 2", 1, 12, "invalid YAML"),
    ("root:\n  sequence:\n    children:\n  - bad indent", 4, 3, "invalid YAML"),
    ("roots: {sequence: {children: [inverter]}}", 1, 1, "did you mean root?"),
    ("version: 2\nroot: x", 1, 10, "unsupported version 2; allowed: 1"),
    ("version: 1\n", 1, 1, "no `root:`"),
    ("", 1, 1, "empty"),
    ("- a\n- b", 1, 1, "a tree file is a mapping"),
    ("root:\n  sequense: {children: []}", 2, 3, "did you mean sequence?"),
    ("root:\n  sequence: {children: []}", 2, 24, "at least 1 child"),
    ("root:\n  sequence:\n    name: x", 2, 3, "sequence needs `children:`"),
    ("root:\n  retry: {num_failures: 0, child: x}", 2, 25, "num_failures must be >= 1"),
    ("root:\n  retry: {num_failures: two, child: x}", 2, 25, "must be an integer"),
    ("root:\n  timeout: {child: x}", 2, 3, "timeout needs `duration:`"),
    ("root:\n  timeout: {duration: -1, child: x}", 2, 23, "must be > 0"),
    ("root:\n  parallel: {policy: all, children: [x]}", 2, 22, "allowed: success_on_all"),
    ("root:\n  inverter: {child: [a, b]}", 2, 21, "takes one node, not a list"),
    ("root:\n  inverter: {}", 2, 3, "inverter needs `child:`"),
    ("root:\n  recovery: {children: [a]}", 2, 24, "exactly 2"),
    ("root:\n  sequence: {memory: yes please, children: [a]}", 2, 22, "true or false"),
    ("root:\n  sequence: {colour: red, children: [a]}", 2, 14, "setting of sequence"),
    ("root:\n  sequence:\n    children:\n      - a: 1\n        b: 2", 4, 9,
     "exactly one key"),
    (f"root:\n  {P}: {{level: -1}}", 2, 38, "greater than or equal to 0"),
    (f"root:\n  {P}: {{levle: 1}}", 2, 31, "did you mean level?"),
    (f"root:\n  {P}: {{remap: {{/nope: /x}}}}", 2, 39, "allowed: /channel"),
    (f"root:\n  {P}: {{remap: {{/probe: probe_b}}}}", 2, 47, "must map to a key"),
    (f"root:\n  {P}: [1]", 2, 30, "must be a mapping"),
    ("root:\n  nosuch.module:Thing: {}", 2, 3, "cannot import module 'nosuch.module'"),
    ("root:\n  test_executive_tree:Scriptd: {}", 2, 3, "did you mean Scripted?"),
    (f"root:\n  {S}: {{colour: 1}}", 2, 33, "unexpected keyword argument 'colour'"),
    (f"root:\n  {S}: {{script: [NOPE]}}", 2, 3, "cannot build"),
    ("subtrees:\n  a: {b: {}}\n  b: {a: {}}\nroot: {a: {}}", 3, 7, "subtree cycle: a -> b -> a"),
    ("subtrees:\n  s:\n    params: {k: 1}\n    tree: x\nroot: {s: {k: one}}", 5, 15,
     "must be an integer like its default"),
    ("subtrees:\n  s:\n    params: {k: 1}\n    tree: x\nroot: {s: {q: 1}}", 5, 12,
     "unknown parameter 'q' of subtree s"),
    ("subtrees:\n  s:\n    tree: {inverter: {child: $k}}\nroot: s", 3, 30,
     "unknown parameter '$k' in subtree s"),
    ("root: {inverter: {child: $k}}", 1, 26, "not inside a subtree"),
    ("subtrees:\n  sequence: x\nroot: x", 2, 3, "is a built-in node type"),
    ("subtrees:\n  s: x\n  s: y\nroot: x", 3, 3, "duplicate key 's'"),
    ("include: [missing.yaml]\nroot: x", 1, 11, "included file not found"),
    ("include: 3\nroot: x", 1, 10, "include takes a file name"),
    ("defaults:\n  pres: {x: 1}\nroot: x", 2, 3, "unknown skill 'pres'"),
    (f"defaults:\n  {P}: {{lvl: 1}}\nroot: x", 2, 31, "unknown param 'lvl'"),
    ("a: &x [*x]\nroot: x", 1, 4, "recursive alias"),
    ("root: !!python/object:os.system x", 1, 7, "invalid YAML"),
    ("root:\n  sequence:\n    name: [1]\n    children: [x]", 3, 11, "name must be"),
    (f"root:\n  parallel: {{policy: success_on_selected, children: [{P}]}}", 2, 3,
     "needs `selected:`"),
]


@pytest.mark.parametrize(("text", "line", "col", "fragment"), CASES)
def test_malformed_tree_names_its_place(text: str, line: int, col: int, fragment: str) -> None:
    with pytest.raises(TreeError) as info:
        load_tree_string(text, file="bad.yaml", trust=TRUST)
    error = info.value
    assert fragment in error.message
    assert (error.file, error.line, error.col) == ("bad.yaml", line, col), str(error)
    assert str(error).startswith(f"bad.yaml:{line}:{col}: ")
    assert "\n" not in str(error)


def test_include_cycle_is_reported_where_it_closes(tmp_path) -> None:
    (tmp_path / "a.yaml").write_text("include: [b.yaml]\nroot: x\n")
    (tmp_path / "b.yaml").write_text("version: 1\ninclude:\n  - a.yaml\n")
    code = main(["validate", str(tmp_path / "a.yaml")])
    assert code == 2
    with pytest.raises(TreeError, match=r"b\.yaml:3:5: include cycle: a\.yaml -> b\.yaml -> a"):
        from bt_gasket.tree import load_tree

        load_tree(tmp_path / "a.yaml")


def test_validate_prints_one_line_and_exits_2(tmp_path, capsys) -> None:
    good = tmp_path / "good.yaml"
    good.write_text(f"root:\n  sequence:\n    children: [{P}, {P}]\n")
    bad = tmp_path / "bad.yaml"
    bad.write_text("root:\n  sequence:\n    children: [{pres: {}}]\n")
    assert main(["validate", str(good), "--trust", "test_executive_tree"]) == 0
    assert "ok (3 nodes)" in capsys.readouterr().out
    assert main(["validate", str(good), str(bad), "--trust", "test_executive_tree"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert f"{bad}:3:17: unknown node type 'pres'" in err
    assert "Traceback" not in err


def test_missing_and_unreadable_files_are_one_line(tmp_path, capsys) -> None:
    assert main(["validate", str(tmp_path / "nope.yaml")]) == 2
    assert main(["validate", str(tmp_path)]) == 2
    (tmp_path / "latin.yaml").write_bytes(b"root: caf\xe9\n")
    assert main(["validate", str(tmp_path / "latin.yaml")]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 3
    assert "no such tree file" in err[0]
    assert "is a directory" in err[1]
    assert "not UTF-8" in err[2]


# --- property test -------------------------------------------------------------------------

VALID = [
    textwrap.dedent(f"""\
        version: 1
        defaults:
          {P}: {{level: 2}}
        subtrees:
          pair:
            params: {{s: 0.5, label: p}}
            tree:
              sequence:
                name: $label
                children:
                  - {P}: {{level: $s}}
                  - retry: {{num_failures: 2, child: {{{P}: {{}}}}}}
        root:
          sequence:
            name: top
            memory: true
            children:
              - pair: {{s: 0.25}}
              - selector:
                  children:
                    - {S}: {{name: a, script: [FAILURE]}}
                    - recovery: {{number_of_retries: 2, children: [{P}, {P}]}}
              - parallel:
                  policy: success_on_selected
                  selected: [b]
                  children:
                    - {S}: {{name: b}}
                    - timeout: {{duration: 1.5, child: {P}}}
              - round_robin: {{wrap_around: true, children: [{P}, {S}]}}
              - eternal_guard: {{condition: {S}, child: {{inverter: {{child: {P}}}}}}}
              - {P}: {{remap: {{/probe: /other}}, tag: x}}
        """),
    textwrap.dedent(f"""\
        root:
          reactive_sequence:
            children:
              - condition: {{status: failure, child: {{{S}: {{script: [FAILURE]}}}}}}
              - repeat: {{num_success: 2, child: {P}}}
              - one_shot: {{policy: on_completion, child: {{failure_is_success: {{child: {P}}}}}}}
              - plan: {{strategy: binary}}
        """),
]

VOCABULARY = ["sequence", "selector", "children", "child", "name", "memory", "retry", "params",
              "num_failures", "recovery", "round_robin", "timeout", "duration", "$s", "$$s",
              "$nope", "pair", "tree", "subtrees", "root", "include", "defaults", "remap",
              "/probe", P, S, "plan", "strategy", "-1", "0", "1e9", "null", "true", "[]", "{}",
              "&a", "*a", "!!str", "~", "'", '"', ":", "- ", "  ", "\t", "#", "|", ">", "%"]
CHARS = ":-[]{},$ \n\t'\"#&*!|>?%@`0123456789abc"


@st.composite
def mutated_trees(draw: st.DrawFn) -> str:
    text = draw(st.sampled_from(VALID))
    for _ in range(draw(st.integers(1, 3))):
        lines = text.split("\n")
        kind = draw(st.integers(0, 6))
        if kind == 0 and text:  # delete a character
            i = draw(st.integers(0, len(text) - 1))
            text = text[:i] + text[i + 1:]
        elif kind == 1:  # insert a character
            i = draw(st.integers(0, len(text)))
            text = text[:i] + draw(st.sampled_from(CHARS)) + text[i:]
        elif kind == 2:  # replace a word
            words = text.replace("\n", " \n ").split(" ")
            i = draw(st.integers(0, len(words) - 1))
            words[i] = draw(st.sampled_from(VOCABULARY))
            text = " ".join(words).replace(" \n ", "\n")
        elif kind == 3:  # delete a line
            del lines[draw(st.integers(0, len(lines) - 1))]
            text = "\n".join(lines)
        elif kind == 4:  # duplicate a line
            i = draw(st.integers(0, len(lines) - 1))
            lines.insert(i, lines[i])
            text = "\n".join(lines)
        elif kind == 5:  # re-indent a line
            i = draw(st.integers(0, len(lines) - 1))
            lines[i] = " " * draw(st.integers(0, 12)) + lines[i].lstrip()
            text = "\n".join(lines)
        else:  # swap two lines
            i, j = draw(st.integers(0, len(lines) - 1)), draw(st.integers(0, len(lines) - 1))
            lines[i], lines[j] = lines[j], lines[i]
            text = "\n".join(lines)
    return text


def test_the_valid_seeds_load() -> None:
    for text in VALID:
        load_tree_string(text, file="seed.yaml", trust=TRUST)


@settings(max_examples=2000, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(mutated_trees())
def test_mutated_trees_never_traceback(text: str) -> None:
    try:
        load_tree_string(text, file="mutant.yaml", trust=TRUST)
    except TreeError as error:
        lines = text.splitlines() or [""]
        assert 1 <= error.line <= len(lines), (str(error), text)
        assert 1 <= error.col <= len(lines[error.line - 1]) + 1, (str(error), text)
        assert str(error).startswith(f"mutant.yaml:{error.line}:{error.col}: ")
        assert "\n" not in error.message
