"""The results store: one JSON line per finished trial, never half-written, never lost.

Only the driver process writes (workers hand their outcome back), one whole line per append
with SIGINT blocked and an fsync after it; a write that fails (a full disk) is cut back to the
last whole line. A line cut short by a hard kill of the driver can only be the last one; it is
dropped when the file is next opened, so resume sees exactly the trials that finished. Records
that do not parse or hold impossible values (NaN, a share outside [0, 1]) are skipped and
counted, never fatal.
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import json
import math
import os
import signal
import sys
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

from pydantic import (
    AfterValidator,
    BaseModel,
    ConfigDict,
    Field,
    ValidationError,
    model_validator,
)

from bt_gasket.errors import BtGasketError, ConfigError
from bt_gasket.evaluation.truth import BINS, Share, bin_label
from bt_gasket.evaluation.vision import VisionScore

if TYPE_CHECKING:
    from bt_gasket.trials.tasks import TrialTask

RECORDS_FILE = "trials.jsonl"
BIN_LABELS: tuple[str, ...] = BINS  # the paper's quartiles: "0-25", ..., "75-100" (percent)
SCHEMA_VERSION = 1
FULL_DISK = (errno.ENOSPC, errno.EDQUOT)


class DiskFullError(BtGasketError):
    """The results folder's disk is full; every record already written is whole."""


def bin_index(fraction: float) -> int:
    return BIN_LABELS.index(str(bin_label(fraction)))


def _seconds(value: float) -> float:
    if not (math.isfinite(value) and value >= 0.0):
        raise ValueError(f"{value} is not a finite number of seconds")
    return value


Seconds = Annotated[float, AfterValidator(_seconds)]


class TrialRecord(BaseModel):
    """Everything one trial produced; `key` names the trial, `fingerprint` its settings."""

    model_config = ConfigDict(extra="allow")

    schema_version: int = SCHEMA_VERSION
    key: str
    fingerprint: str
    tree: str
    tree_path: str
    channel: str
    seed: int
    backend: str = "mujoco"
    time_limit: Seconds
    period: Seconds
    status: str  # SUCCESS | FAILURE | TIMEOUT | INTERRUPTED | CRASH
    reason: str | None = None
    channel_pose: dict[str, float] | None = None  # x, y (m), yaw (rad)
    drop_side: str | None = None
    alignment: Share = None
    insertion: Share = None
    coverage: Share = None
    alignment_bin: str | None = None
    insertion_bin: str | None = None
    vision: VisionScore | None = None
    backend_time: Seconds = 0.0
    wall_time: Seconds = 0.0
    ticks: int = 0
    steps: int | None = None  # plan steps completed
    plan_steps: int | None = None
    retries: int = 0
    recoveries: int = 0
    counters: dict[str, int] = Field(default_factory=dict)
    images: dict[str, str] = Field(default_factory=dict)  # camera -> path relative to results
    tick_log: str | None = None  # with --tick-logs: the run's JSONL log, for `bt-gasket replay`
    # the twin's truth after every skill that moved the rope (trials/truth_steps.py)
    truth_steps: list[dict[str, Any]] | None = None
    summary: dict[str, object] = Field(default_factory=dict)
    finished_at: str = ""
    host: str = ""
    code_version: str = ""
    # how the trial ended, in a word (see `end_reason`); filled from status and reason
    end_reason: str | None = None

    @model_validator(mode="after")
    def _fill_end_reason(self) -> TrialRecord:
        if self.end_reason is None:
            self.end_reason = end_reason(self.status, self.reason)
        return self

    @property
    def completed(self) -> bool:
        return self.status == "SUCCESS"


# A FAILURE's reason starts with the skill that gave it ("skill: why", the executive's
# RunResult.reason): these skills end a tree that has no step left it can do.
_GAVE_UP = ("replan", "next_step", "plan_done")


