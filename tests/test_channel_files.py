"""Channels as files: channel.yaml and SVG drawings, the registry, and what reads them.

Through the public entry points: the loader (`load_channel`, `channel_def(FILE)`), the CLI
(`bt-gasket channels`, `--channel FILE`), the tree loader (`channel_is`), and planning
(`make_plan` on the estimate of a generated polygon).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import py_trees
import pytest
from py_trees.common import Status

from bt_gasket import blackboard as bb
from bt_gasket.cli import main
from bt_gasket.errors import TreeError
from bt_gasket.geometry import Pose2D, channel_def
from bt_gasket.geometry import channel_registry as registry
from bt_gasket.geometry.channel_files import ChannelFileError, load_channel, parse_channel
from bt_gasket.perception.channel import channel_estimate
from bt_gasket.planning import make_plan
from bt_gasket.tree import load_tree_string

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"


@pytest.fixture(autouse=True)
def clean_registry(monkeypatch: pytest.MonkeyPatch):
    monkeypatch.delenv(registry.ENV, raising=False)
    registry._reset()
    py_trees.blackboard.Blackboard.storage.clear()
    yield
    registry._reset()
    py_trees.blackboard.Blackboard.storage.clear()


def write(tmp_path: Path, text: str, name: str = "c.yaml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def polygon_yaml(name: str, points: list[tuple[float, float]], fillet: float = 0.0) -> str:
    pts = ", ".join(f"[{x}, {y}]" for x, y in points)
    return (f"name: {name}\nunits: mm\nclosed: true\ncentreline:\n  points: [{pts}]\n"
            f"  fillet: {fillet}\n")


def regular(n: int, perimeter: float = 673.0, jitter: float = 0.0, seed: int = 0):
    rng = np.random.default_rng(seed)
    angles = 2 * math.pi * np.arange(n) / n + rng.uniform(-jitter, jitter, n)
    r = perimeter / (2 * n * math.sin(math.pi / n))
    return [(round(r * math.cos(a), 2), round(r * math.sin(a), 2)) for a in angles]


def test_turtle_segments_give_the_lengths_and_bends_written(tmp_path: Path) -> None:
    c = load_channel(EXAMPLES / "my_channel.yaml")
    assert c.kind == "s_bend" and not c.closed
    arcs = 2 * 300 * math.radians(35)
    assert c.length == pytest.approx((150 + 156.6 + arcs) / 1000, abs=2e-4)
    assert c.tightest_bend == pytest.approx(0.300, rel=0.03)
    assert c.n_corners == 0 and c.corners == ()
    assert c.inner_width == pytest.approx(0.0127) and c.body_width == pytest.approx(0.0343)
    # the ends are the turtle's: straight runs along the start and end headings
    assert c.tangent_at(0.0) == pytest.approx([1.0, 0.0], abs=1e-3)
    assert c.tangent_at(1.0) == pytest.approx([1.0, 0.0], abs=1e-3)


@pytest.mark.parametrize("n", [3, 4, 5, 6])
def test_polygons_with_fillets_get_one_corner_per_vertex(tmp_path: Path, n: int) -> None:
    c = load_channel(write(tmp_path, polygon_yaml(f"poly{n}", regular(n, jitter=0.2, seed=n),
                                                  fillet=25)))
    assert c.closed and len(c.corners) == n and len(c.side_names) == n
    assert c.tightest_bend == pytest.approx(0.025, rel=0.02)
    lengths = [(b - a) * c.length for a, b in c.side_bounds()]
    assert lengths[0] == pytest.approx(max(lengths))  # corner 0 starts the longest side
    sharp = load_channel(write(tmp_path, polygon_yaml("sharp", regular(n)), "s.yaml"))
    assert len(sharp.corners) == n and sharp.tightest_bend == 0.0


def test_svg_path_data_and_svg_files(tmp_path: Path) -> None:
    square = parse_channel("name: sq\nunits: mm\nclosed: true\ncentreline:\n"
                           "  svg: M 0 0 H 170 V 170 h -170 Z\n")
    assert square.closed and len(square.corners) == 4
    assert square.length == pytest.approx(0.68, abs=1e-6)
    # an open path with a line, an arc and a cubic, drawn in mm; SVG's y is down
    arc = parse_channel("name: hook\nunits: mm\ncentreline:\n"
                        "  svg: M 0 0 L 200 0 A 150 150 0 0 0 350 -150 C 350 -250 400 -300 "
                        "450 -300\n")
    assert not arc.closed
    assert arc.length > (200 + 150 * math.pi / 2) / 1000
    assert arc.vertices[:, 1].max() - arc.vertices[:, 1].min() == pytest.approx(0.3, abs=2e-3)
    pentagon = channel_def(str(EXAMPLES / "pentagon.svg"))
    assert pentagon.kind == "pentagon" and len(pentagon.corners) == 5
    assert pentagon.length == pytest.approx(0.673, abs=0.005)


@pytest.mark.parametrize(("text", "line", "words"), [
    ("name: a\ncentreline:\n  points: [[0, 0], [1, 0]]\nbody_width: -3\n", 4,
     "body_width: Input should be greater than 0"),
    ("name: a\ncentreline:\n  segments:\n    - line: 100\n    - arc: {radius: 50}\n", 5,
     "angle"),
    ("name: a\ncentreline:\n  segment:\n    - line: 1\n", 3, "segment"),
    ("name: a\nclosed: true\nunits: mm\ncentreline:\n  segments:\n    - line: 100\n", 4,
     "end 100 units from where they start"),
    ("name: a\nunits: mm\ncentreline:\n  points: [[0, 0], [100, 0], [100, 100], [50, -50]]\n",
     3, "crosses itself"),
    ("name: a\nclosed: true\nunits: mm\ncentreline:\n  points: [[0, 0], [100, 0], [100, 100]]"
     "\n  fillet: 80\n", 4, "too large"),
    ("name: 3d\ncentreline:\n  points: [[0, 0], [1, 0]]\n", 1, "name"),
    ("name: a\ncentreline: [\n", 2, "invalid YAML"),
])
def test_bad_files_name_the_line(tmp_path: Path, text: str, line: int, words: str) -> None:
    path = write(tmp_path, text)
    with pytest.raises(ChannelFileError) as err:
        load_channel(path)
    assert err.value.line == line
    assert words in str(err.value) and str(err.value).startswith(f"{path}:{line}:")


def test_channels_command_lists_checks_and_draws(tmp_path: Path,
                                                 capsys: pytest.CaptureFixture[str]) -> None:
    thumbs = tmp_path / "thumbs"
    assert main(["channels", str(EXAMPLES / "my_channel.yaml"), str(EXAMPLES / "pentagon.svg"),
                 "--thumbnails", str(thumbs), "--json"]) == 0
    rows = {r["name"]: r for r in json.loads(capsys.readouterr().out)}
    assert list(rows) == ["straight", "curved", "trapezoid", "s_bend", "pentagon"]
    assert rows["trapezoid"]["corners"] == 4 and rows["trapezoid"]["tightest_bend_mm"] == 0.0
    assert rows["pentagon"]["corners"] == 5 and rows["s_bend"]["closed"] is False
    assert rows["straight"]["tightest_bend_mm"] is None
    import cv2

    image = cv2.imread(str(thumbs / "pentagon.png"))
    assert image is not None and image.shape == (320, 320, 3)
    assert (image.max(axis=2) < 100).mean() > 0.1  # the dark body is drawn
    bad = write(tmp_path, "name: a\ncentreline:\n  points: [[0, 0]]\n")
    assert main(["channels", str(bad)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"bt-gasket: {bad}:3:") and "\n" not in err


def test_unknown_channel_names_the_registered_ones(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["run", str(ROOT / "trees" / "binary_plus.yaml"), "--channel", "oval"]) == 2
    err = capsys.readouterr().err
    assert "--channel 'oval': unknown channel" in err and "trapezoid" in err
    assert main(["perceive", "--twin", "nope.yaml"]) == 2
    assert "no such channel file" in capsys.readouterr().err


def test_a_file_is_registered_once_and_exported_to_workers(tmp_path: Path,
                                                           monkeypatch: pytest.MonkeyPatch
                                                           ) -> None:
    path = write(tmp_path, polygon_yaml("tri", regular(3)))
    first = channel_def(str(path))
    assert channel_def("tri") is first and channel_def(str(path)) is first
    assert str(path.resolve()) in registry.os.environ[registry.ENV]
    other = write(tmp_path, polygon_yaml("tri", regular(3, jitter=0.1)), "other.yaml")
    with pytest.raises(ValueError, match="already registered"):
        channel_def(str(other))
    # a fresh process reads BT_GASKET_CHANNELS (a folder here) on its first look-up
    registry._reset()
    monkeypatch.setenv(registry.ENV, str(tmp_path / "folder"))
    (tmp_path / "folder").mkdir()
    write(tmp_path / "folder", polygon_yaml("quad", regular(4)), "q.yaml")
    assert "quad" in registry.names() and len(channel_def("quad").corners) == 4


def corner_placed(plan: bb.InsertionPlan, n: int) -> set[int]:
    """Corners (k: between side k-1 and side k) on which a placement lands."""
    out = set()
    for step in plan.steps:
        if isinstance(step, bb.PickPlace) and step.channel_s in (0.0, 1.0):
            out.add((step.segment + (1 if step.channel_s == 1.0 else 0)) % n)
    return out


@pytest.mark.parametrize("n", [3, 4, 5, 6])
def test_binary_plus_places_every_corner_of_any_polygon(tmp_path: Path, n: int) -> None:
    c = load_channel(write(tmp_path, polygon_yaml(f"p{n}", regular(n, jitter=0.15, seed=7),
                                                  fillet=20)))
    estimate = channel_estimate(c, Pose2D(0.05, -0.02, 0.3), 0.95)
    assert len(estimate.segments) == n
    for guard in (False, True):
        plan = make_plan("binary_plus", estimate, corner_guard=guard)
        assert corner_placed(plan, n) == set(range(n))
        assert {s.segment for s in plan.steps if isinstance(s, bb.PickPlace)} == set(range(n))
    uni = make_plan("unidirectional", estimate)
    assert corner_placed(uni, n) == set(range(n))


def test_open_path_of_mixed_arcs_plans_like_the_curved_one() -> None:
    c = load_channel(EXAMPLES / "my_channel.yaml")
    estimate = channel_estimate(c, Pose2D(0.0, 0.0, 0.2), 0.95)
    curved = channel_estimate(channel_def("curved"), Pose2D(0.0, 0.0, 0.2), 0.95)
    assert make_plan("binary_plus", estimate) == make_plan("binary_plus", curved)


def tree(body: str):
    return load_tree_string(f"version: 1\nroot:\n{body}", file="<test>")


def condition(params: str, definition) -> Status:
    py_trees.blackboard.Blackboard.set(bb.CHANNEL,
                                       channel_estimate(definition, Pose2D(0, 0, 0), 0.9))
    root = tree(f"  channel_is: {params}\n")
    root.tick_once()
    return root.status


def test_channel_is_branches_on_shape_not_name(tmp_path: Path) -> None:
    pent = load_channel(write(tmp_path, polygon_yaml("pent", regular(5), fillet=20)))
    registry.register(pent)
    trap, curved = channel_def("trapezoid"), channel_def("curved")
    s_bend = channel_def(str(EXAMPLES / "my_channel.yaml"))
    assert condition("{closed: true}", pent) == Status.SUCCESS
    assert condition("{closed: true}", curved) == Status.FAILURE
    assert condition("{closed: false, tighter_than: 0.35}", s_bend) == Status.SUCCESS
    assert condition("{closed: false, tighter_than: 0.35}", curved) == Status.FAILURE
    assert condition("{corners: 4}", trap) == Status.SUCCESS
    assert condition("{min_corners: 5}", trap) == Status.FAILURE
    assert condition("{min_corners: 5}", pent) == Status.SUCCESS
    assert condition("{kind: [pent, straight]}", pent) == Status.SUCCESS
    assert condition("{kind: trapezoid}", trap) == Status.SUCCESS  # `kind:` keeps working
    with pytest.raises(TreeError, match="unknown channel 'hexagon'"):
        tree("  channel_is: {kind: hexagon}\n")
    with pytest.raises(TreeError, match="at least one of"):
        tree("  channel_is: {}\n")
