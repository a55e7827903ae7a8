"""`bt-gasket calibrate-rope` and `--twin-params`: a known rope's simulated readings give its
settings back, a droop set that no linear rope gives is refused by name, bad files fail in
one line, and the file's settings reach the twin (a --twin-param over them wins)."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import pytest
import yaml

from bt_gasket.backends.mujoco.param_files import load_twin_params
from bt_gasket.backends.mujoco.params import TwinParams, with_overrides
from bt_gasket.bench.rope_fit import (
    DEVELOPED_ON,
    EI_TOLERANCE,
    TWIN_GROOVE_HALF,
    calibrate,
    check_linear,
    elastica_drop,
    simulate_measurements,
)
from bt_gasket.bench.rope_measurements import Droop, Measurements, load_measurements
from bt_gasket.cli import main

pytestmark = pytest.mark.twin

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
KNOWN = DEVELOPED_ON  # young 2.5e6, yield 15 /m, radius 6.6 mm (0.25 mm interference)


def write(path: Path, data: object) -> Path:
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def test_a_known_rope_is_fitted_back_within_10_percent_through_the_cli(tmp_path: Path,
                                                                        capsys) -> None:
    known = with_overrides(TwinParams(), KNOWN)
    like = load_measurements(EXAMPLES / "rope_measurements.yaml")
    readings = simulate_measurements(known, like)
    # the readings differ from the default rope's: the test would pass with no fit otherwise
    assert readings.droop is not None and like.droop is not None
    assert readings.droop[-1].drop_cm < 0.7 * like.droop[-1].drop_cm
    measured = write(tmp_path / "m.yaml", readings.model_dump(exclude_none=True))
    out = tmp_path / "rope.yaml"
    assert main(["calibrate-rope", str(measured), "-o", str(out), "--json"]) == 0
    printed = json.loads(capsys.readouterr().out)
    fitted = load_twin_params(out)
    assert fitted == {k: s["value"] for k, s in printed["settings"].items()}
    assert fitted["rope.young"] == pytest.approx(KNOWN["rope.young"], rel=0.10)
    assert fitted["rope.yield_curvature"] == pytest.approx(KNOWN["rope.yield_curvature"],
                                                           rel=0.10)
    interference = KNOWN["rope.radius"] - TWIN_GROOVE_HALF  # 0.25 mm; the default is 0.15
    assert fitted["rope.radius"] - TWIN_GROOVE_HALF == pytest.approx(interference, rel=0.10)
    assert fitted["rope.mass"] == pytest.approx(TwinParams().rope.mass, rel=0.01)
    text = out.read_text()
    assert f"source: {measured}" in text and "residual_unit: cm" in text


def test_the_example_readings_are_the_example_ropes() -> None:
    """examples/rope.yaml is what calibrate-rope makes of examples/rope_measurements.yaml:
    the twin built from it gives those readings back."""
    like = load_measurements(EXAMPLES / "rope_measurements.yaml")
    rope = with_overrides(TwinParams(), load_twin_params(EXAMPLES / "rope.yaml"))
    again = simulate_measurements(rope, like)
    assert like.droop and again.droop and like.press_in and again.press_in
    for mine, theirs in zip(again.droop, like.droop, strict=True):
        assert mine.drop_cm == pytest.approx(theirs.drop_cm, rel=0.05, abs=0.05)
    assert again.press_in.force_n == pytest.approx(like.press_in.force_n, rel=0.10)
    assert again.pin_bend and like.pin_bend
    assert again.pin_bend.residual_deg == pytest.approx(like.pin_bend.residual_deg, abs=1.0)


def test_a_droop_set_no_linear_rope_gives_is_refused_naming_the_odd_overhang(
        tmp_path: Path, capsys) -> None:
    # the default rope's drops at 15 and 20 cm, and twice its drop at 10 cm
    measured = write(tmp_path / "m.yaml", {"droop": [
        {"overhang_cm": 10, "drop_cm": 2.4}, {"overhang_cm": 15, "drop_cm": 5.05},
        {"overhang_cm": 20, "drop_cm": 11.95}]})
    out = tmp_path / "rope.yaml"
    assert main(["calibrate-rope", str(measured), "-o", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert "the 10 cm overhang (drop 2.4 cm) disagrees" in err and "--accept-nonlinear" in err
    assert not out.exists()


def test_a_linear_ropes_droops_pass_the_check_on_the_twin() -> None:
    """The heavy elastica of a continuous linear rod (a real, linear rope) is not flagged,
    though the twin's discrete rod droops differently at each overhang."""
    rope = TwinParams()
    droops = [Droop(overhang_cm=c, drop_cm=round(100 * elastica_drop(rope, c / 100), 2))
              for c in (10, 15, 20)]
    assert [d.drop_cm for d in droops] == pytest.approx([0.99, 4.64, 11.44], abs=0.02)  # EI 1.19e-3
    result = calibrate(Measurements(droop=droops), rope)
    assert result.warnings == ()
    young = result.overrides()["rope.young"]
    assert all(abs(v / young - 1) <= EI_TOLERANCE for v in result.young_per_overhang.values())


def test_overhangs_within_the_tolerance_pass_and_an_accepted_outlier_is_a_warning() -> None:
    droops = [Droop(overhang_cm=c, drop_cm=1.0) for c in (10, 15, 20)]
    near = {10.0: 1.0e6, 15.0: 1.1e6, 20.0: 0.95e6}
    assert check_linear(near, 1.0e6, droops, accept=False) is None
    far = {10.0: 1.0e6, 15.0: 1.0e6, 20.0: 1.0e6 * (1 + 2 * EI_TOLERANCE)}
    message = check_linear(far, 1.0e6, droops, accept=True)
    assert message is not None and "the 20 cm overhang" in message


