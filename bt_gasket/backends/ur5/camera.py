"""The overhead camera: an OpenCV VideoCapture (device index or URL), or a folder of images.

A folder serves its images in name order, one per capture, and keeps serving the last one,
so a dry run can be fed overhead renders of the twin or photographs of the real cell. The
CameraModel comes from the calibration file `bt-gasket calibrate` writes (camera.yaml); it is
read above this package (bt_gasket.backends.factory, with perception's reader) and handed to
the backend, so the robot package imports no perception code.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Protocol

import cv2
import numpy as np

from bt_gasket.backends.base import CameraModel
from bt_gasket.errors import BackendError, BackendNotConnectedError, ConfigError

IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff")


class Camera(Protocol):
    def open(self) -> None: ...
    def read(self) -> np.ndarray: ...
    def close(self) -> None: ...


class FolderCamera:
    """Images from a folder, in name order; the last one repeats."""

    def __init__(self, folder: str | Path) -> None:
        self.folder = Path(folder)
        self.files: list[Path] = []
        self.index = 0

    def open(self) -> None:
        if not self.folder.is_dir():
            raise ConfigError(f"{self.folder}: not a folder of images")
        self.files = sorted(p for p in self.folder.iterdir()
                            if p.suffix.lower() in IMAGE_SUFFIXES)
        if not self.files:
            raise ConfigError(f"{self.folder}: no images ({', '.join(IMAGE_SUFFIXES)})")

    def read(self) -> np.ndarray:
        path = self.files[min(self.index, len(self.files) - 1)]
        self.index += 1
        bgr = cv2.imread(str(path), cv2.IMREAD_COLOR)
        if bgr is None:
            raise BackendError(f"{path}: cannot decode the image")
        return cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)

    def close(self) -> None:
        """Nothing to release."""


class VideoCamera:
    """A live camera through cv2.VideoCapture; a few frames are dropped to flush its buffer."""

    def __init__(self, source: int | str, warmup_frames: int = 5) -> None:
        self.source = source
        self.warmup_frames = warmup_frames
        self._cap: cv2.VideoCapture | None = None

    def open(self) -> None:
        self._cap = cv2.VideoCapture(self.source)
        if not self._cap.isOpened():
            raise BackendNotConnectedError(
                f"cannot open camera {self.source!r} (check camera.source in robot.yaml)")

    def read(self) -> np.ndarray:
        if self._cap is None:
            raise BackendNotConnectedError("the camera is not open")
        for _ in range(self.warmup_frames):
            self._cap.grab()
        ok, bgr = self._cap.read()
        if not ok or bgr is None:
            raise BackendError(f"camera {self.source!r} returned no frame")
        return cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)

    def close(self) -> None:
        if self._cap is not None:
            self._cap.release()
            self._cap = None


def check_size(image: np.ndarray, model: CameraModel, source: str) -> None:
    h, w = image.shape[:2]
    if (w, h) != (model.width, model.height):
        raise BackendError(f"{source}: image is {w}x{h} but the calibration is for "
                           f"{model.width}x{model.height}; recalibrate or use matching images")


def __getattr__(name: str) -> Any:
    if name == "load_camera_model":  # perception reads camera.yaml; the factory calls it
        import warnings

        from bt_gasket.backends.factory import load_camera_model

        warnings.warn("bt_gasket.backends.ur5.camera.load_camera_model is deprecated; use "
                      "bt_gasket.backends.factory.load_camera_model", DeprecationWarning,
                      stacklevel=2)
        return load_camera_model
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
