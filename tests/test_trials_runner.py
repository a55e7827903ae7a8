"""The trial runner through `bt-gasket trials` on the real twin: records, images, resume,
crashes, killed workers, torn records and Ctrl-C.

Trees here are tiny on purpose (a behaviour that idles, or misbehaves on one seed), so each
trial is a real twin scene, a real tick loop and real images in well under a second.
"""

from __future__ import annotations

import itertools
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import py_trees
import pytest
from py_trees.common import Status

from bt_gasket.cli import main

ROOT = Path(__file__).resolve().parents[1]


class Misbehave(py_trees.behaviour.Behaviour):
    """Idles (RUNNING) except on one seed, where it does `action` once: raise, segfault, exit
    the worker, get the worker killed (only while `marker` does not exist), or succeed."""

    def __init__(self, name: str = "misbehave", action: str = "raise", on_seed: int = 1,
                 marker: str = "") -> None:
        super().__init__(name)
        self.action = action
        self.on_seed = on_seed
        self.marker = marker
        self.seed = -1

    def setup(self, **kwargs: object) -> None:
        self.seed = int(getattr(kwargs.get("backend"), "seed", -1))

    def update(self) -> Status:
        if self.seed != self.on_seed:
            return Status.RUNNING
        if self.action == "succeed":
            return Status.SUCCESS
        if self.action == "raise":
            raise RuntimeError("the gripper caught fire")
        if self.action == "segfault":
            os.kill(os.getpid(), signal.SIGSEGV)
        if self.action == "exit":
            os._exit(7)
        if self.action == "kill" and not Path(self.marker).exists():
            Path(self.marker).touch()
            os.kill(os.getpid(), signal.SIGKILL)
        if self.action == "kill_always":
            os.kill(os.getpid(), signal.SIGKILL)
        if self.action == "stop":  # SIGSTOP: the worker hangs, as if the host froze
            os.kill(os.getpid(), signal.SIGSTOP)
        if self.action == "wait_for":  # idle until the marker file exists, then succeed
            return Status.SUCCESS if Path(self.marker).exists() else Status.RUNNING
        return Status.RUNNING


def tree(tmp_path: Path, name: str, **settings: object) -> Path:
    body = json.dumps(settings) if settings else "{}"
    path = tmp_path / f"{name}.yaml"
    (tmp_path / "bt_gasket_trust.yaml").write_text("trusted_modules: [test_trials_runner]\n")
    path.write_text(f"version: 1\nroot:\n  sequence:\n    children:\n"
                    f"      - test_trials_runner:Misbehave: {body}\n")
    return path


def records(out: Path) -> list[dict]:
    return [json.loads(line) for line in (out / "trials.jsonl").read_text().splitlines()]


def run_cli(*args: str) -> int:
    return main(["trials", *args, "--quiet", "--time-limit", "0.4"])


def test_trials_write_one_complete_record_and_two_images_per_trial(tmp_path: Path) -> None:
    out = tmp_path / "results"
    idle = tree(tmp_path, "idle", on_seed=-5)
    assert run_cli(str(idle), "--channel", "straight,trapezoid", "-n", "2", "--seed", "3",
                   "--out", str(out)) == 0
    recs = records(out)
    assert sorted((r["channel"], r["seed"]) for r in recs) == [
        ("straight", 3), ("straight", 4), ("trapezoid", 3), ("trapezoid", 4)]
    for r in recs:
        assert r["tree"] == "idle" and r["status"] == "TIMEOUT"
        assert r["code_version"]  # the checkout's commit, or the package version
        assert r["backend_time"] == pytest.approx(0.4, abs=0.03)
        assert r["ticks"] == 20
        assert r["insertion"] == 0.0 and r["alignment"] == 0.0  # idle: gasket still dropped
        assert r["insertion_bin"] == "0-25"
        assert abs(r["channel_pose"]["yaw"]) <= 0.7854 + 1e-9
        assert r["drop_side"] in ("top", "bottom")
        assert r["vision"]["alignment"] is not None and r["vision"]["alignment"] < 0.25
        for camera in ("overhead", "front"):
            image = out / r["images"][camera]
            assert image.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    poses = {(r["channel"], r["seed"]): r["channel_pose"] for r in recs}
    assert poses[("straight", 3)] != poses[("straight", 4)]  # the seed draws the scene


