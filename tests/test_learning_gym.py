"""`bt_gasket/GasketInsertion-v0`: made through gymnasium, passing its env checker, with the
demonstrations' spaces, and stepping the twin one servo target per 0.1 s."""

from __future__ import annotations

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium")

from gymnasium.utils.env_checker import check_env  # noqa: E402

import bt_gasket.learning.gym_env  # noqa: E402, F401  (registers the id)
from bt_gasket.learning.dataset import ACTION_NAMES, STATE_NAMES  # noqa: E402

pytestmark = pytest.mark.twin
FAST = {"settle": False}  # the rope starts just dropped: enough for the checker


def test_the_env_passes_gymnasiums_checker() -> None:
    env = gymnasium.make("bt_gasket/GasketInsertion-v0", channel="straight", pose="fixed",
                         twin=FAST)
    try:
        check_env(env.unwrapped, skip_render_check=True)
    finally:
        env.close()


def test_spaces_match_the_demonstrations_and_a_step_servos_the_tool() -> None:
    env = gymnasium.make("bt_gasket.learning.gym_env:bt_gasket/GasketInsertion-v0",
                         pose="random", lowdim=True, twin=FAST)
    try:
        obs, info = env.reset(seed=3)
        assert obs["image"].shape == (96, 96, 3) and obs["image"].dtype == np.uint8
        assert obs["state"].shape == (len(STATE_NAMES),)
        assert obs["env"].shape == (20,) and np.abs(obs["env"]).sum() > 0  # perceived
        assert env.action_space.shape == (len(ACTION_NAMES),)
        assert 0.0 <= info["insertion"] <= 1.0
        start = obs["state"][:3].copy()
        target = start + np.array([0.01, 0.0, -0.01])
        action = np.array([*target, 0.0, 0.04], np.float32)
        for _ in range(3):
            obs, reward, terminated, truncated, info = env.step(action)
        assert np.linalg.norm(obs["state"][:3] - target) < 2e-3
        assert not terminated and not truncated and reward == pytest.approx(0.0, abs=1e-9)
        # Out of the workspace: clipped to the box, never a traceback.
        obs, *_ = env.step(np.array([9.0, 9.0, 9.0, 0.0, 0.0], np.float32))
        assert np.all(np.isfinite(obs["state"]))
        again, _ = env.reset(seed=3)
        np.testing.assert_array_equal(again["image"], env.reset(seed=3)[0]["image"])
    finally:
        env.close()
