"""make_backend: a backend from its config. The one module that may import every backend.

It sits above mujoco/ and ur5/ (and perception, whose reader loads camera.yaml), so neither
backend package imports the other: the twin-shadowed dry run (shadow.py) is put together
here. Heavy imports happen inside the functions, so importing this module is cheap.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from bt_gasket.backends.base import Backend, CameraModel
from bt_gasket.backends.configs import BackendConfig, MujocoConfig, UR5Config
from bt_gasket.errors import ConfigError

if TYPE_CHECKING:
    from bt_gasket.backends.ur5.camera import Camera
    from bt_gasket.backends.ur5.config import RobotConfig


def make_backend(config: BackendConfig) -> Backend:
    """Build (and, for the robot, connect) the backend a config describes."""
    if isinstance(config, MujocoConfig):
        return _make_twin(config)
    if isinstance(config, UR5Config):
        return _make_robot(config)
    raise ConfigError(f"not a backend config: {type(config).__name__}")


def _make_twin(config: MujocoConfig) -> Backend:
    from bt_gasket.backends.mujoco.backend import MujocoBackend

    if config.record:
        from bt_gasket.backends.mujoco.record import check_video_path

        check_video_path(config.record)
    try:
        return MujocoBackend.from_config(config)
    except ValueError as exc:
        raise ConfigError(str(exc)) from None


def _make_robot(config: UR5Config) -> Backend:
    from bt_gasket.backends.ur5.backend import UR5Backend
    from bt_gasket.backends.ur5.config import load_robot_config
    from bt_gasket.backends.ur5.stream import CommandStream

    robot_config = load_robot_config(config.robot)
    twin = config.twin is not None
    if twin and not config.dry_run:
        raise ConfigError("--twin only goes with --dry-run (the twin never drives a robot)")
    if twin and config.images:
        raise ConfigError("--twin and --images both supply the overhead images: pick one")
    stream_to = config.stream or ("-" if config.dry_run else None)
    images = str(config.images) if config.images else None
    camera, model = (None, None) if twin else load_camera(robot_config, images)
    backend = UR5Backend(robot_config, dry_run=config.dry_run, camera=camera,
                         camera_model=model, stream=CommandStream(stream_to))
    try:
        backend.connect()
    except BaseException:
        backend.close()
        raise
    if config.twin is None:
        return backend
    from bt_gasket.backends.shadow import TwinShadowBackend

    try:
        return TwinShadowBackend(backend, _make_twin(config.twin))
    except BaseException:
        backend.close()
        raise


def load_camera_model(path: str | Path) -> CameraModel:
    """camera.yaml -> CameraModel, with perception's reader (the file `bt-gasket calibrate`
    writes)."""
    from bt_gasket.perception.calibration import load_camera as read_camera_yaml

    return read_camera_yaml(path)


def load_camera(config: RobotConfig, images: str | None) -> tuple[Camera, CameraModel]:
    """The camera of robot.yaml, or a folder of images (with its own camera.yaml if present)."""
    from bt_gasket.backends.ur5.camera import FolderCamera, VideoCamera

    folder = Path(images) if images else config.camera.images
    if folder is not None:
        own = folder / "camera.yaml"
        model = load_camera_model(own if own.exists() else config.camera.calibration)
        return FolderCamera(folder), model
    model = load_camera_model(config.camera.calibration)
    return VideoCamera(config.camera.source, config.camera.warmup_frames), model
