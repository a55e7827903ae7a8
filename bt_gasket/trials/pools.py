"""Pools that run trials: local processes (default) or a Ray cluster, with one contract.

`Executor.run(fn, tasks)` yields one outcome per task as it ends, never more than `jobs`
tasks in flight:

- `Finished(task, value)`: fn returned value (picklable; the driver writes it down),
- `Crashed(task, reason)`: fn raised, its worker crashed (segfault, abort, exit), or it gave
  no answer within its wall-clock watchdog (stopped, hung); the driver records the reason,
- `Lost(task, reason)`: the worker was killed from outside (SIGKILL, SIGTERM, the OOM
  killer, the fork server or a Ray node gone); nothing is recorded and the batch runs it again.

Closing the generator (Ctrl-C in the driver, or an error) stops every task in flight; no
worker ever writes results itself, so stopping one can never leave half a record. Workers die
with their parent (PR_SET_PDEATHSIG), so a killed driver or fork server leaves no orphans.
"""

from __future__ import annotations

import contextlib
import ctypes
import math
import multiprocessing as mp
import os
import signal
import sys
import time
import traceback
from collections import deque
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from multiprocessing.connection import Connection, wait
from typing import Any, Protocol

from bt_gasket.errors import ConfigError

EXECUTORS = ("local", "ray")
# A worker ended by one of these was stopped from outside (kill, OOM killer, shutdown): its
# task is lost, not failed. Any other death (segfault, abort, exit) is the task's crash.
KILL_SIGNALS = {int(signal.SIGKILL), int(signal.SIGTERM), int(signal.SIGINT), int(signal.SIGHUP)}


@dataclass
class Finished:
    task: Any
    value: Any


@dataclass
class Crashed:
    task: Any
    reason: str


@dataclass
class Lost:
    task: Any
    reason: str


Outcome = Finished | Crashed | Lost
WallLimit = Callable[[Any], float]  # task -> seconds of wall time before it counts as hung


class Executor(Protocol):
    name: str
    jobs: int

    def run(
        self,
        fn: Callable[[Any], Any],
        tasks: Sequence[Any],
        on_start: Callable[[Any], None] | None = None,
        wall_limit: WallLimit | None = None,
    ) -> Iterator[Outcome]: ...


@dataclass
class Watchdog:
    """How long one trial may take in wall time before its worker is ended as hung.

    The expected wall time is the trial's backend time limit over the slowest real-time factor
    seen so far in the batch (`assumed_rtf` until a trial has finished), never less than
    `floor_s`; the watchdog allows `factor` times that. A smaller factor gives a shorter
    watchdog (tests use one well under 1).
    """

    factor: float = 5.0
    floor_s: float = 60.0
    assumed_rtf: float = 1.0
    observed: list[float] = field(default_factory=list)

    def observe(self, backend_time: float, wall_time: float) -> None:
        if backend_time > 0 and wall_time > 0 and math.isfinite(backend_time / wall_time):
            self.observed.append(backend_time / wall_time)

    @property
    def rtf(self) -> float:
        return min(self.observed) if self.observed else self.assumed_rtf

    def __call__(self, task: Any) -> float:
        expected = float(getattr(task, "time_limit", 0.0)) / self.rtf
        return self.factor * max(self.floor_s, expected)


def usable_cpus() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        return os.cpu_count() or 1


def create_executor(name: str, jobs: int, address: str | None = None,
                    preload: Sequence[str] = ()) -> Executor:
    """The executor for `--executor NAME`, with the allowed values in the error.

    Here (the local pool, or a Ray instance started here) `jobs` is capped at the CPUs, with a
    one-line notice: more workers than cores only slow every trial down.
    """
    if jobs < 1:
        raise ConfigError(f"--jobs {jobs}: must be at least 1")
    if name not in EXECUTORS:
        raise ConfigError(f"unknown executor {name!r}; expected one of {list(EXECUTORS)}")
    if name == "local" and address is not None:
        raise ConfigError("--address only applies to --executor ray")
    cpus = usable_cpus()
    if address is None and jobs > cpus:
        print(f"bt-gasket: --jobs {jobs} is more than the {cpus} CPU(s) here; running {cpus} "
              "trials at a time", file=sys.stderr)
        jobs = cpus
    if name == "local":
        return LocalExecutor(jobs, preload=preload)
    if name == "ray":
        return RayExecutor(jobs, address=address)
    raise ConfigError(f"unknown executor {name!r}; expected one of {list(EXECUTORS)}")


