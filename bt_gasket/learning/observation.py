"""What a policy sees and commands, read the same way by the recorder, the env and the skill.

Observation: the overhead image resized to a square (the whole 640 x 480 view, squeezed to
IMAGE_SIZE px a side), the proprioception (tool x, y, z, yaw, jaw gap, wrist force) and, for
the low-dimensional variant, the perceived gasket keypoints and channel pose. Action: the
tool pose to reach in the next control period and the jaw gap (0 closes the jaws).
"""

from __future__ import annotations

import math
from typing import Any

import cv2
import numpy as np

from bt_gasket.backends.base import Pose
from bt_gasket.learning.dataset import ENV_NAMES, KEYPOINTS

IMAGE_SIZE = 96
RATE_HZ = 10.0  # the control rate of demonstrations, the env and the skill


def resize(image: np.ndarray, size: int = IMAGE_SIZE) -> np.ndarray:
    return cv2.resize(image, (size, size), interpolation=cv2.INTER_AREA)


def overhead_image(backend: Any, size: int = IMAGE_SIZE) -> np.ndarray:
    return resize(backend.capture("overhead").image, size)


def jaw_width(backend: Any) -> float:
    """The jaw gap the twin measures; a backend without jaw sensing reports 0."""
    physics = getattr(backend, "physics", None)
    return float(physics.tool.gap(physics.data)) if physics is not None else 0.0


def proprio(backend: Any) -> np.ndarray:
    p = backend.tcp_pose()
    return np.array([p.x, p.y, p.z, p.yaw, jaw_width(backend), backend.tcp_force()],
                    dtype=np.float32)


def commanded_action(backend: Any) -> np.ndarray:
    """The twin's current set-points: the tool target pose and the jaw target gap."""
    physics = backend.physics
    tool, data = physics.tool, physics.data
    pos, yaw = tool.commanded(data)
    jaw = max(2.0 * float(data.ctrl[tool.actuators][0]), 0.0)
    return np.array([pos[0], pos[1], pos[2], yaw, jaw], dtype=np.float32)


def environment_state(channel: Any, gasket: Any) -> np.ndarray:
    """KEYPOINTS points along the perceived gasket and the channel pose (cos, sin of yaw);
    zeros for what was not perceived."""
    from bt_gasket.geometry.paths import resample

    out = np.zeros(len(ENV_NAMES), dtype=np.float32)
    if gasket is not None:
        out[:2 * KEYPOINTS] = resample(np.asarray(gasket.centreline)[:, :2], KEYPOINTS).ravel()
    if channel is not None:
        p = channel.pose
        out[2 * KEYPOINTS:] = (p.x, p.y, math.cos(p.yaw), math.sin(p.yaw))
    return out


def perceived_state(frame: Any) -> np.ndarray:
    """environment_state from one overhead frame (what the low-dimensional policy needs)."""
    from bt_gasket.perception import perceive_scene

    result = perceive_scene(frame, what="both")
    channel = result.channel.estimate if result.channel is not None else None
    gasket = result.gasket.estimate if result.gasket is not None else None
    return environment_state(channel, gasket)


def action_pose(action: np.ndarray) -> tuple[Pose, float]:
    """The tool pose and jaw gap of one action row."""
    x, y, z, yaw, jaw = (float(v) for v in action[:5])
    return Pose(x, y, z, yaw), jaw
