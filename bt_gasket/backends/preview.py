"""Preview a recorded command stream on another backend, usually the MuJoCo twin.

A dry run (or a real run with --stream) records each Motion the tree asked for; re-issuing
them to the twin shows what the robot would do, without the tree or perception:

    python -m bt_gasket.backends.preview run.jsonl [--channel straight --seed 0 --record v.mp4]

The motions carry world coordinates, so the preview is faithful when the dry run perceived
the same scene the twin builds (feed the dry run the twin's own overhead renders of that
channel and seed). Motions run in order; a failed one is reported and the next one is tried.
It sits above both backend packages: it reads the robot's stream and drives the twin.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

from py_trees.common import Status

from bt_gasket.backends.base import Backend, Motion
from bt_gasket.backends.ur5.stream import read_stream, recorded_motions
from bt_gasket.errors import BtGasketError
from bt_gasket.evaluation.truth import judge


@dataclass(frozen=True)
class PreviewStep:
    motion: Motion
    status: str  # SUCCESS | FAILURE | REFUSED | TIMEOUT
    feedback: str
    backend_time: float


def preview(motions: Iterable[Motion], backend: Backend, *, period: float = 0.02,
            motion_time_limit: float = 120.0) -> list[PreviewStep]:
    """Run each motion on backend to its end (or its time limit); one PreviewStep each."""
    steps = []
    for motion in motions:
        t0 = backend.clock.now()
        try:
            handle = backend.start(motion)
        except BtGasketError as exc:
            steps.append(PreviewStep(motion, "REFUSED", str(exc), backend.clock.now()))
            continue
        status, feedback = handle.poll()
        while status == Status.RUNNING:
            if backend.clock.now() - t0 > motion_time_limit:
                handle.cancel()
                status, feedback = Status.FAILURE, f"over {motion_time_limit:g} s"
                steps.append(PreviewStep(motion, "TIMEOUT", feedback, backend.clock.now()))
                break
            backend.advance(period)
            status, feedback = handle.poll()
        else:
            steps.append(PreviewStep(motion, status.name, feedback, backend.clock.now()))
    return steps


def main(argv: Sequence[str] | None = None) -> int:
    from bt_gasket.backends.mujoco import options as twin_options

    parser = argparse.ArgumentParser(prog="python -m bt_gasket.backends.preview",
                                     description="Re-issue a recorded command stream's motions "
                                     "to the MuJoCo twin.")
    parser.add_argument("stream", help="a command stream written by --stream (JSONL)")
    parser.add_argument("--period", type=float, default=0.02, help="s of twin time per step")
    twin_options.add_arguments(parser.add_argument_group("twin"))
    args = parser.parse_args(argv)
    try:
        motions = list(recorded_motions(read_stream(args.stream)))
        if not motions:
            raise BtGasketError(f"{args.stream}: no motion records to preview")
        backend = twin_options.create(args)
        try:
            steps = preview(motions, backend, period=args.period)
            summary: dict[str, Any] = dict(judge(backend))
        finally:
            backend.close()
    except BtGasketError as exc:
        print(f"preview: {exc}", file=sys.stderr)
        return exc.exit_code
    for i, step in enumerate(steps):
        print(f"{i:4d} t={step.backend_time:8.2f}s {type(step.motion).__name__:<10} "
              f"{step.status:<8} {step.feedback}")
    failed = sum(step.status != "SUCCESS" for step in steps)
    print(f"{len(steps)} motions, {failed} not successful")
    for key, value in summary.items():
        print(f"  {key}: {value}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
