"""Calibration and perception input (issue 19, items 7 and 8): a wrong or degenerate
calibration is refused, and a hostile image or camera.yaml is a one-line error, exit 2."""

from __future__ import annotations

import json
import math
import struct
import zlib
from pathlib import Path

import numpy as np
import pytest
import yaml

from bt_gasket.cli import main

FIXTURES = Path(__file__).parent / "fixtures" / "perception"
IMAGE = FIXTURES / "curved_seed11.png"
CAMERA = FIXTURES / "curved_seed11.camera.yaml"
# A camera 1 mm/px over a 640x480 image, y flipped: the truth the point pairs below sample.
H_TRUE = np.array([[0.001, 0.0, -0.32], [0.0, -0.001, 0.24], [0.0, 0.0, 1.0]])


def table(pixels: np.ndarray) -> np.ndarray:
    q = np.c_[pixels, np.ones(len(pixels))] @ H_TRUE.T
    return q[:, :2] / q[:, 2:]


def write_points(path: Path, pixels: np.ndarray, points: np.ndarray) -> Path:
    lines = ["u,v,x,y"] + [f"{u},{v},{x},{y}" for (u, v), (x, y) in zip(pixels, points,
                                                                         strict=True)]
    path.write_text("\n".join(lines) + "\n")
    return path


def calibrate(tmp_path: Path, capsys: pytest.CaptureFixture, points: Path,
              *extra: str) -> tuple[int, str, str, Path]:
    out = tmp_path / "camera.yaml"
    code = main(["calibrate", str(points), "-o", str(out), *extra])
    captured = capsys.readouterr()
    return code, captured.out, captured.err, out