# --- local processes ----------------------------------------------------------------------


@dataclass
class _Running:
    task: Any
    process: Any
    conn: Connection
    server: int | None  # the fork server's pid when the task started
    deadline: float = math.inf  # time.monotonic() past which the task counts as hung
    limit: float = math.inf


class LocalExecutor:
    """A fresh process per task, forked from a server that has the heavy imports preloaded.

    A process per task isolates trials (no MuJoCo or blackboard state leaks from one to the
    next) and tells exactly which task a dead worker was running.
    """

    name = "local"

    def __init__(self, jobs: int, preload: Sequence[str] = ()) -> None:
        self.jobs = jobs
        self.preload = list(preload)

    def run(
        self,
        fn: Callable[[Any], Any],
        tasks: Sequence[Any],
        on_start: Callable[[Any], None] | None = None,
        wall_limit: WallLimit | None = None,
    ) -> Iterator[Outcome]:
        ctx = mp.get_context("forkserver")
        ctx.set_forkserver_preload(self.preload)
        pending = deque(tasks)
        running: list[_Running] = []
        try:
            while pending or running:
                while pending and len(running) < self.jobs:
                    task = pending.popleft()
                    receive, send = ctx.Pipe(duplex=False)
                    process = ctx.Process(
                        target=_child_main, args=(send, fn, task, list(sys.path)), daemon=True
                    )
                    process.start()
                    send.close()
                    limit = wall_limit(task) if wall_limit is not None else math.inf
                    running.append(_Running(task, process, receive, _fork_server_pid(),
                                            time.monotonic() + limit, limit))
                    if on_start is not None:
                        on_start(task)
                first = min(r.deadline for r in running)
                timeout = None if math.isinf(first) else max(0.0, first - time.monotonic())
                wait([r.conn for r in running] + [r.process.sentinel for r in running],
                     timeout)
                for entry in list(running):
                    outcome = _collect(entry)
                    if outcome is None and time.monotonic() >= entry.deadline:
                        outcome = _hung(entry)
                    if outcome is not None:
                        running.remove(entry)
                        yield outcome
        finally:
            for entry in running:
                _stop(entry.process)
                entry.conn.close()


def _collect(entry: _Running) -> Outcome | None:
    """The task's outcome once its process has answered or died; None while it runs."""
    message = None
    if entry.conn.poll():
        try:
            message = entry.conn.recv()
        except (EOFError, OSError):
            message = None
    elif entry.process.is_alive():
        return None
    entry.process.join(timeout=10)
    if entry.process.is_alive():
        _stop(entry.process)
    entry.conn.close()
    if message is None:
        code = entry.process.exitcode
        if code == 255 and not _alive_after(entry.server, FORK_SERVER_GRACE_S):
            # the fork server died: it can no longer tell how its workers ended (multiprocessing
            # then says 255), and they died with it (PR_SET_PDEATHSIG)
            return Lost(entry.task, "the pool's fork server was killed")
        if code is not None and -code in KILL_SIGNALS:
            return Lost(entry.task, _death_reason(code))
        return Crashed(entry.task, _death_reason(code))  # a segfault or exit is the trial's
    kind, payload = message
    if kind == "ok":
        return Finished(entry.task, payload)
    return Crashed(entry.task, payload)


def _hung(entry: _Running) -> Crashed:
    """End a worker that outlived its watchdog (stopped, deadlocked, spinning)."""
    entry.process.kill()  # SIGKILL: a stopped (SIGSTOP) process ignores SIGTERM until resumed
    entry.process.join(timeout=10)
    entry.conn.close()
    return Crashed(entry.task, f"watchdog: no answer after {entry.limit:.0f} s of wall time "
                               "(worker stopped or hung); it was ended")


