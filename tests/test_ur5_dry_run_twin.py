"""A Binary+ dry run with the twin in the loop, to its end, its stream checked joint by joint.

`bt-gasket run trees/binary_plus.yaml --backend ur5 --dry-run --twin` used to stop at the
first press: the pretend robot's own surface lay below the press's travel bound, and its
failure overrode the twin's success. Now the pretend robot feels the twin, so presses end
where the twin's rope is. The whole tree takes minutes of wall time on the twin, so CI runs it
with the vision check after each press stubbed out (`--substitute`): every pick-place, press
and look of the plan still runs, on both the robot's command stream and the twin.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest

from bt_gasket.backends.arm.kinematics import (
    forward,
    interpolate_pose,
    inverse,
    manipulability,
    matrix_pose,
    pose_matrix,
)
from bt_gasket.backends.ur5.config import RobotConfig
from bt_gasket.backends.ur5.stream import read_stream, recorded_motions
from bt_gasket.cli import main

ROOT = Path(__file__).parent.parent


def check_joint_by_joint(records: list[dict], config: RobotConfig) -> int:
    """Solve every streamed pose (and moveL's line to it) for joints from the home joints on;
    each must reproduce the pose, lie in the joint limits, stay off singularities and clear of
    the cell. Returns how many poses were solved."""
    arm, tcp = config.arm_model, list(config.tcp_offset)
    cell = config.cell_model()
    limits = config.limits.joint_ranges
    q = list(config.home_joints)
    here = pose_matrix(matrix_pose(forward(arm, q, tcp)))
    solved = 0
    for r in records:
        if r["kind"] != "rtde" or r["cmd"] not in ("moveL", "servoL", "moveJ"):
            continue
        if r["cmd"] == "moveJ":
            assert r["args"][0] == pytest.approx(list(config.home_joints))
            q = list(r["args"][0])
            here = forward(arm, q, tcp)
            continue
        first = r["args"][0]
        rows = first if isinstance(first[0], list) else [first]
        for row in rows:
            end = pose_matrix(row[:6])
            n = max(1, math.ceil(float(np.linalg.norm(end[:3, 3] - here[:3, 3])) / 0.01))
            for k in range(1, n + 1):
                target = interpolate_pose(here, end, k / n)
                q = inverse(arm, matrix_pose(target), q, tcp)
                assert np.abs(forward(arm, q, tcp)[:3, 3] - target[:3, 3]).max() < 1e-6
                assert all(lo <= a <= hi for a, (lo, hi) in zip(q, limits, strict=True)), (r, q)
                assert manipulability(arm, q) >= config.limits.min_manipulability, (r, q)
                assert cell.collision(q) is None, (r, q, cell.collision(q))
                solved += 1
            here = end
    return solved


def test_a_binary_plus_dry_run_with_the_twin_runs_its_whole_plan(
        tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    pytest.importorskip("bt_gasket.backends.mujoco")  # sets MUJOCO_GL before mujoco loads
    stream = tmp_path / "run.jsonl"
    code = main(["run", str(ROOT / "trees" / "binary_plus.yaml"), "--backend", "ur5",
                 "--dry-run", "--twin", "--channel", "straight", "--seed", "0",
                 "--substitute", "*/check_seated=always_success", "--stream", str(stream),
                 "--no-live"])
    out = capsys.readouterr().out
    done = re.findall(r"plan_done -- (\d+)/(\d+) steps", out)
    assert done and done[-1][0] == done[-1][1] and int(done[-1][1]) >= 20, out[-3000:]
    # the end: SUCCESS, or the final vision check refusing the twin's assembly (a real outcome
    # of the twin's physics with the per-press checks stubbed out), never a timeout
    assert code == 0 or re.search(r"^reason: check_assembled", out, re.M), out[-3000:]
    assert "TIMEOUT" not in out
    records = read_stream(stream)
    assert not [r for r in records if r["kind"] in ("refused", "fault")]
    motions = [type(m).__name__ for m in recorded_motions(records)]
    assert motions.count("PressUntil") >= 9 and motions.count("Slide") == 2
    presses = [r for r in records if r["kind"] == "rtde" and r["cmd"] == "servoStop"]
    assert len(presses) >= 9  # each press ended on contact, as a real press does
    assert check_joint_by_joint(records, RobotConfig()) > 1000