def test_rerunning_the_same_command_skips_finished_trials(tmp_path: Path) -> None:
    out = tmp_path / "results"
    idle = tree(tmp_path, "idle", on_seed=-5)
    args = (str(idle), "--channel", "curved", "-n", "2", "--out", str(out))
    assert run_cli(*args) == 0
    first = (out / "trials.jsonl").read_bytes()
    assert run_cli(*args) == 0
    assert (out / "trials.jsonl").read_bytes() == first  # nothing ran again
    assert run_cli(str(idle), "--channel", "curved", "-n", "3", "--out", str(out)) == 0
    assert sorted(r["seed"] for r in records(out)) == [0, 1, 2]  # only the new seed ran
    # a changed tree file is other settings: its trials run again and the newest record wins
    tree(tmp_path, "idle", on_seed=-6)
    assert run_cli(*args) == 0
    assert len(records(out)) == 5


def test_a_crashing_trial_is_recorded_with_its_reason_and_the_batch_goes_on(
        tmp_path: Path) -> None:
    out = tmp_path / "results"
    segv = tree(tmp_path, "segv", action="segfault", on_seed=1)
    exits = tree(tmp_path, "exits", action="exit", on_seed=0)
    raises = tree(tmp_path, "raises", action="raise", on_seed=2)
    assert run_cli(str(segv), str(exits), str(raises), "--channel", "straight", "-n", "3",
                   "--out", str(out)) == 0
    by_key = {r["key"]: r for r in records(out)}
    assert len(by_key) == 9
    assert by_key["segv/straight/1"]["status"] == "CRASH"
    assert "SIGSEGV" in by_key["segv/straight/1"]["reason"]
    assert by_key["exits/straight/0"]["status"] == "CRASH"
    assert "code 7" in by_key["exits/straight/0"]["reason"]
    # an exception inside the tree is the executive's FAILURE, with the reason
    assert by_key["raises/straight/2"]["status"] == "FAILURE"
    assert "the gripper caught fire" in by_key["raises/straight/2"]["reason"]
    others = [r for k, r in by_key.items() if k not in
              ("segv/straight/1", "exits/straight/0", "raises/straight/2")]
    assert {r["status"] for r in others} == {"TIMEOUT"}


def test_a_killed_worker_loses_only_its_trial_which_runs_again_in_the_batch(
        tmp_path: Path) -> None:
    out = tmp_path / "results"
    marker = tmp_path / "killed-once"
    killer = tree(tmp_path, "killer", action="kill", on_seed=1, marker=str(marker))
    args = (str(killer), "--channel", "straight", "-n", "3", "--out", str(out))
    assert run_cli(*args) == 0
    assert marker.exists()  # seed 1's first worker was killed ...
    recs = records(out)  # ... and its rerun finished it: one record each, none a crash
    assert sorted(r["seed"] for r in recs) == [0, 1, 2]
    assert {r["status"] for r in recs} == {"TIMEOUT"}


def test_a_trial_whose_worker_is_always_killed_stays_lost_and_exits_1(tmp_path: Path,
                                                                      capsys) -> None:
    out = tmp_path / "results"
    killer = tree(tmp_path, "killer", action="kill_always", on_seed=1)
    args = (str(killer), "--channel", "straight", "-n", "2", "--out", str(out))
    assert run_cli(*args) == 1
    err = capsys.readouterr().err
    assert "1 trial(s) lost with their worker, each run 3 times" in err
    assert [r["seed"] for r in records(out)] == [0]  # never recorded as a crash