def _fork_server_pid() -> int | None:
    from multiprocessing import forkserver

    return getattr(forkserver._forkserver, "_forkserver_pid", None)


FORK_SERVER_GRACE_S = 2.0  # a killed process closes its sockets a moment before it is a zombie


def _alive_after(pid: int | None, grace: float) -> bool:
    """Whether a process still runs after up to `grace` seconds: a worker's 255 can arrive
    while the dying fork server is between closing its sockets and becoming a zombie."""
    deadline = time.monotonic() + grace
    while _alive(pid):
        if time.monotonic() >= deadline:
            return True
        time.sleep(0.02)
    return False


def _alive(pid: int | None) -> bool:
    """Whether a process runs (a zombie does not), from /proc on Linux."""
    if pid is None:
        return True  # unknown: keep the old reading of the exit code
    try:
        stat = open(f"/proc/{pid}/stat").read()  # noqa: SIM115
    except OSError:
        return False
    return stat.rsplit(")", 1)[1].split()[0] not in ("Z", "X")


PR_SET_PDEATHSIG = 1


def die_with_parent() -> None:
    """Ask Linux to SIGKILL this process when its parent dies (a no-op elsewhere)."""
    if not sys.platform.startswith("linux"):
        return
    parent = os.getppid()
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0)
    except (OSError, AttributeError):
        return
    if os.getppid() != parent:  # the parent died before the request took effect
        os._exit(1)


def _death_reason(exitcode: int | None) -> str:
    if exitcode is not None and exitcode < 0:
        try:
            name = signal.Signals(-exitcode).name
        except ValueError:
            name = f"signal {-exitcode}"
        return f"worker process was killed by {name}"
    return f"worker process exited with code {exitcode} before reporting"


def _stop(process: Any) -> None:
    process.terminate()
    process.join(timeout=3)
    if process.is_alive():
        process.kill()
        process.join(timeout=3)