def end_reason(status: str, reason: str | None) -> str:
    """How a trial ended: `assembled` (the tree's final check passed), `not_assembled` (the
    plan ran to its end and the final check failed), `gave_up` (no step left the recoveries
    could do: the tree ended at once with the reason, instead of idling to the time limit),
    `time_limit`, `failed` (any other FAILURE), `crash` or `interrupted`."""
    why = (reason or "").lower()
    if status == "SUCCESS":
        return "assembled"
    if status == "TIMEOUT":
        return "time_limit"
    if status == "CRASH":
        return "crash"
    if status == "INTERRUPTED":
        return "interrupted"
    if why.startswith("check_assembled"):
        return "not_assembled"
    if why.startswith(_GAVE_UP) or "replans_exhausted" in why:
        return "gave_up"
    return "failed"


class ResultsFile:
    """The JSONL records of one results folder."""

    def __init__(self, folder: str | os.PathLike[str]) -> None:
        self.folder = Path(folder)
        self.path = self.folder / RECORDS_FILE
        self.bad = 0  # bad records skipped by the last load()

    def load(self, *, warn: bool = True) -> list[TrialRecord]:
        """Every valid record, oldest first; a torn last line is ignored.

        Bad records (not JSON, missing fields, NaN or a share outside [0, 1]) are skipped and
        counted in `self.bad`; with `warn`, one line on stderr says how many and where.
        """
        self.bad = 0
        if not self.path.exists():
            return []
        try:
            data = self.path.read_bytes()
        except OSError as exc:
            raise ConfigError(f"cannot read {self.path}: {exc.strerror}") from None
        records: list[TrialRecord] = []
        lines = data.split(b"\n")
        first: str | None = None
        for number, raw in enumerate(lines, start=1):
            if not raw.strip():
                continue
            torn_tail = number == len(lines)  # no newline after it: cut short by a kill
            try:
                records.append(TrialRecord.model_validate_json(raw))
            except (ValidationError, ValueError) as exc:
                if torn_tail:
                    continue
                self.bad += 1
                if first is None:
                    first = f"line {number}: {_why(exc)}"
        if warn and self.bad:
            print(f"bt-gasket: {self.path}: skipped {self.bad} bad record(s) (first at "
                  f"{first})", file=sys.stderr)
        return records

    def latest(self) -> dict[str, TrialRecord]:
        """The newest record per trial key (a rerun with changed settings supersedes)."""
        out: dict[str, TrialRecord] = {}
        for rec in self.load():
            out[rec.key] = rec
        return out

    def append(self, record: TrialRecord) -> None:
        """Append one whole line, durably, with Ctrl-C held off until it is on disk.

        A write that fails part-way (a full disk) is cut back to the last whole line before
        the error goes on, so the file never holds a torn record.
        """
        self.folder.mkdir(parents=True, exist_ok=True)
        data = (record.model_dump_json() + "\n").encode()
        with _sigint_blocked():
            fd = os.open(self.path, os.O_RDWR | os.O_APPEND | os.O_CREAT, 0o644)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX)
                _drop_torn_tail(fd)
                size = os.fstat(fd).st_size
                try:
                    _write_all(fd, data)
                    os.fsync(fd)
                except OSError:
                    with contextlib.suppress(OSError):
                        os.ftruncate(fd, size)
                    raise
            finally:
                os.close(fd)

    def count(self) -> int:
        """How many trials have a valid record here."""
        return len({r.key for r in self.load(warn=False)})


@dataclass
class ResumePlan:
    todo: list[TrialTask]
    done: list[TrialRecord]
    superseded: int  # finished earlier with other settings: run again, newest record wins


def plan_resume(tasks: Sequence[TrialTask], results: ResultsFile) -> ResumePlan:
    """Skip the trials already finished with the same settings."""
    latest = results.latest()
    todo, done, superseded = [], [], 0
    for task in tasks:
        rec = latest.get(task.key)
        if rec is not None and rec.fingerprint == task.fingerprint:
            done.append(rec)
            continue
        if rec is not None:
            superseded += 1
        todo.append(task)
    return ResumePlan(todo, done, superseded)


