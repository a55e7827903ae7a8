"""What builds a backend: MujocoConfig and UR5Config, validated pydantic models.

Code that builds a backend (the CLI, trial runners, notebooks) fills one of these and calls
`bt_gasket.backends.make_backend(config)`; the CLI's options modules only turn argparse
namespaces into them. Importing this module loads neither MuJoCo nor ur_rtde.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator

Channel = str  # a registered channel name or a channel file (the channel registry checks it)


class MujocoConfig(BaseModel):
    """The twin: scene (channel, seed or fixed poses), physics, grasp mode and outputs."""

    model_config = ConfigDict(extra="forbid", frozen=True, arbitrary_types_allowed=True)

    kind: Literal["mujoco"] = "mujoco"
    channel: Channel = "straight"
    seed: int = 0  # the scene: channel pose and gasket drop
    channel_pose: tuple[float, float, float] | None = None  # x, y, yaw; None: drawn from seed
    gasket_xy: Any = None  # (N,2) rope vertices; None: a drop drawn from seed
    gasket_z: float | None = None
    twin_params: Any = None  # a TwinParams; None: the defaults
    overrides: dict[str, float] = Field(default_factory=dict)  # {"rope.young": 1e5, ...}
    grasp: Literal["friction", "attach"] = "friction"
    image_size: tuple[int, int] = (640, 480)
    freeze: bool = True
    settle: bool = True
    record: str | None = None  # a video, FILE.mp4 or FILE.gif
    record_fps: float = Field(10.0, gt=0)
    viewer: bool = False
    arm: Literal["none", "ur5", "ur5e"] = "none"  # the UR arm drawn and checked (mujoco/arm.py)

    @field_validator("channel")
    @classmethod
    def _known_channel(cls, value: str) -> str:
        from bt_gasket.geometry.channel_registry import is_channel_file, names

        if value not in names() and not is_channel_file(value):
            raise ValueError(f"unknown channel {value!r}; expected one of {list(names())} or "
                             "a channel file (.yaml or .svg)")
        return value

    def backend_kwargs(self) -> dict[str, Any]:
        """MujocoBackend's keyword arguments."""
        return {
            "channel": self.channel, "seed": self.seed, "channel_pose": self.channel_pose,
            "gasket_xy": self.gasket_xy, "gasket_z": self.gasket_z, "params": self.twin_params,
            "overrides": dict(self.overrides), "grasp": self.grasp,
            "image_size": self.image_size, "freeze": self.freeze, "settle": self.settle,
            "record": self.record, "record_fps": self.record_fps, "viewer": self.viewer,
            "arm": self.arm,
        }


class UR5Config(BaseModel):
    """The robot: robot.yaml, dry run, images instead of the camera, the command stream, and
    optionally the twin in the loop of a dry run (`twin`, a MujocoConfig)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    kind: Literal["ur5"] = "ur5"
    robot: Path | None = None  # robot.yaml; None: every default
    dry_run: bool = False
    images: Path | None = None  # a folder of overhead images instead of the camera
    stream: str | None = None  # JSONL of every motion and command; "-": stdout
    twin: MujocoConfig | None = None  # with dry_run: the twin supplies images and physics


BackendConfig = MujocoConfig | UR5Config
