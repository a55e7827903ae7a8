"""The examples a user copies run and show what their docstrings say."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path
from types import ModuleType

import pytest

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


@pytest.fixture(scope="module")
def custom_recovery() -> ModuleType:
    """examples/custom_recovery.py as a module (loaded once: it registers `roll_in`)."""
    name = "custom_recovery"
    if name in sys.modules:
        return sys.modules[name]
    spec = importlib.util.spec_from_file_location(name, EXAMPLES / "custom_recovery.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


def rows(text: str, runs: int = 2) -> dict[str, list[str]]:
    """The side-by-side table under the `scene:` line: label -> one cell per run (a 24
    character label column, then 16 per run); the header row is keyed by ''."""
    lines = text.splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith("scene:")) + 1
    out: dict[str, list[str]] = {}
    for line in lines[start:]:
        if len(line) != 24 + 16 * runs:
            break
        out[line[:24].strip()] = [line[24 + 16 * i:40 + 16 * i].strip() for i in range(runs)]
    return out


def test_custom_recovery_trees_build(custom_recovery: ModuleType) -> None:
    from bt_gasket.tree import load_tree_string

    custom_recovery.register()
    for slot, node in custom_recovery.SLOTS.items():
        text = custom_recovery.TREE.replace("SLOT", node)
        root = load_tree_string(text, base=custom_recovery.TREES)
        assert root.name == "Binary+ middle, then the recovery below", slot


def test_custom_recovery_help_names_its_options(custom_recovery: ModuleType,
                                               capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        custom_recovery.main(["--help"])
    assert exc.value.code == 0
    out = capsys.readouterr().out
    assert "--channel" in out and "--seed" in out and "--only" in out


@pytest.mark.twin
def test_custom_recovery_rescues_what_the_shipped_recovery_does_not(
        custom_recovery: ModuleType, capsys: pytest.CaptureFixture[str]) -> None:
    assert custom_recovery.main([]) == 0
    printed = capsys.readouterr().out
    table = rows(printed)
    assert table[""] == ["local_recovery", "roll_in"]
    assert table["status"] == ["FAILURE", "SUCCESS"]  # local_recovery, roll_in
    assert table["roll_in ran"][0] == "0"
    assert int(table["roll_in ran"][1]) >= 1
    assert "local_recovery: check_seated: not seated at s=0.500" in printed
    assert float(table["middle 10 cm: inserted"][1]) > float(table["middle 10 cm: inserted"][0])
    # the docstring's expected output is this run's: same table, same outcomes
    doc = rows("\n".join(line[4:] for line in custom_recovery.__doc__.splitlines()))
    assert doc.keys() == table.keys()
    for label in ("", "status", "roll_in ran"):
        assert doc[label] == table[label], label