def _child_main(conn: Connection, fn: Callable[[Any], Any], task: Any,
                sys_path: list[str]) -> None:
    """Run one task in a worker: Ctrl-C is the driver's to handle, not ours."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    die_with_parent()
    sys.path[:] = sys_path
    try:
        message: tuple[str, Any] = ("ok", fn(task))
    except BaseException as exc:
        message = ("error", _describe(exc))
    try:
        conn.send(message)
    except OSError:
        pass  # the driver is gone (killed or interrupted): nobody is left to tell
    finally:
        conn.close()


def _describe(exc: BaseException) -> str:
    frames = traceback.extract_tb(exc.__traceback__)
    where = f" (at {os.path.basename(frames[-1].filename)}:{frames[-1].lineno})" if frames else ""
    return f"{type(exc).__name__}: {exc}{where}"


# --- Ray ----------------------------------------------------------------------------------


def _ray_call(fn: Callable[[Any], Any], task: Any) -> Any:
    return fn(task)


class RayExecutor:
    """Tasks on a Ray cluster (`address`) or on a Ray instance started here with `jobs` CPUs.

    Workers on a remote cluster need bt-gasket installed and the tree files at the same
    paths; results and images still come back to the driver, which writes them. A Ray
    instance started here binds to 127.0.0.1 only, so it starts in a cell without a route out.
    """

    name = "ray"

    def __init__(self, jobs: int, address: str | None = None) -> None:
        self.jobs = jobs
        self.address = address

    def run(
        self,
        fn: Callable[[Any], Any],
        tasks: Sequence[Any],
        on_start: Callable[[Any], None] | None = None,
        wall_limit: WallLimit | None = None,
    ) -> Iterator[Outcome]:
        if not tasks:
            return
        try:
            import ray
            from ray import exceptions as ray_errors
        except ImportError as exc:
            raise ConfigError("--executor ray needs Ray: pip install 'bt-gasket[cluster]'") from exc
        started_here = not ray.is_initialized()
        if started_here:
            self._init(ray)
        limit = self.jobs
        if self.address is not None:
            limit = max(self.jobs, int(ray.cluster_resources().get("CPU", self.jobs)))
        remote = ray.remote(num_cpus=1, max_retries=0)(_ray_call)
        pending = deque(tasks)
        refs: dict[Any, tuple[Any, float, float]] = {}  # ref -> (task, deadline, limit)
        try:
            while pending or refs:
                while pending and len(refs) < limit:
                    task = pending.popleft()
                    wall = wall_limit(task) if wall_limit is not None else math.inf
                    refs[remote.remote(fn, task)] = (task, time.monotonic() + wall, wall)
                    if on_start is not None:
                        on_start(task)
                first = min(deadline for _, deadline, _ in refs.values())
                timeout = None if math.isinf(first) else max(0.0, first - time.monotonic())
                done, _ = ray.wait(list(refs), num_returns=1, timeout=timeout)
                for ref in done:
                    task, _, _ = refs.pop(ref)
                    outcome: Outcome
                    try:
                        outcome = Finished(task, ray.get(ref))
                    except ray_errors.RayTaskError as exc:
                        cause = exc.cause if exc.cause is not None else exc
                        outcome = Crashed(task, f"{type(cause).__name__}: {cause}")
                    except ray_errors.RayError as exc:  # its worker or node died
                        outcome = Lost(task, f"ray worker lost: {type(exc).__name__}")
                    yield outcome
                now = time.monotonic()
                for ref, (task, deadline, wall) in list(refs.items()):
                    if now >= deadline:
                        del refs[ref]
                        ray.cancel(ref, force=True)
                        yield Crashed(task, f"watchdog: no answer after {wall:.0f} s of wall "
                                            "time (worker stopped or hung); it was ended")
        finally:
            for ref in refs:
                ray.cancel(ref, force=True)
            if started_here:
                ray.shutdown()

    def _init(self, ray: Any) -> None:
        import logging

        options: dict[str, Any] = {
            "include_dashboard": False,
            "logging_level": logging.ERROR,
            "log_to_driver": False,
        }
        if self.address is None:
            options["address"] = "local"  # a new instance: never join another's cluster here
            package_root = os.path.dirname(os.path.dirname(os.path.dirname(
                os.path.abspath(__file__))))
            path = os.pathsep.join([package_root, *sys.path])
            options.update(
                num_cpus=self.jobs,
                runtime_env={"env_vars": {"PYTHONPATH": path}},
            )
        else:
            options["address"] = self.address
        local = self.address is None or _is_loopback(self.address)
        bind = _loopback_only() if local else contextlib.nullcontext()
        try:
            with bind:
                ray.init(**options)
        except (ConnectionError, ValueError, RuntimeError) as exc:
            where = self.address or "a local instance"
            raise ConfigError(f"cannot start Ray on {where}: {exc}") from exc


def _is_loopback(address: str) -> bool:
    host = address.split("://", 1)[-1].rsplit(":", 1)[0].strip("[]")
    return host in ("localhost", "::1") or host.startswith("127.")


@contextlib.contextmanager
def _loopback_only() -> Iterator[None]:
    """Make Ray use 127.0.0.1 as this node's address (an instance started here, or a driver
    joining a cluster on loopback).

    Ray finds a node's address by routing a UDP socket towards a public DNS server, which an
    air-gapped cell has no route to, and `_node_ip_address="127.0.0.1"` is turned back into
    that same lookup. Ray 2.x skips the lookup and uses the loopback address when clusters are
    disabled (`RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER=0`): set it, while Ray starts, for the
    processes it starts and for the constant this process has already read.
    """
    from ray._private import ray_constants

    name = ray_constants.ENABLE_RAY_CLUSTERS_ENV_VAR
    saved_env, saved_flag = os.environ.get(name), ray_constants.ENABLE_RAY_CLUSTER
    os.environ[name] = "0"
    ray_constants.ENABLE_RAY_CLUSTER = False
    try:
        yield
    finally:
        ray_constants.ENABLE_RAY_CLUSTER = saved_flag
        if saved_env is None:
            os.environ.pop(name, None)
        else:
            os.environ[name] = saved_env