def test_a_record_torn_by_a_killed_driver_is_dropped_and_its_trial_reruns(
        tmp_path: Path) -> None:
    out = tmp_path / "results"
    idle = tree(tmp_path, "idle", on_seed=-5)
    args = (str(idle), "--channel", "straight", "-n", "2", "--out", str(out))
    assert run_cli(*args) == 0
    lines = (out / "trials.jsonl").read_bytes().splitlines(keepends=True)
    (out / "trials.jsonl").write_bytes(lines[0] + lines[1][: len(lines[1]) // 2])
    assert main(["table", str(out), "--format", "json"]) == 0  # readable, torn tail ignored
    assert run_cli(*args) == 0
    recs = records(out)  # every line parses again
    assert sorted(r["seed"] for r in recs) == [0, 1]


@pytest.mark.parametrize("stop", [signal.SIGINT, signal.SIGTERM])
def test_ctrl_c_or_kill_stops_the_batch_keeps_finished_records_and_leaves_no_workers(
        tmp_path: Path, stop: signal.Signals) -> None:
    out = tmp_path / "results"
    quick_on_zero = tree(tmp_path, "slow", action="succeed", on_seed=0)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), str(ROOT / "tests")])}
    proc = subprocess.Popen(
        [sys.executable, "-m", "bt_gasket.cli", "trials", str(quick_on_zero), "--channel",
         "straight", "-n", "3", "--jobs", "2", "--time-limit", "600", "--out", str(out),
         "--quiet"], env=env, cwd=tmp_path, stderr=subprocess.PIPE, text=True,
        preexec_fn=_sigint_as_from_a_terminal)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        if (out / "trials.jsonl").exists() and (out / "trials.jsonl").read_text().strip():
            break
        time.sleep(0.2)
    # seeds 1 and 2 are idling through their 600 s: wait (polling, not a fixed sleep, which a
    # loaded machine outlasts) until the fork server and a trial process are both up
    workers = descendants(proc.pid)
    while len(workers) < 2 and time.monotonic() < deadline + 60:
        time.sleep(0.2)
        workers = descendants(proc.pid)
    assert len(workers) >= 2  # the fork server and the trial processes
    proc.send_signal(stop)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert "rerun the same command to resume" in err
    assert "Traceback" not in err
    recs = records(out)
    assert [(r["seed"], r["status"]) for r in recs] == [(0, "SUCCESS")]
    deadline = time.monotonic() + 10
    while any(alive(pid) for pid in workers) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert [pid for pid in workers if alive(pid)] == []


