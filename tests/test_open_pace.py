"""Robot time cut from every open-channel trial without changing what the rope meets: a
slide feels for the rope slowly only over the last millimetres, and a look leaves a press
on one line (issue 16)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import py_trees
import pytest
from py_trees.common import Status
from test_open_speed import overhead, straight

from bt_gasket import blackboard as bb
from bt_gasket.backends.base import MoveTo, Slide, ToolSpec
from bt_gasket.backends.fake import FakeBackend
from bt_gasket.geometry import channel_def
from bt_gasket.geometry.camera import Frame
from bt_gasket.geometry.frames import Pose
from bt_gasket.planning import speeds
from bt_gasket.tree import load_tree_string


class ToolFake(FakeBackend):
    """The fake backend with the default tool, which a look's pose search sizes the jaws by."""

    tool = ToolSpec()


def run_on_fake(yaml: str, start: Pose | None = None) -> FakeBackend:
    """Tick a one-skill tree on a fake backend that sees the straight channel and a gasket
    lying in it; the motions it started are on backend.started."""
    backend = ToolFake()
    if start is not None:
        backend.pose = start
    root = load_tree_string(f"version: 1\nroot:\n  {yaml}\n", file="<test>")
    for node in root.iterate():
        node.setup(backend=backend)
    board = py_trees.blackboard.Blackboard
    board.storage.clear()
    channel, gasket = straight(0.0)
    board.set(bb.CHANNEL, channel)
    board.set(bb.GASKET, gasket)
    board.set(bb.FRAME, Frame(image=np.zeros((480, 640, 3), np.uint8), camera=overhead()))
    for _ in range(2000):
        root.tick_once()
        if root.status != Status.RUNNING:
            break
        backend.advance(0.02)
    assert root.status == Status.SUCCESS, root.feedback_message
    return backend


def test_a_slide_comes_down_fast_to_just_above_a_rope_on_the_mouth() -> None:
    rim = channel_def("straight").height
    started = run_on_fake("slide: {from_s: 0.5, to_s: 0.7}").started
    moves = [m for m in started if isinstance(m, MoveTo | Slide)]
    above, down, slide = moves[:3]
    assert isinstance(above, MoveTo) and above.speed == speeds.TRAVEL
    assert above.pose.z == pytest.approx(rim + 0.025)
    assert isinstance(down, MoveTo) and down.speed == speeds.NEAR
    assert (down.pose.x, down.pose.y) == pytest.approx((above.pose.x, above.pose.y))
    assert down.pose.z == pytest.approx(rim + speeds.PRESS_SLOW_ABOVE)
    assert isinstance(slide, Slide) and slide.speed == speeds.SLIDE


def test_a_slide_without_slow_above_feels_from_the_approach_height() -> None:
    started = run_on_fake("slide: {from_s: 0.5, to_s: 0.7, slow_above: null}").started
    moves = [m for m in started if isinstance(m, MoveTo | Slide)]
    assert isinstance(moves[0], MoveTo) and isinstance(moves[1], Slide)


def test_a_look_leaves_a_press_on_one_line_and_rises_first_only_from_low() -> None:
    rim = channel_def("straight").height
    pressed = Pose(0.1, 0.0, rim + 0.025, 0.0)  # where a press lifts to
    moves = [m for m in run_on_fake("clear_view: {}", pressed).started
             if isinstance(m, MoveTo)]
    assert len(moves) == 1  # no stop straight above the press
    assert moves[0].pose.z == pytest.approx(0.12) and moves[0].joint_ok
    low = Pose(0.1, 0.0, rim + 0.005, 0.0)  # closer than any rope top may lie: up first
    rise, across = [m for m in run_on_fake("clear_view: {}", low).started
                    if isinstance(m, MoveTo)]
    assert (rise.pose.x, rise.pose.y) == pytest.approx((low.x, low.y))
    assert rise.pose.z == pytest.approx(rim + speeds.CLEAR_ABOVE_RIM)
    assert speeds.CLEAR_ABOVE_RIM > 0.013  # above a rope lying on the channel's top face
    assert across.pose == moves[0].pose


def node_times(log: Path, name: str) -> list[float]:
    """Backend seconds from RUNNING to the end of each run of the nodes called name."""
    ids: set[int] = set()
    began: dict[int, float] = {}
    out: list[float] = []
    for line in log.read_text().splitlines():
        r = json.loads(line)
        if r["event"] == "start":
            ids = {n["id"] for n in r["nodes"] if n["name"] == name}
        elif r["event"] == "status" and r["node"] in ids:
            if r["status"] == "RUNNING":
                began.setdefault(r["node"], r["t"])
            elif r["status"] in ("SUCCESS", "FAILURE"):
                out.append(r["t"] - began.pop(r["node"], r["t"]))
    return out


def test_on_the_twin_a_slide_from_where_the_last_ended_takes_under_3_s(tmp_path: Path) -> None:
    """The second of two slides starts where the first lifted: jaws, the 14 mm down at the
    near speed, 11 mm felt at 1 cm/s, 3.4 cm along at 10 cm/s and the lift took 2.6 s;
    feeling from the approach height (rim + 25 mm) took 3.7 s."""
    from bt_gasket.backends.configs import MujocoConfig
    from bt_gasket.backends.factory import make_backend
    from bt_gasket.executive import run_tree

    backend = make_backend(MujocoConfig(channel="straight", seed=0, arm="ur5"))
    root = load_tree_string("""
version: 1
include: [common.yaml]
root:
  sequence:
    children:
      - look_all: {}
      - slide: {name: first, from_s: 0.5, to_s: 0.55}
      - slide: {name: second, from_s: 0.55, to_s: 0.6}
""", file="<test>", base="trees")
    log = tmp_path / "slides.jsonl"
    try:
        result = run_tree(root, backend, time_limit=60, log_path=log)
    finally:
        backend.close()
    assert result.status == "SUCCESS", result.reason
    (second,) = node_times(log, "second")
    assert 1.5 < second < 3.0
