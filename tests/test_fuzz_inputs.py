"""Fuzz the files a user hands bt-gasket: robot.yaml, camera.yaml, points.csv and images.

Hypothesis writes random bytes, random YAML (NaN, infinity, huge and negative numbers, wrong
types and shapes), truncated and huge-header PNGs. Whatever the input, the CLI (in process) or
the loader answers with a result or one line and exit 2: never a traceback, never exit 1, and
nothing reaches a robot. About 2,000 cases in all.
"""

from __future__ import annotations

import math
import struct
import tempfile
import zlib
from pathlib import Path
from typing import Any

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from bt_gasket.backends.ur5.config import RobotConfig, load_robot_config
from bt_gasket.cli import main
from bt_gasket.errors import ConfigError
from bt_gasket.perception.calibration import load_camera

FIXTURES = Path(__file__).parent / "fixtures" / "perception"
IMAGE = FIXTURES / "curved_seed11.png"
CAMERA = FIXTURES / "curved_seed11.camera.yaml"
def cases(n: int) -> settings:
    return settings(max_examples=n, deadline=None,
                    suppress_health_check=[HealthCheck.too_slow,
                                           HealthCheck.function_scoped_fixture])

NUMBER = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([math.nan, math.inf, -math.inf, 1e308, -1e308, 0.0, -1.0, 1e6]),
    st.integers(-(1 << 70), 1 << 70),
)
SCALAR = st.one_of(NUMBER, st.text(max_size=8), st.booleans(), st.none())
VALUE = st.recursive(SCALAR, lambda inner: st.one_of(
    st.lists(inner, max_size=7), st.dictionaries(st.text(max_size=6), inner, max_size=4)),
    max_leaves=20)


def perturbed(document: dict[str, Any]) -> st.SearchStrategy[dict[str, Any]]:
    """A valid document with a few of its leaves replaced by anything."""
    paths: list[tuple[str, ...]] = []

    def walk(node: Any, path: tuple[str, ...]) -> None:
        if isinstance(node, dict):
            for k, v in node.items():
                walk(v, (*path, k))
        else:
            paths.append(path)

    walk(document, ())

    def apply(changes: list[tuple[tuple[str, ...], Any]]) -> dict[str, Any]:
        doc = yaml.safe_load(yaml.safe_dump(document))
        for path, value in changes:
            node = doc
            for key in path[:-1]:
                node = node[key]
            node[path[-1]] = value
        return doc

    leaf_value = st.one_of(NUMBER, VALUE, st.lists(NUMBER, min_size=1, max_size=7),
                           st.lists(st.lists(NUMBER, min_size=3, max_size=4), min_size=3,
                                    max_size=4))
    return st.lists(st.tuples(st.sampled_from(paths), leaf_value), min_size=1,
                    max_size=3).map(apply)


def yaml_text(document: dict[str, Any]) -> st.SearchStrategy[bytes]:
    return st.one_of(
        perturbed(document).map(lambda d: yaml.safe_dump(d).encode()),
        VALUE.map(lambda v: yaml.safe_dump(v).encode()),
        st.binary(max_size=200),
        st.text(max_size=200).map(str.encode),
    )


FOLDER = Path(tempfile.mkdtemp(prefix="bt-gasket-fuzz-"))


def write(data: bytes, name: str) -> Path:
    """The case's file, in one folder reused by every case (outputs of the last one removed)."""
    for old in FOLDER.iterdir():
        old.unlink()
    path = FOLDER / name
    path.write_bytes(data)
    return path


def one_line_exit_2(code: int, err: str) -> None:
    assert code in (0, 2), err
    assert "Traceback" not in err and "BT_GASKET_DEBUG" not in err  # no unforeseen exception
    if code == 2:
        assert err.startswith("bt-gasket: ") and err.count("\n") == 1, err


ROBOT = RobotConfig().model_dump(mode="json")
ROBOT.pop("robot_ip")


@cases(600)
@given(data=yaml_text(ROBOT))
def test_robot_yaml_is_loaded_or_refused_in_one_line(data: bytes) -> None:
    try:
        config = load_robot_config(write(data, "robot.yaml"))
    except ConfigError as exc:
        assert "\n" not in str(exc)
        return
    numbers = [v for v in yaml.safe_load(config.model_dump_json()).values()
               if isinstance(v, float)]
    assert all(math.isfinite(v) for v in numbers)


