"""Strategy trees end to end on the MuJoCo twin, through `bt-gasket run` and the example.

One full tree run (binary search on the straight channel, about 5 minutes of twin time, some
30 s of wall time); the nine tree x channel combinations are run by hand and reported in
docs/strategies.md. The custom-recovery example is tests/test_examples.py.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from bt_gasket.cli import main

ROOT = Path(__file__).resolve().parent.parent
pytestmark = pytest.mark.twin


def scores(out: str) -> dict[str, float]:
    return {k: float(v) for k, v in re.findall(r"^\s+(alignment|insertion): ([0-9.]+)$", out,
                                               flags=re.M)}


def test_binary_tree_assembles_the_straight_channel(capsys: pytest.CaptureFixture[str]) -> None:
    code = main(["run", str(ROOT / "trees" / "binary.yaml"), "--channel", "straight",
                 "--seed", "0", "--no-live"])
    out = capsys.readouterr().out
    got = scores(out)
    assert set(got) == {"alignment", "insertion"}, out[-2000:]
    assert code == 0, out[-2000:]
    assert out.splitlines()[-1].startswith("counters:")
    # every plan step ran, and the paper's success bin was reached
    assert re.search(r"SUCCESS: \d+ ticks", out)
    assert got["alignment"] >= 0.75 and got["insertion"] >= 0.75, got
    # the tree's own lines: plan, perception, presses verified by depth and vision
    assert "binary on straight: 16 steps" in out
    assert re.search(r"seated at s=0\.500: contact [+-]\d\.\d mm from seated", out)
