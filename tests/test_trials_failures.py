"""`bt-gasket trials` when the machine misbehaves: a killed fork server, a stopped worker, a
full disk, and values no batch can run (issue 19, items 9 to 11).

The trees are the runner tests' tiny misbehaving ones, so every trial is a real twin scene and
a real tick loop in about a second.
"""

from __future__ import annotations

import errno
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from test_trials_runner import ROOT, alive, descendants, records, run_cli, tree

from bt_gasket.cli import main


def children_of(pid: int) -> list[int]:
    out = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                stat = (entry / "stat").read_text()
            except OSError:
                continue
            if int(stat.rsplit(")", 1)[1].split()[1]) == pid:
                out.append(int(entry.name))
    return out


def test_a_killed_fork_server_loses_its_trials_which_rerun_and_leave_no_orphans(
        tmp_path: Path) -> None:
    out = tmp_path / "results"
    marker = tmp_path / "go"
    waits = tree(tmp_path, "waits", action="wait_for", on_seed=0, marker=str(marker))
    # both trials wait for the marker: seed 1 idles to its limit, seed 0 succeeds once it exists
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), str(ROOT / "tests")])}
    proc = subprocess.Popen(
        [sys.executable, "-m", "bt_gasket.cli", "trials", str(waits), "--channel", "straight",
         "-n", "2", "--jobs", "2", "--time-limit", "300", "--out", str(out), "--quiet"],
        env=env, cwd=tmp_path, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 90
        server, workers = None, []
        while time.monotonic() < deadline:
            for child in children_of(proc.pid):
                found = children_of(child)
                if len(found) >= 2:  # the fork server, with both trial workers under it
                    server, workers = child, found
            if server is not None:
                break
            time.sleep(0.2)
        assert server is not None, "the fork server never had two workers"
        time.sleep(1.0)  # the trials are ticking
        os.kill(server, signal.SIGKILL)
        deadline = time.monotonic() + 10
        while any(alive(pid) for pid in workers) and time.monotonic() < deadline:
            time.sleep(0.1)
        assert [pid for pid in workers if alive(pid)] == []  # no orphan keeps computing
        marker.touch()
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, err
    assert "Traceback" not in err
    recs = {r["seed"]: r for r in records(out)}
    assert sorted(recs) == [0, 1] and len(records(out)) == 2  # rerun once each, no CRASH
    assert (recs[0]["status"], recs[1]["status"]) == ("SUCCESS", "TIMEOUT"), (
        recs[0].get("reason"), recs[1].get("reason"))


def test_a_stopped_worker_is_ended_by_its_watchdog_and_the_batch_goes_on(tmp_path: Path) -> None:
    out = tmp_path / "results"
    stops = tree(tmp_path, "stops", action="stop", on_seed=0)
    before = set(descendants(os.getpid()))
    # factor 0.2: a watchdog of 0.2 x 60 s (the floor) = 12 s instead of minutes
    assert run_cli(str(stops), "--channel", "straight", "-n", "2", "--out", str(out),
                   "--watchdog-factor", "0.2") == 0
    recs = {r["seed"]: r for r in records(out)}
    assert recs[0]["status"] == "CRASH"
    assert recs[0]["reason"].startswith("watchdog: no answer after 12 s of wall time")
    assert recs[1]["status"] == "TIMEOUT"
    stopped = [pid for pid in set(descendants(os.getpid())) - before
               if alive(pid) and (Path("/proc") / str(pid) / "stat").read_text()
               .rsplit(")", 1)[1].split()[0] == "T"]
    assert stopped == []


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--seed", "-1"], "--seed -1: seeds run from 0 to 4294967295"),
        (["--seed", str(2**32 - 1), "-n", "2"], "the first seed can be at most 4294967294"),
        (["--time-limit", "inf"], "--time-limit inf: must be a positive, finite number"),
        (["--time-limit", "nan"], "--time-limit nan: must be a positive, finite number"),
        (["--period", "inf"], "--period inf: must be a positive, finite number"),
        (["--period", "2", "--time-limit", "1"], "--period 2.0: longer than --time-limit"),
        (["--watchdog-factor", "0"], "--watchdog-factor 0.0: must be a positive"),
    ],
)
def test_impossible_numbers_are_refused_up_front_by_flag(tmp_path: Path, capsys,
                                                         argv: list[str], message: str) -> None:
    idle = tree(tmp_path, "idle", on_seed=-5)
    assert main(["trials", str(idle), *argv, "--quiet", "--out", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "r").exists()


def test_more_jobs_than_cpus_are_capped_with_a_notice(tmp_path: Path, capsys) -> None:
    idle = tree(tmp_path, "idle", on_seed=-5)
    cpus = len(os.sched_getaffinity(0))
    assert run_cli(str(idle), "--channel", "straight", "-n", "1", "--jobs", "1000",
                   "--out", str(tmp_path / "r")) == 0
    err = capsys.readouterr().err
    assert f"--jobs 1000 is more than the {cpus} CPU(s) here; running {cpus} trials" in err
    assert len(records(tmp_path / "r")) == 1


def full_disk_on(monkeypatch, suffix: str) -> None:
    """os.write to files whose name ends with `suffix` writes a few bytes, then ENOSPC
    (the tree snapshots' temporaries, `.yaml.PID.tmp`, are spared)."""
    real = os.write

    def write(fd: int, data) -> int:
        try:
            name = os.readlink(f"/proc/self/fd/{fd}")
        except OSError:
            name = ""
        if name.endswith(suffix) and ".yaml." not in name:
            if len(data) > 10 and not getattr(write, "partial", False):
                write.partial = True  # type: ignore[attr-defined]
                return real(fd, bytes(data[:10]))  # a short write first, as a disk filling up
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        return real(fd, data)

    monkeypatch.setattr(os, "write", write)


def test_a_full_disk_on_the_records_leaves_whole_lines_and_says_what_is_safe(
        tmp_path: Path, capsys, monkeypatch) -> None:
    out = tmp_path / "results"
    idle = tree(tmp_path, "idle", on_seed=-5)
    assert run_cli(str(idle), "--channel", "straight", "-n", "1", "--out", str(out)) == 0
    capsys.readouterr()
    full_disk_on(monkeypatch, "trials.jsonl")
    assert run_cli(str(idle), "--channel", "straight", "-n", "3", "--out", str(out)) == 1
    err = capsys.readouterr().err
    assert f"disk full: 1 finished trial(s) are safe in {out / 'trials.jsonl'}" in err
    assert len(err.strip().splitlines()) == 1
    monkeypatch.undo()
    raw = (out / "trials.jsonl").read_bytes()
    assert raw.endswith(b"\n") and [json.loads(x)["seed"] for x in raw.splitlines()] == [0]


def test_a_full_disk_on_the_images_leaves_no_temporary_files(tmp_path: Path, capsys,
                                                             monkeypatch) -> None:
    out = tmp_path / "results"
    idle = tree(tmp_path, "idle", on_seed=-5)
    full_disk_on(monkeypatch, ".tmp")
    assert run_cli(str(idle), "--channel", "straight", "-n", "1", "--out", str(out)) == 1
    assert "disk full: 0 finished trial(s) are safe" in capsys.readouterr().err
    monkeypatch.undo()
    assert [p for p in out.rglob("*") if p.name.endswith(".tmp")] == []
    assert not (out / "trials.jsonl").exists() or records(out) == []