BAD_MEASUREMENTS = [
    ("droop:\n  - {overhang_cm: 10, drop_cm: 1}\n  - {overhang_cm: 15, drop_cm: 15}\n",
     ":3: droop.1.drop_cm: drop_cm 15 must be less than overhang_cm 15"),
    ("pin_bend:\n  residual_deg: 120\n",
     ":2: pin_bend.residual_deg: residual_deg 120 must be less than bend_deg 106"),
    ("press_in:\n  force_n: 5\n  groove_mm: 12\n", ":3: press_in.groove_mm: Extra inputs"),
    ("rope: {length_cm: 60, mass_g: 50}\n", ":1: nothing to fit"),
    ("droop:\n  - {overhang_cm: 10, drop_cm: 1}\n", ":1: droop: List should have at least 2"),
    ("press_in: {force_n: -3}\n", ":1: press_in.force_n: Input should be greater than 0"),
    ("- 1\n- 2\n", ":1: a measurement file is a mapping"),
    ("droop: [\n", ":1: invalid YAML"),
]


@pytest.mark.parametrize(("text", "expected"), BAD_MEASUREMENTS)
def test_a_bad_measurement_file_fails_in_one_line_at_its_line(tmp_path: Path, capsys,
                                                              text: str, expected: str) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text(text)
    assert main(["calibrate-rope", str(bad), "-o", str(tmp_path / "rope.yaml")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and f"{bad}{expected}" in err


BAD_TWIN_PARAMS = [
    ("twin_params:\n  rope.young: 1e6\n  rope.yeild_curvature: 20\n",
     ":3: unknown twin parameter 'rope.yeild_curvature'"),
    ("twin_params:\n  rope.radius: {value: -1}\n", ":2: twin parameter 'rope.radius' must be "
     "a finite number > 0"),
    ("twin_params:\n  rope.young: stiff\n", ":2: twin_params.rope.young"),
    ("source: x.yaml\n", ":1: twin_params: Field required"),
]


@pytest.mark.parametrize(("text", "expected"), BAD_TWIN_PARAMS)
@pytest.mark.parametrize("command", ["run", "trials"])
def test_a_bad_twin_params_file_fails_in_one_line(tmp_path: Path, capsys, command: str,
                                                  text: str, expected: str) -> None:
    bad = tmp_path / "rope.yaml"
    bad.write_text(text)
    argv = [command, "binary_plus", "--twin-params", str(bad)]
    argv += ["--quiet", "--out", str(tmp_path / "r")] if command == "trials" else ["--no-live"]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and f"{bad}{expected}" in err
    assert not (tmp_path / "r").exists()


def test_missing_files_are_one_line_errors(tmp_path: Path, capsys) -> None:
    assert main(["calibrate-rope", str(tmp_path / "none.yaml"), "-o", "x.yaml"]) == 2
    assert main(["run", "binary_plus", "--twin-params", str(tmp_path / "none.yaml")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"bt-gasket: {tmp_path / 'none.yaml'}: no such measurement file",
                   f"bt-gasket: {tmp_path / 'none.yaml'}: no such twin-parameter file"]


def test_the_file_reaches_the_twin_and_a_twin_param_wins_over_it(tmp_path: Path) -> None:
    from bt_gasket.backends.mujoco.options import add_arguments, config_from_args, create

    rope = write(tmp_path / "rope.yaml", {"twin_params": {
        "rope.radius": {"value": 0.0066, "residual": 0.01, "residual_unit": "N"},
        "rope.yield_curvature": 20.0, "rope.damping": 0.05}})
    parser = argparse.ArgumentParser()
    add_arguments(parser.add_argument_group("twin"))
    args = parser.parse_args(["--twin-params", str(rope), "--twin-param", "rope.damping=0.2"])
    assert config_from_args(args).overrides == {"rope.radius": 0.0066,
                                                "rope.yield_curvature": 20.0,
                                                "rope.damping": 0.2}
    twin = create(args)
    flex = twin.physics.rope.flex_id
    assert float(twin.physics.model.flex_radius[flex]) == pytest.approx(0.0066)
    assert float(twin.physics.model.flex_damping[flex]) == pytest.approx(0.2)  # the flag's
    plastic = twin.physics.plasticity
    assert plastic is not None and plastic.yield_bend == pytest.approx(20 * plastic.spacing)
    twin.close()


def test_a_trials_record_shows_the_files_settings_under_the_flags(tmp_path: Path) -> None:
    tree = tmp_path / "idle.yaml"
    tree.write_text("version: 1\nroot:\n  py_trees.behaviours:Running: {name: idle}\n")
    out = tmp_path / "r"
    argv = ["trials", str(tree), "--channel", "straight", "-n", "1", "--time-limit", "0.1",
            "--jobs", "1", "--no-images", "--quiet", "--out", str(out),
            "--twin-params", str(EXAMPLES / "rope.yaml"), "--twin-param", "rope.young=2e6"]
    assert main(argv) == 0
    (record,) = [json.loads(line) for line in (out / "trials.jsonl").read_text().splitlines()]
    settings = dict(item.split("=") for item in record["twin_param"])
    example = load_twin_params(EXAMPLES / "rope.yaml")
    assert float(settings["rope.young"]) == 2e6  # the flag over the file
    assert float(settings["rope.radius"]) == example["rope.radius"]
    assert float(settings["rope.yield_curvature"]) == example["rope.yield_curvature"]
    assert record["status"] != "CRASH", record.get("reason")
