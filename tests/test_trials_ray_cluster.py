"""`--executor ray` beyond one machine: a real two-node Ray cluster on loopback (two raylets on
this host), the second node killed mid-batch; and a local instance that stays on 127.0.0.1.

Only loopback addresses are used, and the nodes are the test's own processes (stopped in a
finally), so nothing else on the host is touched.
"""

from __future__ import annotations

import json
import os
import shutil
import threading
import time
from pathlib import Path

import py_trees
import pytest
from py_trees.common import Status

from bt_gasket.cli import main
from bt_gasket.trials.pools import RayExecutor

pytest.importorskip("ray")

SAME = ("key", "status", "channel_pose", "drop_side", "alignment", "insertion",
        "coverage", "alignment_bin", "insertion_bin", "fingerprint")  # ticks: when `go` came


def node_address(_task: object) -> str:
    import ray

    return ray.util.get_node_ip_address()


def test_a_local_ray_instance_binds_to_loopback() -> None:
    (outcome,) = list(RayExecutor(1).run(node_address, ["one"]))
    assert outcome.value == "127.0.0.1"


def load(out: Path) -> list[dict]:
    return [json.loads(line) for line in (out / "trials.jsonl").read_text().splitlines()]


@pytest.mark.slow  # about 75 s on the shared 2-core VM: two raylets and their workers start
def test_two_node_cluster_with_a_node_killed_mid_batch_loses_nothing(tmp_path: Path,
                                                                     monkeypatch) -> None:
    import tempfile

    import ray
    from ray.cluster_utils import Cluster

    marks = tmp_path / "marks"
    marks.mkdir()
    go = tmp_path / "go"
    tree = tmp_path / "ticks.yaml"  # marks its first tick, then idles until `go` exists
    tree.write_text("version: 1\nroot:\n  sequence:\n    children:\n"
                    f"      - test_trials_ray_cluster:Mark: {{folder: {str(marks)!r}, "
                    f"go: {str(go)!r}}}\n")
    common = [str(tree), "--channel", "straight", "-n", "3", "--time-limit", "600", "--jobs",
              "2", "--quiet"]
    here = Path(__file__).resolve().parent  # the nodes' workers import this module's Mark
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join([str(here.parent), str(here)]))
    temp = tempfile.mkdtemp(prefix="btr", dir="/tmp")  # short: Ray's socket paths are limited
    cluster = Cluster(initialize_head=True, head_node_args={
        "num_cpus": 1, "node_ip_address": "127.0.0.1", "temp_dir": temp,
        "include_dashboard": False})
    killer: threading.Thread | None = None
    try:
        second = cluster.add_node(num_cpus=1, node_ip_address="127.0.0.1")
        assert cluster.address.startswith("127.0.0.1:")
        killed = threading.Event()

        def kill_second_node() -> None:
            deadline = time.monotonic() + 180
            while time.monotonic() < deadline:  # two workers ticking: one CPU, one per node
                if len({m.name.split("-")[0] for m in marks.iterdir()}) >= 2:
                    cluster.remove_node(second, allow_graceful=False)
                    killed.set()
                    break
                time.sleep(0.1)
            go.touch()  # the trials end now: the one on the dead node only when rerun

        killer = threading.Thread(target=kill_second_node, daemon=True)
        killer.start()
        out = tmp_path / "ray"
        code = main(["trials", *common, "--executor", "ray", "--address", cluster.address,
                     "--out", str(out)])
        killer.join(timeout=60)
    finally:
        if ray.is_initialized():
            ray.shutdown()
        cluster.shutdown()
        shutil.rmtree(temp, ignore_errors=True)
    if not killed.is_set():  # a host so loaded that Ray never used the second node
        pytest.skip("the second node never ran a trial, so there was nothing to kill")
    on_ray = load(out)
    assert code == 0, [(r["seed"], r["status"], r["reason"]) for r in on_ray]
    assert sorted(r["seed"] for r in on_ray) == [0, 1, 2]  # nothing lost, no CRASH record
    assert {r["status"] for r in on_ray} == {"SUCCESS"}
    assert len(list(marks.iterdir())) >= 4  # the lost node's trial ran again
    assert main(["trials", *common, "--out", str(tmp_path / "local")]) == 0
    local = {r["key"]: r for r in load(tmp_path / "local")}
    for rec in on_ray:
        assert {k: rec[k] for k in SAME} == {k: local[rec["key"]][k] for k in SAME}


class Mark(py_trees.behaviour.Behaviour):
    """Writes a file named for its process into `folder` on its first tick, then idles until
    the file `go` exists."""

    def __init__(self, name: str = "mark", folder: str = "", go: str = "") -> None:
        super().__init__(name)
        self.folder = Path(folder)
        self.go = Path(go)
        self.marked = False

    def update(self) -> Status:
        if not self.marked:
            (self.folder / f"{os.getpid()}-{time.monotonic_ns()}").touch()
            self.marked = True
        return Status.SUCCESS if self.go.exists() else Status.RUNNING
