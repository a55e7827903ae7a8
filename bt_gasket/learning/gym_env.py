"""The twin as a Gymnasium environment, with the demonstrations' observations and actions.

`import bt_gasket.learning.gym_env` registers `bt_gasket/GasketInsertion-v0`; then
`gymnasium.make("bt_gasket/GasketInsertion-v0", channel="straight", pose="fixed")` (or, with
no import, the id `"bt_gasket.learning.gym_env:bt_gasket/GasketInsertion-v0"`). One step is one
control period at 10 Hz: the action (tool x, y, z, yaw, jaw gap) is servoed for 0.1 s under
the twin's safety envelope (actions are clipped to the workspace box and the jaw stroke
first). The reward is the step's gain in insertion (the paper's measure, from the twin's
ground truth), so an episode's return is its final insertion; it terminates at `done_insertion`
and is truncated at the paper's 10-minute limit.
"""

from __future__ import annotations

import math
from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces

from bt_gasket.backends.base import Servo
from bt_gasket.errors import SafetyLimitError
from bt_gasket.learning import observation as obs
from bt_gasket.learning.dataset import ACTION_NAMES, ENV_NAMES, STATE_NAMES

ENV_ID = "bt_gasket/GasketInsertion-v0"


class GasketInsertionEnv(gymnasium.Env):
    """Insert the gasket on the twin, one 0.1 s servo target per step."""

    # an instance attribute in gymnasium.Env, so no ClassVar here
    metadata: dict[str, Any] = {"render_modes": ["rgb_array"],  # noqa: RUF012
                                "render_fps": obs.RATE_HZ}
    action_space: spaces.Box  # Env declares Space; this env's is a Box (low and high used)

    def __init__(self, channel: str = "straight", pose: str = "fixed",
                 image_size: int = obs.IMAGE_SIZE, lowdim: bool = False,
                 time_limit: float = 600.0, done_insertion: float = 0.95,
                 render_mode: str | None = None, twin: dict[str, Any] | None = None) -> None:
        from bt_gasket.geometry.workspace import WORKSPACE

        if pose not in ("fixed", "random"):
            raise ValueError(f"pose {pose!r}: expected 'fixed' or 'random'")
        self.channel = channel
        self.pose = pose
        self.image_size = image_size
        self.lowdim = lowdim
        self.time_limit = time_limit
        self.done_insertion = done_insertion
        self.render_mode = render_mode
        self.twin_options = dict(twin or {})
        self.period = 1.0 / obs.RATE_HZ
        box = WORKSPACE
        stroke = 0.085
        self.action_space = spaces.Box(
            low=np.array([box.xmin, box.ymin, box.zmin, -math.pi, 0.0], np.float32),
            high=np.array([box.xmax, box.ymax, box.zmax, math.pi, stroke], np.float32),
            dtype=np.float32)
        assert self.action_space.shape == (len(ACTION_NAMES),)
        # metres within a metre of the table's centre, yaw as quat_yaw gives it, jaw gap, force
        yaw = math.pi + 1e-3
        parts: dict[str, spaces.Space] = {
            "image": spaces.Box(0, 255, (image_size, image_size, 3), np.uint8),
            "state": spaces.Box(np.array([-1, -1, -1, -yaw, 0, 0], np.float32),
                                np.array([1, 1, 1, yaw, 0.2, 1e4], np.float32),
                                dtype=np.float32),
        }
        assert parts["state"].shape == (len(STATE_NAMES),)
        if lowdim:  # keypoints and channel position in metres, then cos and sin of its yaw
            parts["env"] = spaces.Box(-1.0, 1.0, (len(ENV_NAMES),), np.float32)
        self.observation_space = spaces.Dict(parts)
        self.backend: Any = None
        self._insertion = 0.0
        self._t0 = 0.0

    def _observe(self) -> dict[str, np.ndarray]:
        frame = self.backend.capture("overhead")
        out = {"image": obs.resize(frame.image, self.image_size),
               "state": obs.proprio(self.backend)}
        if self.lowdim:
            out["env"] = obs.perceived_state(frame)
        return out

    def _outcome(self) -> dict[str, Any]:
        from bt_gasket.evaluation.truth import score

        return score(self.backend.truth()).as_dict()

    def reset(self, *, seed: int | None = None,
              options: dict[str, Any] | None = None) -> tuple[dict[str, np.ndarray], dict]:
        from bt_gasket.backends import MujocoConfig, make_backend
        from bt_gasket.learning.demos import fixed_pose

        super().reset(seed=seed)
        if self.backend is not None:
            self.backend.close()
        trial = int(self.np_random.integers(0, 2**31 - 1))
        pose = fixed_pose() if self.pose == "fixed" else None
        self.backend = make_backend(MujocoConfig(channel=self.channel, seed=trial,
                                                 channel_pose=pose, **self.twin_options))
        self.action_space.high[4] = np.float32(self.backend.tool.jaw_stroke)
        self._t0 = self.backend.clock.now()
        outcome = self._outcome()
        self._insertion = float(outcome["insertion"])
        return self._observe(), {"trial_seed": trial, **outcome}

    def step(self, action: np.ndarray) -> tuple[dict[str, np.ndarray], float, bool, bool, dict]:
        if self.backend is None:
            raise RuntimeError("call reset() before step()")
        a = np.clip(np.asarray(action, np.float32), self.action_space.low,
                    self.action_space.high)
        pose, jaw = obs.action_pose(a)
        info: dict[str, Any] = {}
        try:
            handle = self.backend.start(Servo((pose,), period=self.period,
                                              speed=self.backend.tool.max_speed, jaws=(jaw,)))
        except SafetyLimitError as exc:
            handle = None
            info["refused"] = str(exc)
        for _ in range(5):
            self.backend.advance(self.period / 5)
        if handle is not None:
            info["servo"] = handle.poll()[1]
        outcome = self._outcome()
        insertion = float(outcome["insertion"])
        reward = insertion - self._insertion
        self._insertion = insertion
        info.update(outcome)
        terminated = insertion >= self.done_insertion
        truncated = self.backend.clock.now() - self._t0 >= self.time_limit - 1e-9
        return self._observe(), float(reward), terminated, bool(truncated), info

    def render(self) -> np.ndarray | None:
        if self.render_mode != "rgb_array" or self.backend is None:
            return None
        image: np.ndarray = self.backend.capture("overhead").image
        return image

    def close(self) -> None:
        if self.backend is not None:
            self.backend.close()
            self.backend = None


if ENV_ID not in gymnasium.registry:
    # by name (module:attr) as gymnasium's EnvCreator type wants; it loads this same class
    gymnasium.register(ENV_ID, entry_point=f"{__name__}:GasketInsertionEnv")
