"""Issue 19, item 1: a tree file names node types, it does not run code.

A dotted path imports only trusted modules (bt_gasket, py_trees, entry points, --trust, the
trust file beside the tree where the command reads it), and only a Behaviour class is built.
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import pytest

from bt_gasket.cli import main
from bt_gasket.errors import TreeError
from bt_gasket.tree import load_tree, load_tree_string

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture
def sentinel(tmp_path, monkeypatch):
    """A module whose import writes a file: (module name, the file it would write)."""
    name = f"sentinel_{tmp_path.name.replace('-', '_')}"
    marker = tmp_path / "IMPORTED"
    lib = tmp_path / "lib"
    lib.mkdir()
    (lib / f"{name}.py").write_text(
        "from pathlib import Path\n"
        f"Path({str(marker)!r}).write_text('imported')\n"
        "import py_trees\n"
        "class Leaf(py_trees.behaviours.Success):\n"
        "    pass\n"
        "def factory(name='f'):\n"
        "    return Leaf(name)\n")
    monkeypatch.syspath_prepend(str(lib))
    yield name, marker
    sys.modules.pop(name, None)


def tree_file(tmp_path: Path, root: str) -> Path:
    path = tmp_path / "trees" / "t.yaml"
    path.parent.mkdir(exist_ok=True)
    path.write_text(f"version: 1\nroot:\n  {root}\n")
    return path


@pytest.mark.parametrize("command", [["validate"], ["show"], ["show", "--dot"], ["schema"]])
def test_os_system_is_never_called(tmp_path, capsys, command) -> None:
    marker = tmp_path / "PWNED"
    path = tree_file(tmp_path, f"os:system: {{command: 'touch {marker}'}}")
    assert main([*command, str(path)]) == 2
    err = capsys.readouterr().err
    assert "t.yaml:3:3: module 'os' is not trusted" in err and err.count("\n") == 1
    # even trusted, a function is not a node type: refused before anything is called
    assert main([*command, str(path), "--trust", "os"]) == 2
    assert "not a py_trees Behaviour subclass" in capsys.readouterr().err
    assert not marker.exists()


def test_an_untrusted_module_is_not_imported(tmp_path, capsys, sentinel) -> None:
    name, marker = sentinel
    path = tree_file(tmp_path, f"{name}:Leaf: {{}}")
    assert main(["validate", str(path)]) == 2
    assert f"module {name!r} is not trusted" in capsys.readouterr().err
    assert not marker.exists() and name not in sys.modules
    with pytest.raises(TreeError, match="is not trusted"):
        load_tree_string(f"root: {{{name}:Leaf: {{}}}}")
    assert not marker.exists()


def test_trust_on_the_command_line_imports_the_module(tmp_path, capsys, sentinel) -> None:
    name, marker = sentinel
    path = tree_file(tmp_path, f"{name}:Leaf: {{name: mine}}")
    assert main(["validate", str(path), "--trust", name]) == 0
    assert "ok (1 nodes)" in capsys.readouterr().out
    assert marker.exists()


def test_a_function_of_a_trusted_module_is_not_called(tmp_path, sentinel) -> None:
    name, _ = sentinel
    with pytest.raises(TreeError, match="factory is not a py_trees Behaviour subclass"):
        load_tree_string(f"root: {{{name}:factory: {{}}}}", trust=[name])


def test_the_trust_file_beside_the_tree(tmp_path, capsys, sentinel) -> None:
    name, marker = sentinel
    path = tree_file(tmp_path, f"{name}:Leaf: {{}}")
    (path.parent / "bt_gasket_trust.yaml").write_text(f"trusted_modules: [{name}]\n")
    # validate, show and schema read it only when told
    assert main(["validate", str(path)]) == 2
    assert "only with --trust-folder" in capsys.readouterr().err
    assert not marker.exists()
    assert main(["validate", "--trust-folder", str(path)]) == 0
    assert marker.exists()
    # the Python API (and run, trials) read it by default
    assert load_tree(path).name == "Leaf"


def test_a_malformed_trust_file_is_one_located_line(tmp_path, capsys) -> None:
    path = tree_file(tmp_path, "py_trees.behaviours:Success: {}")
    (path.parent / "bt_gasket_trust.yaml").write_text("trusted_modules: [os system]\n")
    assert main(["validate", "--trust-folder", str(path)]) == 2
    assert "bt_gasket_trust.yaml:1:19: trusted_modules entries are module names" in \
        capsys.readouterr().err
    assert main(["validate", "--trust", "no way", str(path)]) == 2
    assert "--trust 'no way': not a module name" in capsys.readouterr().err


def test_py_trees_and_bt_gasket_are_trusted() -> None:
    root = load_tree_string("root: {sequence: {children: [py_trees.behaviours:Success, "
                            "bt_gasket.skills.home:Home]}}")
    assert [type(c).__name__ for c in root.children] == ["Success", "Home"]


def test_the_custom_recovery_example_still_builds_its_tree() -> None:
    spec = importlib.util.spec_from_file_location("custom_recovery_example",
                                                  ROOT / "examples" / "custom_recovery.py")
    example = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(example)
    example.register()  # the Python API: trusted by definition
    text = example.TREE.replace("SLOT", example.SLOTS["roll_in"])
    root = load_tree_string(text, file="custom_recovery.py:TREE", base=example.TREES)
    names = [type(n).__name__ for n in root.iterate()]
    assert "RollIn" in names
