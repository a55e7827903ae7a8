"""Pixel to table plane: a real cell's homography from measured point pairs, and camera.yaml.

The twin's CameraModel is exact (intrinsics and extrinsics). A real cell is calibrated as the
authors did, from pixels of points whose robot coordinates were measured by touching them
with the tool, but with a homography (exact for a plane under a pinhole camera) instead of
their two independent linear regressions, and with its reprojection error reported.
"""

from __future__ import annotations

import csv
from pathlib import Path

import cv2
import numpy as np
import yaml

from bt_gasket.errors import ConfigError
from bt_gasket.geometry.camera import CameraModel

__all__ = ["fit_homography", "load_camera", "read_point_pairs", "save_camera"]


def fit_homography(pixels: np.ndarray, points: np.ndarray,
                   width: int | None = None, height: int | None = None,
                   table_z: float = 0.0) -> tuple[CameraModel, float]:
    """A CameraModel mapping pixels (N,2) to table points (N,2, metres), and its RMS error, m.

    Needs at least 4 pairs, not all on one line. The error is the root mean square distance
    between each measured point and where the fitted homography maps its pixel.
    """
    px = np.asarray(pixels, dtype=float)
    pt = np.asarray(points, dtype=float)
    if px.ndim != 2 or px.shape[1] != 2 or pt.shape != px.shape:
        raise ConfigError(f"expected matching (N, 2) pixels and points, got {px.shape} and "
                          f"{pt.shape}")
    if len(px) < 4:
        raise ConfigError(f"a homography needs at least 4 point pairs, got {len(px)}")
    if np.linalg.matrix_rank(np.column_stack([px, np.ones(len(px))])) < 3:
        raise ConfigError("the calibration pixels all lie on one line; spread them over the "
                          "table")
    H, _ = cv2.findHomography(px, pt, 0)
    if H is None or not np.all(np.isfinite(H)):
        raise ConfigError("no homography fits these point pairs (check the pairing)")
    H = H / H[2, 2]
    w = int(width if width is not None else np.ceil(px[:, 0].max() + 1))
    h = int(height if height is not None else np.ceil(px[:, 1].max() + 1))
    model = CameraModel(K=np.eye(3), width=w, height=h, homography=H, table_z=table_z)
    residual = model.pixel_to_table(px) - pt
    rms = float(np.sqrt(np.mean(np.sum(residual**2, axis=1))))
    return model, rms


def read_point_pairs(path: str | Path, units: str = "m") -> tuple[np.ndarray, np.ndarray]:
    """Read a CSV with header u,v,x,y (pixels, then robot x and y in `units`: m or mm)."""
    scale = {"m": 1.0, "mm": 1e-3}.get(units)
    if scale is None:
        raise ConfigError(f"unknown units {units!r}; expected 'm' or 'mm'")
    p = Path(path)
    if not p.is_file():
        raise ConfigError(f"{p}: no such file")
    rows: list[list[float]] = []
    with p.open(newline="") as fh:
        reader = csv.DictReader(fh)
        need = {"u", "v", "x", "y"}
        if reader.fieldnames is None or not need <= {f.strip() for f in reader.fieldnames}:
            raise ConfigError(f"{p}: expected a header with columns u,v,x,y; got "
                              f"{reader.fieldnames}")
        for line, row in enumerate(reader, start=2):
            clean = {k.strip(): v for k, v in row.items() if k is not None}
            try:
                rows.append([float(clean[k]) for k in ("u", "v", "x", "y")])
            except (TypeError, ValueError):
                raise ConfigError(f"{p}:{line}: expected four numbers u,v,x,y, got "
                                  f"{[clean.get(k) for k in ('u', 'v', 'x', 'y')]}") from None
    arr = np.array(rows, dtype=float).reshape(-1, 4)
    return arr[:, :2], arr[:, 2:] * scale


def save_camera(model: CameraModel, path: str | Path) -> None:
    """Write camera.yaml: width, height, K, cam_to_world, homography (or null), table_z."""
    data = {
        "width": int(model.width),
        "height": int(model.height),
        "K": np.asarray(model.K, float).tolist(),
        "cam_to_world": np.asarray(model.cam_to_world, float).tolist(),
        "homography": None if model.homography is None
        else np.asarray(model.homography, float).tolist(),
        "table_z": float(model.table_z),
    }
    Path(path).write_text(yaml.safe_dump(data, sort_keys=False))


def load_camera(path: str | Path) -> CameraModel:
    """Read camera.yaml (see save_camera); a ConfigError names what is missing or malformed."""
    p = Path(path)
    if not p.is_file():
        raise ConfigError(f"{p}: no such camera file")
    try:
        data = yaml.safe_load(p.read_text())
    except yaml.YAMLError as exc:
        raise ConfigError(f"{p}: not valid YAML ({exc})") from None
    if not isinstance(data, dict):
        raise ConfigError(f"{p}: expected a mapping with width, height, K, cam_to_world, "
                          "homography, table_z")
    missing = [k for k in ("width", "height", "K") if k not in data]
    if missing:
        raise ConfigError(f"{p}: missing {', '.join(missing)}")

    def matrix(key: str, shape: tuple[int, int], default: np.ndarray | None) -> np.ndarray | None:
        value = data.get(key, None)
        if value is None:
            return default
        arr = np.asarray(value, dtype=float)
        if arr.shape != shape or not np.all(np.isfinite(arr)):
            raise ConfigError(f"{p}: {key} must be a {shape[0]}x{shape[1]} matrix of numbers")
        return arr

    try:
        K = matrix("K", (3, 3), None)
        cam_to_world = matrix("cam_to_world", (4, 4), np.eye(4))
        homography = matrix("homography", (3, 3), None)
        width, height = int(data["width"]), int(data["height"])
        table_z = float(data.get("table_z", 0.0) or 0.0)
    except (TypeError, ValueError):
        raise ConfigError(f"{p}: width, height, K, cam_to_world and table_z must be numbers") \
            from None
    if width <= 0 or height <= 0:
        raise ConfigError(f"{p}: width and height must be positive, got {width}x{height}")
    assert K is not None and cam_to_world is not None
    return CameraModel(K=K, width=width, height=height, cam_to_world=cam_to_world,
                       homography=homography, table_z=table_z)