def _why(exc: Exception) -> str:
    if isinstance(exc, ValidationError):
        err = exc.errors()[0]
        where = ".".join(str(p) for p in err.get("loc", ())) or "record"
        return f"{where}: {err.get('msg', 'invalid')}"[:120]
    return f"{type(exc).__name__}"


def _write_all(fd: int, data: bytes) -> None:
    view = memoryview(data)
    while view:
        written = os.write(fd, view)
        view = view[written:]


@contextlib.contextmanager
def exclusive(folder: str | os.PathLike[str]) -> Iterator[None]:
    """Hold the results folder for one batch, so two drivers never run the same trials."""
    path = Path(folder)
    try:
        path.mkdir(parents=True, exist_ok=True)
        fd = os.open(path / ".lock", os.O_RDWR | os.O_CREAT, 0o644)
    except OSError as exc:
        raise ConfigError(f"cannot write results to {path}: {exc.strerror}") from None
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.pread(fd, 32, 0).decode(errors="replace").strip() or "?"
            raise ConfigError(f"{path} is in use by another `bt-gasket trials` (pid {holder}); "
                              "wait for it or use another --out") from None
        os.ftruncate(fd, 0)
        os.pwrite(fd, str(os.getpid()).encode(), 0)
        yield
    finally:
        os.close(fd)


def _drop_torn_tail(fd: int) -> None:
    """Truncate a partial last line (the driver was killed mid-write) before appending."""
    size = os.fstat(fd).st_size
    if size == 0:
        return
    if os.pread(fd, 1, size - 1) == b"\n":
        return
    chunk = 4096
    end = size
    while end > 0:
        start = max(0, end - chunk)
        block = os.pread(fd, end - start, start)
        nl = block.rfind(b"\n")
        if nl >= 0:
            os.ftruncate(fd, start + nl + 1)
            return
        end = start
    os.ftruncate(fd, 0)


@contextlib.contextmanager
def _sigint_blocked() -> Iterator[None]:
    mask = {signal.SIGINT, signal.SIGTERM}
    old = signal.pthread_sigmask(signal.SIG_BLOCK, mask)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


def write_atomic(path: Path, data: bytes) -> None:
    """Write a file by rename, so a reader never sees half an image; a failed write (a full
    disk) leaves neither the file nor its temporary."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
        try:
            _write_all(fd, data)
        finally:
            os.close(fd)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise


def is_disk_full(exc: OSError) -> bool:
    return exc.errno in FULL_DISK


def load_records(paths: Iterable[str | os.PathLike[str]]) -> list[TrialRecord]:
    """The latest record per key from results folders or .jsonl files."""
    latest: dict[str, TrialRecord] = {}
    for raw in paths:
        path = Path(raw)
        if path.is_dir():
            folder = ResultsFile(path)
            if not folder.path.exists():
                found = sorted(path.rglob(RECORDS_FILE))
                if not found:
                    raise ConfigError(f"{path}: no {RECORDS_FILE} in this folder or below it; "
                                      "run `bt-gasket trials ... --out FOLDER` first")
                for sub in found:
                    latest.update(ResultsFile(sub.parent).latest())
                continue
            latest.update(folder.latest())
        elif path.is_file():
            folder = ResultsFile(path.parent)
            folder.path = path
            latest.update(folder.latest())
        else:
            raise ConfigError(f"{path}: no such results folder or file")
    return list(latest.values())


def json_safe(value: object) -> object:
    """Round-trip through JSON with numpy scalars and arrays turned into plain values."""
    return json.loads(json.dumps(value, default=_default))


def _default(obj: object) -> object:
    if hasattr(obj, "tolist"):
        return obj.tolist()
    if hasattr(obj, "model_dump"):
        return obj.model_dump(mode="json")
    if hasattr(obj, "__dict__"):
        return {k: v for k, v in vars(obj).items() if not k.startswith("_")}
    return str(obj)
