"""Pixel to table plane: a real cell's homography from measured point pairs, and camera.yaml.

The twin's CameraModel is exact (intrinsics and extrinsics). A real cell is calibrated as the
authors did, from pixels of points whose robot coordinates were measured by touching them
with the tool, but with a homography (exact for a plane under a pinhole camera) instead of
their two independent linear regressions, and with its reprojection error reported.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

import cv2
import numpy as np
import yaml

from bt_gasket.errors import ConfigError
from bt_gasket.geometry.camera import CameraModel

__all__ = ["fit_homography", "load_camera", "read_point_pairs", "save_camera"]

# A layout is refused when the second-smallest singular value of the Hartley-normalised DLT
# matrix is under this share of the largest: the homography is then (nearly) not unique, and a
# fit through it reports a small error for a wrong camera. Points 10 px off one line over a
# 600 px spread give about 3e-3; 1 px off, 3e-4.
MIN_SINGULAR_RATIO = 1e-3
# The normalised DLT is blind to scale: four points 0.2 px apart form a perfect square for it,
# yet any pixel noise swings the fit. The pixels must also spread this far across their
# thinnest direction (the standard deviation along it).
MIN_PIXEL_SPREAD = 2.0
MAX_PIXELS = 1 << 30


def _normalised(points: np.ndarray) -> np.ndarray:
    """Hartley's normalisation: centroid at the origin, mean distance sqrt(2)."""
    centred = points - points.mean(axis=0)
    spread = float(np.mean(np.linalg.norm(centred, axis=1)))
    return centred * (math.sqrt(2) / spread) if spread > 0 else centred


def dlt_singular_ratio(pixels: np.ndarray, points: np.ndarray) -> float:
    """How well the pairs fix a homography: 0 for a degenerate layout, about 0.3 for a grid."""
    a, b = _normalised(pixels), _normalised(points)
    rows = []
    for (u, v), (x, y) in zip(a, b, strict=True):
        rows.append([-u, -v, -1.0, 0.0, 0.0, 0.0, x * u, x * v, x])
        rows.append([0.0, 0.0, 0.0, -u, -v, -1.0, y * u, y * v, y])
    s = np.linalg.svd(np.asarray(rows), compute_uv=False)
    return float(s[7] / s[0]) if len(s) >= 8 and s[0] > 0 else 0.0


def fit_homography(pixels: np.ndarray, points: np.ndarray,
                   width: int | None = None, height: int | None = None,
                   table_z: float = 0.0) -> tuple[CameraModel, float]:
    """A CameraModel mapping pixels (N,2) to table points (N,2, metres), and its RMS error, m.

    Needs at least 4 distinct pairs in general position (see MIN_SINGULAR_RATIO): repeated
    rows add no information, and a near-degenerate layout fits any camera. The error is the
    root mean square distance between each measured point and where the fitted homography
    maps its pixel.
    """
    px = np.asarray(pixels, dtype=float)
    pt = np.asarray(points, dtype=float)
    if px.ndim != 2 or px.shape[1] != 2 or pt.shape != px.shape:
        raise ConfigError(f"expected matching (N, 2) pixels and points, got {px.shape} and "
                          f"{pt.shape}")
    if not (np.all(np.isfinite(px)) and np.all(np.isfinite(pt))):
        raise ConfigError("every pixel and point must be a finite number")
    distinct = min(len(np.unique(px, axis=0)), len(np.unique(pt, axis=0)))
    if distinct < 4:
        raise ConfigError(f"a homography needs at least 4 distinct points, got {distinct} "
                          f"(in {len(px)} rows); measure more points spread over the table")
    if np.linalg.matrix_rank(np.column_stack([px, np.ones(len(px))])) < 3:
        raise ConfigError("the calibration pixels all lie on one line; spread them over the "
                          "table")
    thinnest = float(np.sqrt(max(np.linalg.eigvalsh(np.cov(px.T))[0], 0.0)))
    if thinnest < MIN_PIXEL_SPREAD:
        raise ConfigError(f"the points spread only {thinnest:.2f} px across their thinnest "
                          f"direction (at least {MIN_PIXEL_SPREAD:g}); they lie on one line or "
                          "in one spot: spread them over the table")
    ratio = dlt_singular_ratio(px, pt)
    if not ratio >= MIN_SINGULAR_RATIO:
        raise ConfigError(f"the points are too close to a line (or to one point) to fix a "
                          f"homography: DLT singular value ratio {ratio:.1e} < "
                          f"{MIN_SINGULAR_RATIO:g}; spread them over the table, no three in "
                          "a row")
    H, _ = cv2.findHomography(px, pt, 0)
    if H is None or not np.all(np.isfinite(H)) or abs(H[2, 2]) < 1e-12:
        raise ConfigError("no homography fits these point pairs (check the pairing)")
    H = H / H[2, 2]
    if not (np.all(np.isfinite(H)) and np.linalg.cond(H) < 1e12):
        raise ConfigError("the fitted homography is singular (check the pairing)")
    w = int(width if width is not None else np.ceil(px[:, 0].max() + 1))
    h = int(height if height is not None else np.ceil(px[:, 1].max() + 1))
    if not (w > 0 and h > 0 and w * h <= MAX_PIXELS):
        raise ConfigError(f"the image size {w}x{h} px is not a camera's (at most 2^30 pixels)")
    if not math.isfinite(table_z):
        raise ConfigError(f"table_z must be a finite height in metres, got {table_z}")
    model = CameraModel(K=np.eye(3), width=w, height=h, homography=H, table_z=table_z)
    residual = model.pixel_to_table(px) - pt
    rms = float(np.sqrt(np.mean(np.sum(residual**2, axis=1))))
    if not math.isfinite(rms):
        raise ConfigError("the fitted homography maps a calibration pixel to infinity (a "
                          "point on its horizon); check the pairing")
    return model, rms


