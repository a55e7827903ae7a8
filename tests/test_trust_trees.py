"""Issue 19, item 16: the trees ship with the package and run by name from anywhere."""

from __future__ import annotations

import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from bt_gasket.cli import main

ROOT = Path(__file__).resolve().parent.parent
SHIPPED = sorted(p.name for p in (ROOT / "trees").glob("*.yaml"))


def test_trees_lists_every_shipped_tree_with_its_description(capsys) -> None:
    assert main(["trees"]) == 0
    out = capsys.readouterr().out
    for name in SHIPPED:
        assert name.removesuffix(".yaml") in out
    assert "Binary+ insertion" in out


def test_a_shipped_tree_runs_by_name_from_another_folder(tmp_path, monkeypatch, capsys) -> None:
    monkeypatch.chdir(tmp_path)  # no trees/ here
    assert main(["validate", "binary_plus", "zipper.yaml"]) == 0
    assert "binary_plus: ok (4653 nodes)" in capsys.readouterr().out
    assert main(["show", "binary"]) == 0
    assert "binary: 3072 nodes" in capsys.readouterr().out


def test_a_path_is_still_a_path_and_a_wrong_name_gets_a_hint(tmp_path, monkeypatch,
                                                            capsys) -> None:
    monkeypatch.chdir(tmp_path)
    (tmp_path / "binary_plus").write_text("root: py_trees.behaviours:Success\n")
    assert main(["validate", "binary_plus"]) == 0  # the file here wins over the shipped name
    assert "binary_plus: ok (1 nodes)" in capsys.readouterr().out
    assert main(["validate", "binary_pls"]) == 2
    err = capsys.readouterr().err
    assert "binary_pls:1:1: no such tree file" in err and "did you mean binary_plus?" in err


@pytest.mark.slow
def test_the_wheel_carries_the_trees(tmp_path) -> None:
    build = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w",
                            str(tmp_path), str(ROOT)], capture_output=True, text=True,
                           timeout=600)
    if build.returncode != 0 and "No matching distribution" in build.stderr:
        pytest.skip("no package index to fetch the build backend from")
    assert build.returncode == 0, build.stderr[-2000:]
    (wheel,) = tmp_path.glob("bt_gasket-*.whl")
    names = set(zipfile.ZipFile(wheel).namelist())
    assert {f"bt_gasket/trees/{name}" for name in SHIPPED} <= names
    assert "bt_gasket/tree/shipped.py" in names and "bt_gasket/commands/trees.py" in names
