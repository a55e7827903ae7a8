"""The diffusion_policy skill in a tree on the twin, with stub policies (no torch needed):
receding horizon (infer, servo 8 actions, infer again), the observation history it passes,
ending when the policy holds still, and the failures a tree can handle."""

from __future__ import annotations

from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path

import numpy as np
import pytest

from bt_gasket.backends import MujocoConfig, make_backend
from bt_gasket.backends.base import Backend
from bt_gasket.executive import run_tree
from bt_gasket.geometry.workspace import HOME
from bt_gasket.learning.policies import register_policy
from bt_gasket.tree import load_tree, load_tree_string

pytestmark = pytest.mark.twin
TREES = Path(__file__).resolve().parents[1] / "trees"
GOAL = HOME.position + np.array([0.05, 0.10, -0.05])  # 12 cm from home: reached in 2.5 s


class Toward:
    """Each action 5 mm nearer GOAL from the tool's last observed position; jaws at 30 mm."""

    n_obs_steps, n_action_steps, obs, horizon = 2, 8, "image", 16

    def __init__(self, still: bool = False, target_z: float | None = None) -> None:
        self.still = still
        self.target_z = target_z
        self.calls: list[Sequence[Mapping[str, np.ndarray]]] = []

    def predict(self, history: Sequence[Mapping[str, np.ndarray]]) -> np.ndarray:
        self.calls.append(history)
        here = history[-1]["state"][:3].astype(float)
        out = np.zeros((self.horizon, 5))
        for i in range(self.horizon):
            step = GOAL - here
            dist = np.linalg.norm(step)
            if not self.still and dist > 0:
                here = here + step * min(1.0, 0.005 / dist)
            out[i] = [*here, 0.0, 0.03]
            if self.target_z is not None:
                out[i, 2] = self.target_z
        return out


STUBS: dict[str, Toward] = {}


def stub(name: str, **kwargs: object) -> str:
    def factory() -> Toward:
        STUBS[name] = Toward(**kwargs)
        return STUBS[name]

    register_policy(name, factory)
    return f"stub:{name}"


@pytest.fixture(scope="module")
def twin() -> Iterator[Backend]:
    backend = make_backend(MujocoConfig(channel="straight", seed=4))
    yield backend
    backend.close()


def policy_tree(spec: str, **params: object) -> str:
    extra = "".join(f", {k}: {v}" for k, v in params.items())
    return f"root:\n  diffusion_policy: {{policy: '{spec}'{extra}}}\n"


def test_receding_horizon_on_the_twin(twin: Backend) -> None:
    root = load_tree_string(policy_tree(stub("toward"), max_time=2.5))
    start = twin.tcp_pose().position
    result = run_tree(root, twin, period=0.02, time_limit=10)
    assert result.status == "SUCCESS", result.reason
    policy = STUBS["toward"]
    # 2.5 s of 8-action chunks at 10 Hz: inferences at 0, 0.8, 1.6 and 2.4 s.
    assert len(policy.calls) == 4
    first, later = policy.calls[0], policy.calls[1]
    assert len(first) == len(later) == 2
    assert first[0]["image"].shape == (96, 96, 3) and first[0]["state"].shape == (6,)
    assert first[0] is first[1]  # at the start, the one observation fills the history
    # By the second call the history holds two observations 0.1 s apart, the tool moving.
    assert np.linalg.norm(later[1]["state"][:3] - later[0]["state"][:3]) > 1e-3
    # Actions 1..8 of each chunk were servoed: the tool went about 5 mm per action.
    moved = np.linalg.norm(twin.tcp_pose().position - start)
    assert 0.08 < moved < 0.17
    skill = root
    assert len(skill.inference_ms) == 4 and all(ms >= 0 for ms in skill.inference_ms)
    assert len(skill.inference_cpu_ms) == 4 and all(ms >= 0 for ms in skill.inference_cpu_ms)
    assert twin.physics.tool.gap(twin.physics.data) == pytest.approx(0.03, abs=3e-3)


class TowardLowdim(Toward):
    obs = "lowdim"