def test_a_grid_of_points_calibrates_within_a_tenth_of_a_millimetre(
        tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    pixels = np.array([[u, v] for u in (40, 320, 600) for v in (40, 240, 440)], float)
    points = write_points(tmp_path / "p.csv", pixels, table(pixels))
    code, out, err, camera = calibrate(tmp_path, capsys, points, "--json", "--width", "640",
                                       "--height", "480")
    assert code == 0, err
    figures = json.loads(out)
    assert figures["points"] == 9 and figures["rms_error_mm"] < 0.1
    written = yaml.safe_load(camera.read_text())
    assert np.allclose(written["homography"], H_TRUE, atol=1e-9)


def test_repeated_rows_do_not_count_as_points(tmp_path: Path,
                                              capsys: pytest.CaptureFixture) -> None:
    # Six rows, three distinct points: any homography through them reports 0.00 mm, and the
    # one OpenCV picks put the camera 247 mm off at the far corner.
    pixels = np.array([[40, 40], [600, 40], [320, 440]] * 2, float)
    points = write_points(tmp_path / "p.csv", pixels, table(pixels))
    code, out, err, camera = calibrate(tmp_path, capsys, points)
    assert code == 2 and "at least 4 distinct points, got 3" in err, (out, err)
    assert err.count("\n") == 1 and not camera.exists()


@pytest.mark.parametrize("layout, message", [
    ([[0, 0], [300, 0], [600, 0], [450, 0.3], [150, 0]], "spread only"),  # 4 on a line
    ([[0, 0], [300, 0.2], [600, 0.4], [900, 0.1], [300, 0.05]], "spread only"),  # near a line
    ([[100, 100], [100.2, 100], [100, 100.2], [100.2, 100.1]], "spread only"),  # in one spot
    ([[0, 0], [300, 0], [600, 1], [300, 400]], "singular value ratio"),  # three in a row
])
def test_a_near_degenerate_layout_is_refused_with_its_conditioning(
        tmp_path: Path, capsys: pytest.CaptureFixture, layout: list[list[float]],
        message: str) -> None:
    pixels = np.array(layout, float)
    rng = np.random.default_rng(1)
    points = write_points(tmp_path / "p.csv", pixels,
                          table(pixels) + rng.normal(0, 0.0005, (len(pixels), 2)))
    code, out, err, camera = calibrate(tmp_path, capsys, points, "--json")
    assert code == 2, (out, err)
    assert message in err, err
    assert not camera.exists() and "nan" not in out.lower()


def test_non_finite_point_rows_are_refused(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    points = tmp_path / "p.csv"
    points.write_text("u,v,x,y\n0,0,0,0\n600,0,0.6,0\n600,400,0.6,0.4\n0,400,nan,0.4\n")
    code, _, err, camera = calibrate(tmp_path, capsys, points)
    assert code == 2 and "p.csv:5" in err and "finite" in err
    assert not camera.exists()


# --- perceive: images and camera.yaml ----------------------------------------------------------

def png_header(width: int, height: int) -> bytes:
    """A PNG signature and a valid IHDR chunk (8-bit RGB) claiming width x height, no data."""
    ihdr = struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)
    chunk = b"IHDR" + ihdr
    return (b"\x89PNG\r\n\x1a\n" + struct.pack(">I", len(ihdr)) + chunk
            + struct.pack(">I", zlib.crc32(chunk)))


def perceive(capsys: pytest.CaptureFixture, image: Path, camera: Path = CAMERA) -> tuple[int, str]:
    code = main(["perceive", str(image), "--camera", str(camera), "--json"])
    err = capsys.readouterr().err
    return code, err


@pytest.mark.parametrize("content, message", [
    (b"", "not a PNG or JPEG"),
    (b"hello, not an image", "not a PNG or JPEG"),
    (png_header(1 << 16, 1 << 15), "claims 65536x32768 pixels"),      # 2^31 pixels
    (png_header(20000, 20000), "claims 20000x20000 pixels"),          # 6.7 GB decoded
    (png_header(0, 480), "claims 0x480 pixels"),
    (png_header(640, 480), "cannot decode"),                          # a header, no pixels
    (IMAGE.read_bytes()[:3000], "cannot decode"),                     # truncated
    (b"\xff\xd8\xff\xc0\x00\x11\x08\xff\xff\xff\xff\x03", "claims 65535x65535 pixels"),
    (b"\xff\xd8\xff\xe0\x00\x10JFIF", "not a PNG or JPEG"),            # no frame header
], ids=["empty", "text", "2^31 px", "20000^2 px", "zero width", "no pixels", "truncated",
        "huge jpeg", "jpeg without frame"])
def test_a_hostile_image_is_refused_before_it_is_decoded(
        tmp_path: Path, capsys: pytest.CaptureFixture, content: bytes, message: str) -> None:
    image = tmp_path / "image.png"
    image.write_bytes(content)
    code, err = perceive(capsys, image)
    assert code == 2 and message in err, err
    assert err.count("\n") == 1 and "Traceback" not in err


def camera_with(tmp_path: Path, **changes: object) -> Path:
    data = yaml.safe_load(CAMERA.read_text())
    data.update(changes)
    path = tmp_path / "camera.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


@pytest.mark.parametrize("changes, message", [
    ({"K": [[0, 0, 0], [0, 0, 0], [0, 0, 1]]}, "K is singular"),
    ({"K": [[600, 0, 320], [1200, 0, 640], [0, 0, 1]]}, "K is singular"),
    ({"table_z": math.nan}, "table_z must be a finite"),
    ({"table_z": math.inf}, "table_z must be a finite"),
    ({"homography": [[1, 2, 3], [2, 4, 6], [0, 0, 1]]}, "homography is singular"),
    ({"cam_to_world": [[0.0] * 4] * 4}, "cam_to_world is singular"),
    ({"width": 1 << 20, "height": 1 << 20}, "at most 2^30 pixels"),
    ({"width": math.inf}, "must be numbers"),
])
def test_a_bad_camera_file_is_a_one_line_error(tmp_path: Path, capsys: pytest.CaptureFixture,
                                               changes: dict, message: str) -> None:
    code, err = perceive(capsys, IMAGE, camera_with(tmp_path, **changes))
    assert code == 2 and message in err, err
    assert err.count("\n") == 1


def test_a_binary_camera_file_is_a_one_line_error(tmp_path: Path,
                                                  capsys: pytest.CaptureFixture) -> None:
    camera = tmp_path / "camera.yaml"
    camera.write_bytes(b"\xff\xfe\x00\x81binary")
    code, err = perceive(capsys, IMAGE, camera)
    assert code == 2 and "camera.yaml" in err and err.count("\n") == 1


def test_the_committed_render_still_perceives(capsys: pytest.CaptureFixture) -> None:
    code, err = perceive(capsys, IMAGE)
    assert code == 0, err
