"""For people watching: a video of a run (--record run.mp4|.gif) and the passive viewer.

Frames come from the oblique "record" camera at a fixed rate of simulated time, so a video
plays at real speed whatever the real-time factor was.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

from bt_gasket.errors import ConfigError

if TYPE_CHECKING:
    import mujoco

    from bt_gasket.backends.mujoco.physics import TwinPhysics

VIDEO_SUFFIXES = (".mp4", ".gif")


def check_video_path(path: str) -> Path:
    out = Path(path)
    if out.suffix.lower() not in VIDEO_SUFFIXES:
        allowed = " or ".join(VIDEO_SUFFIXES)
        raise ConfigError(f"--record {path}: expected a file ending in {allowed}")
    if not out.parent.exists():
        raise ConfigError(f"--record {path}: folder {out.parent} does not exist")
    return out


class Recorder:
    """Captures the record camera every 1/fps simulated seconds; writes the file on close."""

    def __init__(self, path: str, physics: TwinPhysics, fps: float = 10.0,
                 camera: str = "record", before: Callable[[], None] | None = None) -> None:
        import imageio.v2 as imageio

        self.path = check_video_path(path)
        self.physics = physics
        self.period = 1.0 / fps
        self.camera = camera
        self.before = before  # brings what is drawn but not simulated (the arm) up to date
        self.next_time = physics.time
        if self.path.suffix.lower() == ".gif":
            self.writer = imageio.get_writer(self.path, mode="I", duration=1000 * self.period,
                                             loop=0)
        else:
            self.writer = imageio.get_writer(self.path, fps=fps, codec="libx264",
                                             macro_block_size=8)
        self.frames = 0

    def maybe_capture(self) -> None:
        now = self.physics.time
        if now + 1e-9 < self.next_time:
            return
        self.next_time += self.period
        if self.before is not None:
            self.before()
        self.writer.append_data(self.physics.render(self.camera).image)
        self.frames += 1

    def close(self) -> None:
        self.writer.close()


def open_viewer(model: mujoco.MjModel, data: mujoco.MjData) -> Any:
    """MuJoCo's passive viewer, or a clear error when there is no display to open it on."""
    if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        raise ConfigError("--viewer needs a display (DISPLAY or WAYLAND_DISPLAY is not set); "
                          "use --record run.mp4 for a video instead")
    try:
        import mujoco.viewer

        return mujoco.viewer.launch_passive(model, data)
    except Exception as exc:  # any GL/GLFW failure becomes one line
        raise ConfigError(f"--viewer could not open MuJoCo's viewer: {exc}") from None
