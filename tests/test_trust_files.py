"""Issue 19, items 2, 3, 12: what a tree file may read, and bad files as one located line.

Includes stay inside the tree's folder (or --include-dir); errors never quote a file that is
not a tree; an alias bomb, NUL and control characters, huge numbers, odd include names and
files that are not regular are each `bt-gasket: FILE:LINE:COL: message` with exit 2.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

import pytest

from bt_gasket.cli import main

SECRET = "root:$6$s3cr3t.hash/xyz:19000:0:99999:7:::"
LOCATED = re.compile(r"^bt-gasket: [^\n]+:\d+:\d+: [^\n]+\n$")


def validate(capsys, *argv: str) -> tuple[int, str]:
    code = main(["validate", *argv])
    return code, capsys.readouterr().err


@pytest.fixture
def layout(tmp_path: Path) -> tuple[Path, Path]:
    """(the trees folder, a secret file outside it)."""
    trees = tmp_path / "trees"
    trees.mkdir()
    secret = tmp_path / "shadow"
    secret.write_text(SECRET + "\n")
    return trees, secret


@pytest.mark.parametrize("name", ["../shadow", "{secret}", "sub/../../shadow"])
def test_includes_outside_the_folder_are_refused(capsys, layout, name) -> None:
    trees, secret = layout
    (trees / "sub").mkdir()
    path = trees / "t.yaml"
    path.write_text(f"include: {name.format(secret=secret)}\nroot: py_trees.behaviours:Success\n")
    code, err = validate(capsys, str(path))
    assert code == 2 and LOCATED.match(err)
    assert "is outside the tree's folder" in err and "s3cr3t" not in err


def test_a_symlink_out_of_the_folder_is_refused(capsys, layout) -> None:
    trees, secret = layout
    (trees / "link.yaml").symlink_to(secret)
    path = trees / "t.yaml"
    path.write_text("include: link.yaml\nroot: py_trees.behaviours:Success\n")
    code, err = validate(capsys, str(path))
    assert code == 2 and "outside the tree's folder" in err and "s3cr3t" not in err


def test_include_dir_allows_another_folder_and_the_content_is_never_quoted(capsys,
                                                                          layout) -> None:
    trees, secret = layout
    path = trees / "t.yaml"
    path.write_text(f"include: {secret}\nroot: py_trees.behaviours:Success\n")
    code, err = validate(capsys, str(path), "--include-dir", str(secret.parent))
    assert code == 2 and LOCATED.match(err)
    assert f"{secret}:1:1: this is not a tree file" in err and "s3cr3t" not in err


def test_a_non_tree_file_as_the_tree_is_not_quoted_either(capsys, layout) -> None:
    _, secret = layout
    code, err = validate(capsys, str(secret))
    assert code == 2 and "not a tree file" in err and "s3cr3t" not in err


def test_the_shipped_trees_include_common_from_their_folder(capsys) -> None:
    assert main(["validate", "binary_plus", "zipper"]) == 0
    out = capsys.readouterr().out
    assert "binary_plus: ok (4653 nodes)" in out and "zipper: ok" in out


def test_an_alias_bomb_is_refused_at_the_alias(tmp_path, capsys) -> None:
    lines = ["a0: &a0 [x, x, x, x, x, x, x, x, x, x]"]
    lines += [f"a{i}: &a{i} [{', '.join([f'*a{i - 1}'] * 10)}]" for i in range(1, 10)]
    path = tmp_path / "bomb.yaml"
    path.write_text("\n".join(lines) + "\nroot: {sequence: {children: *a9}}\n")
    code, err = validate(capsys, str(path))
    assert code == 2 and LOCATED.match(err)
    assert "expands to more than" in err and "aliases" in err


def test_merge_keys_count_against_the_cap_too(tmp_path, capsys) -> None:
    keys = ", ".join(f"k{i}: {i}" for i in range(40))
    lines = [f"a0: &a0 {{{keys}}}"]
    lines += [f"a{i}: &a{i} {{<<: [{', '.join([f'*a{i - 1}'] * 10)}]}}" for i in range(1, 8)]
    path = tmp_path / "merge.yaml"
    path.write_text("\n".join(lines) + "\nroot: x\n")
    code, err = validate(capsys, str(path))
    assert code == 2 and LOCATED.match(err)


@pytest.mark.parametrize(("text", "where", "fragment"), [
    ("root: \x00\n", ":1:7:", "U+0000"),
    ("root:\n  name: a\x07b\n", ":2:10:", "U+0007"),
    ("root: " + "9" * 5000 + "\n", ":1:7:", "4300 digits"),
    ("include: \"a\\0b.yaml\"\nroot: x\n", ":1:10:", "control character or NUL"),
    ("include: " + "a" * 5000 + ".yaml\nroot: x\n", ":1:10:", "file names are at most"),
    ("include: [" + "/".join(["d"] * 300) + ".yaml]\nroot: x\n", ":1:11:", ""),
    ("root: {x: 2024-02-30}\n", ":1:11:", "day is out of range"),
])
def test_odd_values_are_located_errors(tmp_path, capsys, text, where, fragment) -> None:
    path = tmp_path / "odd.yaml"
    path.write_text(text)
    code, err = validate(capsys, str(path))
    assert code == 2 and LOCATED.match(err), err
    assert f"odd.yaml{where}" in err and fragment in err and "Traceback" not in err


@pytest.mark.parametrize("kind", ["fifo", "device"])
def test_a_tree_that_is_not_a_regular_file_is_refused(tmp_path, capsys, kind) -> None:
    if kind == "fifo":
        path = tmp_path / "pipe.yaml"
        os.mkfifo(path)  # reading it would wait for a writer forever
    else:
        path = Path("/dev/zero")  # reading it would never end
    code, err = validate(capsys, str(path))
    assert code == 2 and LOCATED.match(err)
    assert "is not a regular file" in err
