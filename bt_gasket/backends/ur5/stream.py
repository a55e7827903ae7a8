"""The command stream: every motion and every ur_rtde command, one JSON object per line.

A dry run writes it instead of moving a robot; a real run may write it too, as an audit log.
`motion` records carry the backend-neutral Motion, so `preview` can re-issue a recorded run to
any backend (the MuJoCo twin) to see what it would do; `rtde` records carry the exact
ur_rtde call (name and positional arguments, base frame) the robot would have received.
"""

from __future__ import annotations

import dataclasses
import json
import sys
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import IO, Any

from bt_gasket.backends.base import (
    Grasp,
    Home,
    Motion,
    MoveTo,
    Pose,
    PressUntil,
    Release,
    Servo,
    Slide,
    Workspace,
)
from bt_gasket.errors import ConfigError

MOTION_TYPES: dict[str, type[Motion]] = {
    cls.__name__: cls for cls in (MoveTo, Grasp, Release, PressUntil, Slide, Home, Servo)
}


def motion_to_dict(motion: Motion) -> dict[str, Any]:
    data = dataclasses.asdict(motion)
    if isinstance(motion, Slide):
        data["path"] = [[round(x, 6), round(y, 6)] for x, y in motion.path]
    return {"type": type(motion).__name__, **data}


def motion_from_dict(data: dict[str, Any]) -> Motion:
    fields = dict(data)
    kind = fields.pop("type", None)
    cls = MOTION_TYPES.get(str(kind))
    if cls is None:
        raise ConfigError(f"unknown motion type {kind!r}; expected one of {sorted(MOTION_TYPES)}")
    if cls is MoveTo:
        fields["pose"] = Pose(**fields["pose"])
    if cls is Slide:
        fields["path"] = tuple((float(x), float(y)) for x, y in fields["path"])
    if cls is Servo:
        fields["poses"] = tuple(Pose(**p) for p in fields["poses"])
        fields["jaws"] = tuple(float(w) for w in fields.get("jaws", ()))
    return cls(**fields)


def _plain(value: Any) -> Any:
    if isinstance(value, float):
        return round(value, 6)
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, bool | int | str) or value is None:
        return value
    return repr(value)


class CommandStream:
    """Appends records to a JSONL file, to stdout ("-"), or nowhere (None); keeps a count."""

    def __init__(self, target: str | Path | IO[str] | None = None) -> None:
        self._own = False
        self._out: IO[str] | None
        if target is None:
            self._out = None
        elif target == "-":
            self._out = sys.stdout
        elif isinstance(target, str | Path):
            try:
                self._out = open(target, "w", encoding="utf-8")  # noqa: SIM115 - closed in close()
            except OSError as exc:
                raise ConfigError(f"{target}: cannot write the command stream ({exc.strerror})"
                                  ) from None
            self._own = True
        else:
            self._out = target
        self.records: list[dict[str, Any]] = []
        self.counts: dict[str, int] = {}

    def write(self, kind: str, t: float, **fields: Any) -> None:
        record = {"t": round(t, 4), "kind": kind, **_plain(fields)}
        self.records.append(record)
        self.counts[kind] = self.counts.get(kind, 0) + 1
        if self._out is not None:
            self._out.write(json.dumps(record) + "\n")
            self._out.flush()

    def motion(self, t: float, motion: Motion) -> None:
        self.write("motion", t, motion=motion_to_dict(motion))

    def rtde(self, t: float, interface: str, command: str, args: Iterable[Any]) -> None:
        self.write("rtde", t, interface=interface, cmd=command, args=list(args))

    def close(self) -> None:
        if self._own and self._out is not None:
            self._out.close()
        self._out = None


def read_stream(path: str | Path) -> list[dict[str, Any]]:
    """The records of a stream file; ConfigError on a line that is not a JSON object."""
    records = []
    try:
        lines = Path(path).read_text(encoding="utf-8").splitlines()
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read the command stream ({exc.strerror})") from None
    for number, line in enumerate(lines, 1):
        if not line.strip():
            continue
        try:
            record = json.loads(line)
        except json.JSONDecodeError as exc:
            raise ConfigError(f"{path}:{number}: not a JSON record ({exc.msg})") from None
        if not isinstance(record, dict):
            raise ConfigError(f"{path}:{number}: expected a JSON object")
        records.append(record)
    return records


def recorded_motions(records: Iterable[dict[str, Any]]) -> Iterator[Motion]:
    for record in records:
        if record.get("kind") == "motion":
            yield motion_from_dict(record["motion"])


def targets_outside(records: Iterable[dict[str, Any]], box: Workspace) -> list[str]:
    """Every recorded world target outside box, described; empty when all lie inside."""
    bad = []
    for record in records:
        if record.get("kind") == "target" and not box.contains(*record["world"]):
            bad.append(f"t={record['t']}: {record['what']} at {record['world']}")
    return bad