def test_a_low_dimensional_policy_gets_the_perceived_scene_and_no_image(twin: Backend) -> None:
    """The low-dimensional policy sees keypoints and channel pose from the skill's looks; no
    image is rendered for it between looks."""
    made: list[TowardLowdim] = []

    def factory() -> TowardLowdim:
        made.append(TowardLowdim())
        return made[-1]

    register_policy("toward_lowdim", factory)
    root = load_tree_string(policy_tree("stub:toward_lowdim", max_time=1.0))
    result = run_tree(root, twin, period=0.02, time_limit=10)
    assert result.status == "SUCCESS", result.reason
    first = made[-1].calls[0][-1]
    assert "image" not in first and first["state"].shape == (6,)
    env = first["env"]  # 8 gasket points (x, y), then channel x, y, cos yaw, sin yaw
    assert env.shape == (20,) and np.abs(env[:16]).min() > 0  # the gasket was perceived
    assert env[18] ** 2 + env[19] ** 2 == pytest.approx(1.0, abs=1e-4)  # and the channel


def test_a_policy_that_holds_still_ends_the_skill(twin: Backend) -> None:
    root = load_tree_string(policy_tree(stub("still", still=True), idle_chunks=2))
    result = run_tree(root, twin, period=0.02, time_limit=30)
    assert result.status == "SUCCESS"
    assert len(STUBS["still"].calls) == 2  # two chunks without motion
    assert "idle" in root.feedback_message


def test_an_unsafe_command_is_a_failure_with_the_reason(twin: Backend) -> None:
    root = load_tree_string(policy_tree(stub("high", target_z=3.0)))
    result = run_tree(root, twin, period=0.02, time_limit=5)
    assert result.status == "FAILURE"
    assert "unsafe target" in result.reason and "servo target 0" in result.reason


def test_the_shipped_tree_without_a_trained_policy_fails_with_what_to_do(twin: Backend,
                                                                         tmp_path: Path) -> None:
    root = load_tree(TREES / "diffusion_policy.yaml")
    result = run_tree(root, twin, period=0.02, time_limit=5)
    assert result.status == "FAILURE"
    assert "train-policy" in result.reason or "torch" in result.reason


class Wander:
    """Sways the open jaws 3 cm either side of home, high above the table: busy, no progress."""

    n_obs_steps, n_action_steps, obs, horizon = 2, 8, "image", 16

    def __init__(self) -> None:
        self.calls = 0

    def predict(self, history: Sequence[Mapping[str, np.ndarray]]) -> np.ndarray:
        self.calls += 1
        side = 0.03 if self.calls % 2 else -0.03
        where = HOME.position + np.array([side, 0.0, 0.0])
        out: np.ndarray = np.tile([*where, 0.0, 0.04], (self.horizon, 1))
        return out


def test_the_fallback_tree_hands_a_stalled_policy_over_to_binary_plus(tmp_path: Path) -> None:
    """trees/diffusion_policy_fallback.yaml through the loader, its policy a stub that never
    moves the gasket: after stall_time the skill opens the jaws and fails as stalled, and
    Binary+ plans from a fresh look and starts placing."""
    import json

    import py_trees

    from bt_gasket import blackboard as bb

    wander = Wander()
    register_policy("wander", lambda: wander)
    text = (TREES / "diffusion_policy_fallback.yaml").read_text()
    assert "policy: policy, max_time: 300, stall_time: 30" in text
    text = text.replace("policy: policy, max_time: 300, stall_time: 30",
                        "policy: 'stub:wander', max_time: 300, stall_time: 3")
    root = load_tree_string(text, file="fallback.yaml", base=TREES)
    backend = make_backend(MujocoConfig(channel="straight", seed=4))
    log = tmp_path / "ticks.jsonl"
    try:
        result = run_tree(root, backend, period=0.02, time_limit=25, log_path=log)
    finally:
        backend.close()
    records = [json.loads(line) for line in log.open()]
    names = {n["id"]: n["name"] for n in records[0]["nodes"]}
    changes = [(names[r["node"]], r["status"], r["t"], r["feedback"]) for r in records
               if r["event"] == "status"]
    stalls = [c for c in changes if c[0] == "diffusion_policy" and c[1] == "FAILURE"]
    assert len(stalls) == 1, changes[:20]
    _, _, t_stall, reason = stalls[0]
    assert reason.startswith("policy stalled: no progress in insertion for 3 s")
    assert 3.0 <= t_stall <= 6.0  # about 3 s after the policy started, not at max_time
    assert 3 <= wander.calls <= 8
    after = [c[0] for c in changes if c[2] >= t_stall and c[1] == "RUNNING"]
    assert "Binary+ from what is seated" in after
    assert "place_press" in after  # the pick subtree of place_point (trees/common.yaml)
    plan = py_trees.blackboard.Blackboard.storage.get(bb.PLAN)
    assert plan is not None and plan.strategy == "binary_plus"  # the fallback planned
    assert result.status != "SUCCESS"  # 25 s cannot finish the insertion