def read_point_pairs(path: str | Path, units: str = "m") -> tuple[np.ndarray, np.ndarray]:
    """Read a CSV with header u,v,x,y (pixels, then robot x and y in `units`: m or mm)."""
    scale = {"m": 1.0, "mm": 1e-3}.get(units)
    if scale is None:
        raise ConfigError(f"unknown units {units!r}; expected 'm' or 'mm'")
    p = Path(path)
    if not p.is_file():
        raise ConfigError(f"{p}: no such file")
    try:
        rows = _read_rows(p)
    except (UnicodeDecodeError, csv.Error) as exc:
        raise ConfigError(f"{p}: not a text CSV file ({type(exc).__name__})") from None
    except OSError as exc:
        raise ConfigError(f"{p}: cannot read ({exc.strerror})") from None
    if not rows:
        raise ConfigError(f"{p}: no point rows under the u,v,x,y header")
    arr = np.array(rows, dtype=float).reshape(-1, 4)
    return arr[:, :2], arr[:, 2:] * scale


def _read_rows(p: Path) -> list[list[float]]:
    rows: list[list[float]] = []
    with p.open(newline="", encoding="utf-8") as fh:
        reader = csv.DictReader(fh)
        need = {"u", "v", "x", "y"}
        if reader.fieldnames is None or not need <= {f.strip() for f in reader.fieldnames}:
            raise ConfigError(f"{p}: expected a header with columns u,v,x,y; got "
                              f"{reader.fieldnames}")
        for line, row in enumerate(reader, start=2):
            clean = {k.strip(): v for k, v in row.items() if isinstance(k, str)}
            try:
                values = [float(clean[k]) for k in ("u", "v", "x", "y")]
            except (TypeError, ValueError, KeyError):
                raise ConfigError(f"{p}:{line}: expected four numbers u,v,x,y, got "
                                  f"{[clean.get(k) for k in ('u', 'v', 'x', 'y')]}") from None
            if not all(math.isfinite(v) for v in values):
                raise ConfigError(f"{p}:{line}: u,v,x,y must be finite numbers, got {values}")
            rows.append(values)
    return rows


