"""`bt-gasket calibrate-rope measurements.yaml -o rope.yaml`: fit the twin's rope to a real one.

The measurement file holds a user's droop, pin-bend and press-in readings (docs/twin.md,
"Calibrating the rope"); each is simulated in the twin and the setting it depends on is
fitted (bt_gasket.bench.rope_fit). rope.yaml feeds `--twin-params` of run and trials.
"""

from __future__ import annotations

import argparse


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("calibrate-rope", help="fit the twin's rope (young, yield curvature, "
                       "interference) to droop, pin-bend and press-in measurements",
                       description="Simulate each measured test in the twin and fit the rope "
                       "setting it depends on; write the settings, with each fit's residual, "
                       "as a twin-parameter file for --twin-params.")
    p.add_argument("measurements", metavar="MEASUREMENTS.yaml",
                   help="the readings (see examples/rope_measurements.yaml)")
    p.add_argument("-o", "--output", required=True, metavar="ROPE.yaml",
                   help="the twin-parameter file to write")
    p.add_argument("--twin-param", action="append", default=[], metavar="KEY=VALUE",
                   help="the twin rope to fit, e.g. rope.vertices=121 (repeatable; kept in "
                   "the output, since the fit holds for that rope)")
    p.add_argument("--accept-nonlinear", action="store_true",
                   help="fit the mean EI even when the overhangs disagree (a warning)")
    p.add_argument("--json", action="store_true", help="print the fitted settings as JSON")
    p.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    import json
    import sys
    import time
    from pathlib import Path

    from bt_gasket.backends.mujoco.options import parse_overrides
    from bt_gasket.backends.mujoco.param_files import (
        FittedSetting,
        TwinParamsFile,
        dump_twin_params,
    )
    from bt_gasket.backends.mujoco.params import TwinParams, with_overrides
    from bt_gasket.bench.rope_fit import calibrate
    from bt_gasket.bench.rope_measurements import load_measurements
    from bt_gasket.errors import ConfigError

    measured = load_measurements(args.measurements)
    given = parse_overrides(args.twin_param)
    try:
        base = with_overrides(TwinParams(), given)
    except ValueError as exc:
        raise ConfigError(f"--twin-param: {exc}") from None
    started = time.process_time()
    result = calibrate(measured, base, accept_nonlinear=args.accept_nonlinear)
    cpu = time.process_time() - started
    settings = {**{k: FittedSetting(value=v, fitted_to="given (--twin-param)")
                   for k, v in given.items() if k not in result.settings}, **result.settings}
    # the source as given: a path relative to where it ran, not this machine's folders
    spec = TwinParamsFile(source=args.measurements, twin_params=dict(settings))
    header = (f"bt-gasket calibrate-rope: the twin's rope fitted to {Path(args.measurements).name}"
              "\nuse: bt-gasket run binary_plus --twin-params THIS_FILE (--twin-param wins)"
              "\nresidual: twin minus measurement at the fitted value")
    try:
        Path(args.output).write_text(dump_twin_params(spec, header), encoding="utf-8")
    except OSError as exc:
        raise ConfigError(f"-o {args.output}: cannot write: {exc.strerror}") from None
    for message in result.warnings:
        print(f"bt-gasket: warning: {message}", file=sys.stderr)
    if args.json:
        print(json.dumps({"output": args.output, "cpu_s": round(cpu, 2),
                          "settings": {k: s.model_dump(exclude_none=True)
                                       for k, s in settings.items()}}))
        return 0
    for key, s in settings.items():
        residual = f", residual {s.residual:+.3g} {s.residual_unit}" if s.residual is not None \
            else ""
        print(f"{key} = {s.value:.6g}{residual}  ({s.fitted_to})")
    print(f"wrote {args.output} ({cpu:.1f} s CPU)")
    return 0
