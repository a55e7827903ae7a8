"""`bt-gasket bench twin` runs end to end and reports every figure (values, not speed)."""

from __future__ import annotations

import json

import pytest

from bt_gasket.cli import main

pytestmark = pytest.mark.twin


def test_bench_twin_reports_its_figures(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["bench", "twin", "--json", "--quick", "-n", "3"]) == 0
    figures = json.loads(capsys.readouterr().out)
    for phase in ("settle", "transit_frozen", "transit_physics", "press_and_slide",
                  "sequence_binary_plus_like"):
        assert figures[phase]["sim_s"] > 0 and figures[phase]["rtf"] > 0
    contact = figures["press_and_slide"]
    assert contact["press_force_n"] >= 40.0
    assert contact["slide_force_n"] == pytest.approx(20.0, abs=5.0)
    assert figures["render"]["frames"] == 3 and figures["render"]["frame_ms"] > 0
    assert set(figures["goals"]) == {"contact_rtf", "transit_rtf", "sequence_rtf", "frame_ms",
                                     "twin_vs_bare_ratio"}
    # the frozen rope must not change what a transit simulates
    assert figures["transit_frozen"]["sim_s"] == figures["transit_physics"]["sim_s"]