def save_camera(model: CameraModel, path: str | Path) -> None:
    """Write camera.yaml: width, height, K, cam_to_world, homography (or null), table_z, and
    the colour thresholds and landmarks when the model has them."""
    data = {
        "width": int(model.width),
        "height": int(model.height),
        "K": np.asarray(model.K, float).tolist(),
        "cam_to_world": np.asarray(model.cam_to_world, float).tolist(),
        "homography": None if model.homography is None
        else np.asarray(model.homography, float).tolist(),
        "table_z": float(model.table_z),
    }
    if model.colours is not None:
        data["colours"] = {k: list(v) if isinstance(v, tuple) else v
                           for k, v in model.colours.items()}
    if model.landmarks is not None:
        data["landmarks"] = [{"x": float(x), "y": float(y), "diameter": float(d)}
                             for x, y, d in np.atleast_2d(model.landmarks)]
    Path(path).write_text(yaml.safe_dump(data, sort_keys=False))


def load_camera(path: str | Path) -> CameraModel:
    """Read camera.yaml (see save_camera); a ConfigError names what is missing or malformed."""
    p = Path(path)
    if not p.is_file():
        raise ConfigError(f"{p}: no such camera file")
    try:
        data = yaml.safe_load(p.read_text(encoding="utf-8"))
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f":{mark.line + 1}:{mark.column + 1}" if mark else ""
        raise ConfigError(f"{p}{where}: not valid YAML") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{p}: cannot read the camera file ({type(exc).__name__})") from None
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
    except (TypeError, ValueError, OverflowError):
        raise ConfigError(f"{p}: width, height, K, cam_to_world and table_z must be numbers") \
            from None
    if width <= 0 or height <= 0 or width * height > MAX_PIXELS:
        raise ConfigError(f"{p}: width and height must be positive and at most 2^30 pixels "
                          f"together, got {width}x{height}")
    if not math.isfinite(table_z):
        raise ConfigError(f"{p}: table_z must be a finite height in metres, got {table_z}")
    if K is None or cam_to_world is None:
        raise ConfigError(f"{p}: K and cam_to_world must be matrices, not null")
    # pixel_to_table inverts K (or the homography) and the camera's pose: a singular one
    # would raise LinAlgError, or map every pixel to infinity, deep inside perception.
    for key, arr in (("K", K), ("homography", homography), ("cam_to_world", cam_to_world)):
        if arr is not None and not np.linalg.cond(arr) < 1e12:
            raise ConfigError(f"{p}: {key} is singular (not invertible); recalibrate")
    return CameraModel(K=K, width=width, height=height, cam_to_world=cam_to_world,
                       homography=homography, table_z=table_z,
                       colours=_colours(p, data.get("colours")),
                       landmarks=_landmarks(p, data.get("landmarks")))


def _colours(p: Path, value: object) -> dict[str, object] | None:
    """camera.yaml's `colours` (SegmentationParams fields, from calibrate-colours), checked."""
    if value is None:
        return None
    from pydantic import ValidationError

    from bt_gasket.perception.segmentation import SegmentationParams

    if not isinstance(value, dict):
        raise ConfigError(f"{p}: colours must be a mapping of threshold names to values")
    try:
        SegmentationParams.model_validate(value)
    except ValidationError as exc:
        first = exc.errors()[0]
        where = ".".join(str(x) for x in first["loc"])
        raise ConfigError(f"{p}: colours.{where}: {first['msg']} (fields: "
                          f"{', '.join(SegmentationParams.model_fields)})") from None
    return dict(value)


def _landmarks(p: Path, value: object) -> np.ndarray | None:
    """camera.yaml's `landmarks`: a list of {x, y, diameter} in metres."""
    if value is None:
        return None
    if not isinstance(value, list) or not value:
        raise ConfigError(f"{p}: landmarks must be a list of {{x, y, diameter}} (metres)")
    rows = []
    for i, item in enumerate(value):
        try:
            row = [float(item["x"]), float(item["y"]), float(item.get("diameter", 0.02))]
        except (TypeError, KeyError, ValueError, AttributeError):
            raise ConfigError(f"{p}: landmarks[{i}] must be {{x, y, diameter}} in metres, got "
                              f"{item!r}") from None
        if not all(math.isfinite(v) for v in row) or not 0.003 <= row[2] <= 0.2:
            raise ConfigError(f"{p}: landmarks[{i}]: x and y must be finite and the diameter "
                              f"3-200 mm, got {row}")
        rows.append(row)
    return np.array(rows)
