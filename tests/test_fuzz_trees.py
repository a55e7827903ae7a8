"""Fuzz the tree loader and the CLI with hostile documents (issue 19).

Mutated shipped trees, random YAML-ish text, odd bytes, includes that reach out, alias
nests, huge numbers and control characters go through `load_tree_string` and `main()`. Each
must load, or fail with one `FILE:LINE:COL: message` line (exit 2): no traceback, no code of
an untrusted module run, no file outside the tree's folder opened.
"""

from __future__ import annotations

import re
import sys
from pathlib import Path
from typing import ClassVar

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from bt_gasket.cli import main
from bt_gasket.errors import TreeError
from bt_gasket.tree import load_tree_string

ROOT = Path(__file__).resolve().parent.parent
SEEDS = [p.read_text() for p in sorted((ROOT / "trees").glob("*.yaml"))]
SENTINEL = "bt_gasket_fuzz_sentinel"
MESSAGE = re.compile(r"^[^\n]+:\d+:\d+: [^\n]+$")
FUZZ = settings(max_examples=700, deadline=None, derandomize=True,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much,
                                       HealthCheck.function_scoped_fixture])


class Opened:
    """Paths opened while a case runs (an audit hook cannot be removed: it only records)."""

    paths: ClassVar[list[str]] = []
    on: ClassVar[bool] = False

    @classmethod
    def hook(cls, event: str, args: tuple) -> None:
        if cls.on and event == "open" and isinstance(args[0], str | bytes | Path):
            cls.paths.append(str(args[0]))


sys.addaudithook(Opened.hook)


@pytest.fixture(scope="module")
def world(tmp_path_factory):
    """A tree folder (with an include) beside a secret and a sentinel module outside it."""
    top = tmp_path_factory.mktemp("fuzz")
    trees = top / "trees"
    trees.mkdir()
    (trees / "lib.yaml").write_text("subtrees:\n  ok: {py_trees.behaviours:Success: {}}\n")
    outside = top / "outside"
    outside.mkdir()
    (outside / "secret.yaml").write_text("subtrees: {leak: TOPSECRET}\n")
    (outside / f"{SENTINEL}.py").write_text(
        f"open({str(top / 'RAN')!r}, 'w').write('ran')\n"
        "import py_trees\nclass Leaf(py_trees.behaviours.Success):\n    pass\n")
    sys.path.insert(0, str(outside))
    yield top
    sys.path.remove(str(outside))
    assert not (top / "RAN").exists() and SENTINEL not in sys.modules


HOSTILE = [
    f"{SENTINEL}:Leaf", "os:system", "subprocess:Popen", "builtins:eval", "antigravity:x",
    "include: ../outside/secret.yaml", "include: {outside}/secret.yaml",
    "include: [lib.yaml, ../outside/secret.yaml]", "include: lib.yaml", "&a [*a]",
    "&x [1, 2]", "*x", "<<: *x", "9" * 4400, "1e99999", "-0x" + "f" * 5000, "\x00", "\x1b[2J",
    "\x07", "\u202e", "\ufeff", "'\\0'", '"\\x00"', "!!python/object:os.system", "!!binary x",
    "? [a]\n: b", "2024-02-30", "{", "[", "- -", ": :", "\t", "\r", "%YAML 1.1", "---\n---",
    "ok", "py_trees.behaviours:Success", "sequence: {children: [ok]}",
]


def check_error(exc: TreeError, top: Path) -> None:
    text = str(exc)
    assert MESSAGE.match(text), text
    assert "TOPSECRET" not in text
    assert not re.search(r"[\x00-\x1f\x7f-\x9f]", text), text


def load(text: str, top: Path) -> None:
    """Load text as if it were trees/t.yaml; any TreeError is checked."""
    Opened.paths, Opened.on = [], True
    try:
        load_tree_string(text, file="t.yaml", base=top / "trees")
    except TreeError as exc:
        check_error(exc, top)
    finally:
        Opened.on = False
    outside = str(top / "outside")
    assert not [p for p in Opened.paths if p.startswith(outside) and p.endswith(".yaml")]


def mutate(seed: str, edits: list[tuple[int, str]]) -> str:
    text = seed
    for position, piece in edits:
        at = position % (len(text) + 1)
        text = text[:at] + piece + text[at + len(piece) % 3:]
    return text


@FUZZ
@given(seed=st.sampled_from(SEEDS),
       edits=st.lists(st.tuples(st.integers(0, 10_000),
                                st.one_of(st.sampled_from(HOSTILE), st.text(max_size=6))),
                      min_size=1, max_size=4))
def test_mutated_trees(world, seed, edits) -> None:
    load(mutate(seed, edits).replace("{outside}", str(world / "outside")), world)


@FUZZ
@given(parts=st.lists(st.sampled_from(HOSTILE), min_size=1, max_size=6),
       shape=st.sampled_from(["root: {x}", "root:\n  {x}", "{x}\nroot: ok",
                              "root: {{sequence: {{children: [{x}]}}}}",
                              "subtrees:\n  s: {x}\nroot: s", "root:\n  {x}: {{}}"]))
def test_hostile_pieces_in_tree_shapes(world, parts, shape) -> None:
    text = shape.format(x=" ".join(parts)).replace("{outside}", str(world / "outside"))
    load("include: lib.yaml\n" + text if "include" not in text else text, world)


@settings(max_examples=650, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(data=st.one_of(st.binary(max_size=200),
                      st.lists(st.sampled_from([h.encode("utf-8", "surrogatepass")
                                                for h in HOSTILE] + [b"\xff", b"\xc3", b"\n",
                                                                      b": ", b"root: "]),
                               max_size=8).map(b"".join)))
def test_odd_bytes_through_the_cli(world, capsys, data) -> None:
    path = world / "trees" / "odd.yaml"
    path.write_bytes(data)
    Opened.paths, Opened.on = [], True
    try:
        code = main(["validate", str(path)])
    finally:
        Opened.on = False
    err = capsys.readouterr().err
    assert code in (0, 2), err
    if code == 2:
        assert re.match(rf"^bt-gasket: {re.escape(str(path))}:\d+:\d+: [^\n]+\n$", err), err
        assert "TOPSECRET" not in err and not re.search(r"[\x00-\x09\x0b-\x1f\x7f-\x9f]", err)
    assert "Traceback" not in err
    assert not [p for p in Opened.paths if p.startswith(str(world / "outside"))]