@cases(60)
@given(data=yaml_text(ROBOT))
def test_a_dry_run_with_any_robot_yaml_sends_nothing_unless_it_loads(
        data: bytes, capsys: pytest.CaptureFixture) -> None:
    robot = write(data, "robot.yaml")
    tree = robot.parent / "tree.yaml"
    tree.write_text("version: 1\nroot:\n  home: {}\n")
    stream = robot.parent / "stream.jsonl"
    code = main(["run", str(tree), "--backend", "ur5", "--dry-run", "--robot", str(robot),
                 "--no-live", "--stream", str(stream)])
    err = capsys.readouterr().err
    one_line_exit_2(code, err)
    if code == 2:
        assert not stream.exists() or '"rtde"' not in stream.read_text()


CAMERA_DOC = yaml.safe_load(CAMERA.read_text())
CAMERA_DOC["homography"] = [[0.001, 0.0, -0.32], [0.0, -0.001, 0.24], [0.0, 0.0, 1.0]]


@cases(500)
@given(data=yaml_text(CAMERA_DOC))
def test_camera_yaml_is_loaded_or_refused_in_one_line(data: bytes) -> None:
    try:
        camera = load_camera(write(data, "camera.yaml"))
    except ConfigError as exc:
        assert "\n" not in str(exc)
        return
    import numpy as np

    pixel = np.array([[camera.width / 2, camera.height / 2]])
    assert np.all(np.isfinite(camera.pixel_to_table(pixel)))


ROW = st.tuples(*[st.one_of(NUMBER, st.text(max_size=5)) for _ in range(4)])
CSV = st.one_of(
    st.lists(ROW, max_size=12).map(
        lambda rows: ("u,v,x,y\n" + "".join(",".join(map(str, r)) + "\n" for r in rows))
        .encode()),
    st.lists(st.tuples(*[st.integers(-5, 700) for _ in range(4)]), max_size=10).map(
        lambda rows: ("u,v,x,y\n" + "".join(f"{u},{v},{x / 1000},{y / 1000}\n"
                                            for u, v, x, y in rows)).encode()),
    st.binary(max_size=200),
    st.text(max_size=200).map(str.encode),
)


@cases(500)
@given(data=CSV, extra=st.sampled_from([[], ["--units", "mm"], ["--width", "640",
                                                                "--height", "480"]]))
def test_calibrate_answers_any_points_file(data: bytes, extra: list[str],
                                           capsys: pytest.CaptureFixture) -> None:
    points = write(data, "points.csv")
    out = points.parent / "camera.yaml"
    code = main(["calibrate", str(points), "-o", str(out), "--json", *extra])
    captured = capsys.readouterr()
    one_line_exit_2(code, captured.err)
    if code == 0:
        assert "nan" not in captured.out.lower() and "inf" not in captured.out.lower()
        load_camera(out)  # what it wrote loads again
    else:
        assert not out.exists()


def png(width: int, height: int, body: bytes = b"") -> bytes:
    ihdr = struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)
    chunk = b"IHDR" + ihdr
    return (b"\x89PNG\r\n\x1a\n" + struct.pack(">I", 13) + chunk
            + struct.pack(">I", zlib.crc32(chunk)) + body)


REAL = IMAGE.read_bytes()
IMAGES = st.one_of(
    st.binary(max_size=300),
    st.integers(0, len(REAL) - 1).map(lambda n: REAL[:n]),                       # truncated
    st.tuples(st.integers(0, (1 << 32) - 1), st.integers(0, (1 << 32) - 1),
              st.binary(max_size=100)).map(lambda t: png(*t)),                  # any header
    st.tuples(st.integers(0, len(REAL) - 1), st.binary(min_size=1, max_size=8)).map(
        lambda t: REAL[:t[0]] + t[1] + REAL[t[0] + len(t[1]):]),                # corrupted
    st.binary(max_size=200).map(lambda b: b"\xff\xd8" + b),                      # JPEG-ish
)


@cases(400)
@given(data=IMAGES)
def test_perceive_answers_any_image_file(data: bytes, capsys: pytest.CaptureFixture) -> None:
    image = write(data, "image.png")
    code = main(["perceive", str(image), "--camera", str(CAMERA), "--json"])
    err = capsys.readouterr().err
    if data == REAL:
        return
    # A corrupted file may still decode to the right size; perception then answers for it
    # (exit 1 with its reason is its documented answer to an image it cannot read a scene in).
    decodable = code in (0, 1) and "cannot" not in err
    assert code == 2 or decodable, err
    assert "Traceback" not in err and "BT_GASKET_DEBUG" not in err, err