def _sigint_as_from_a_terminal() -> None:
    """A batch started from a terminal gets Ctrl-C; one started from a shell's background job
    (`cmd &`, nohup) inherits SIGINT ignored, and Python then installs no handler. The test
    is of the former, whatever started pytest."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def descendants(pid: int) -> list[int]:
    """Every process below pid, from /proc (Linux)."""
    parents: dict[int, int] = {}
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                stat = (entry / "stat").read_text()
            except OSError:
                continue
            parents[int(entry.name)] = int(stat.rsplit(")", 1)[1].split()[1])
    found, frontier = [], [pid]
    while frontier:
        current = frontier.pop()
        children = [p for p, parent in parents.items() if parent == current]
        found.extend(children)
        frontier.extend(children)
    return found


def alive(pid: int) -> bool:
    try:
        state = (Path("/proc") / str(pid) / "stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--channel", "hexagon"], "expected one of straight, curved, trapezoid or all"),
        (["-n", "0"], "need at least one trial"),
        (["--jobs", "0"], "--jobs 0: must be at least 1"),
        (["--twin-param", "rope.colour=3"], "unknown twin parameter"),
        (["--executor", "local", "--address", "ray://x:1"], "--address only applies"),
    ],
)
def test_bad_arguments_get_one_line_and_exit_2(tmp_path: Path, capsys, argv: list[str],
                                               message: str) -> None:
    idle = tree(tmp_path, "idle", on_seed=-5)
    assert main(["trials", str(idle), *argv, "--out", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "r" / "trials.jsonl").exists()


def test_a_bad_tree_fails_before_any_trial_with_its_location(tmp_path: Path, capsys) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text("version: 1\nroot:\n  sequence:\n    children:\n      - no_such_skill: {}\n")
    assert main(["trials", str(bad), "--out", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err
    assert f"{bad}:5:" in err
    assert main(["trials", str(tmp_path / "missing.yaml"), "--out", str(tmp_path / "r")]) == 2
    assert "no such tree file" in capsys.readouterr().err
    assert not (tmp_path / "r" / "trials.jsonl").exists()


def test_a_strategy_tree_trial_records_plan_progress_vision_scores_and_its_tick_log(
        tmp_path: Path) -> None:
    out = tmp_path / "results"
    strategy = ROOT / "trees" / "binary_plus_open_loop.yaml"
    assert main(["trials", str(strategy), "--channel", "straight", "-n", "1", "--quiet",
                 "--time-limit", "25", "--tick-logs", "--out", str(out)]) == 0
    (rec,) = records(out)
    assert rec["tree"] == "binary_plus_open_loop"
    assert rec["status"] in ("TIMEOUT", "FAILURE", "SUCCESS")
    assert rec["backend_time"] <= 25.0 + 0.05
    assert rec["plan_steps"] is not None and rec["plan_steps"] > 0  # perceive and plan ran
    assert rec["steps"] is not None and 0 <= rec["steps"] <= rec["plan_steps"]
    assert rec["vision"]["error"] is None and rec["vision"]["alignment"] is not None
    assert "vision_error_before" not in rec
    assert main(["replay", str(out / rec["tick_log"]), "--no-live", "--speed", "0"]) == 0
    # the twin's truth after every skill that moved the rope: how the trial got where it did
    steps = rec["truth_steps"]
    assert steps[0]["skill"] == "start" and steps[0]["insertion"] == 0.0
    assert [e["skill"] for e in steps[1:3]] == ["pick_place", "press"]  # the midpoint's
    assert all(e["moved_mm"] >= 1.0 for e in steps[1:])  # only where the rope moved
    assert all(a["tick"] <= b["tick"] for a, b in itertools.pairwise(steps))
    assert steps[-1]["t"] <= rec["backend_time"]
    for e in steps:  # eight equal pieces of the same samples: their mean is the share
        assert abs(sum(e["eighths"]) / 8 - e["insertion"]) < 0.002
        assert e["insertion"] <= e["alignment"]
    assert max(e["insertion"] for e in steps) > 0.0  # a press in 25 s seats something


def test_a_results_folder_in_use_by_another_batch_is_refused(tmp_path: Path, capsys) -> None:
    from bt_gasket.trials.records import exclusive

    idle = tree(tmp_path, "idle", on_seed=-5)
    with exclusive(tmp_path / "r"):
        assert run_cli(str(idle), "--channel", "straight", "-n", "1", "--out",
                       str(tmp_path / "r")) == 2
    assert f"in use by another `bt-gasket trials` (pid {os.getpid()})" in capsys.readouterr().err
    assert run_cli(str(idle), "--channel", "straight", "-n", "1", "--out",
                   str(tmp_path / "r")) == 0


def test_each_trial_runs_a_snapshot_of_its_tree_kept_with_the_results(tmp_path: Path) -> None:
    out = tmp_path / "results"
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "shared.yaml").write_text(
        "version: 1\nsubtrees:\n  wait:\n    tree:\n"
        "      test_trials_runner:Misbehave: {action: succeed, on_seed: 0}\n")
    main_tree = tmp_path / "uses.yaml"
    (tmp_path / "bt_gasket_trust.yaml").write_text("trusted_modules: [test_trials_runner]\n")
    main_tree.write_text("version: 1\ninclude: [sub/shared.yaml]\nroot:\n  wait: {}\n")
    assert run_cli(str(main_tree), "--channel", "straight", "-n", "1", "--out", str(out)) == 0
    (rec,) = records(out)
    assert rec["status"] == "SUCCESS"
    snapshot = out / rec["tree_snapshot"]
    assert snapshot.read_text() == main_tree.read_text()
    assert (snapshot.parent / "sub" / "shared.yaml").read_text() == \
        (tmp_path / "sub" / "shared.yaml").read_text()
