"""Robot time on the open channels: no press, look or trip home where nothing is left to do,
and looks chosen for the arm the backend really has (issue 16, item 3)."""

from __future__ import annotations

import math

import numpy as np
import py_trees
import pytest
from py_trees.common import Status

from bt_gasket import blackboard as bb
from bt_gasket.backends.base import MoveTo, PressUntil, ToolSpec
from bt_gasket.backends.fake import FakeBackend
from bt_gasket.geometry import channel_def
from bt_gasket.geometry.camera import CameraModel, Frame
from bt_gasket.geometry.frames import Pose
from bt_gasket.tree import load_tree_string

DO_STEP = "version: 1\ninclude: [common.yaml]\nroot:\n  do_step: {}\n"


def overhead() -> CameraModel:
    """The twin's overhead camera: 640x480, 43 degrees tall, 0.971 m above the origin."""
    f = 240 / math.tan(math.radians(43.0) / 2)
    k = np.array([[f, 0.0, 319.5], [0.0, f, 239.5], [0.0, 0.0, 1.0]])
    cam_to_world = np.diag([1.0, -1.0, -1.0, 1.0])
    cam_to_world[2, 3] = 0.971
    return CameraModel(K=k, width=640, height=480, cam_to_world=cam_to_world)


def straight(gasket_offset: float) -> tuple[bb.ChannelEstimate, bb.GasketEstimate]:
    """The straight channel at the origin and a gasket gasket_offset (m) beside it."""
    spec = channel_def("straight")
    pts = spec.sample(101)
    channel = bb.ChannelEstimate(kind="straight", pose=bb.ChannelPose(x=0, y=0, yaw=0),
                                 centreline=pts, length=spec.length, closed=False,
                                 rim_height=spec.height, endpoints=pts[[0, -1]])
    g = pts + np.array([0.0, gasket_offset])
    return channel, bb.GasketEstimate(centreline=g, endpoints=g[[0, -1]], length=spec.length)


def tick(root: py_trees.behaviour.Behaviour, backend: FakeBackend, limit: int = 2000
         ) -> set[tuple[str, Status]]:
    """Tick to the end; every (node name, status) seen after a tick."""
    seen: set[tuple[str, Status]] = set()
    for _ in range(limit):
        root.tick_once()
        seen |= {(n.name, n.status) for n in root.iterate()}
        if root.status != Status.RUNNING:
            return seen
        backend.advance(0.02)
    raise AssertionError("still running")


def press_step(steps: list[bb.Step], gasket_offset: float, **fake: object
               ) -> tuple[py_trees.behaviour.Behaviour, FakeBackend, set[tuple[str, Status]]]:
    """do_step on a plan whose current step is the last of steps (a press at s=0.5)."""
    backend = FakeBackend(**fake)  # type: ignore[arg-type]
    root = load_tree_string(DO_STEP, file="<test>", base="trees")
    for node in root.iterate():
        node.setup(backend=backend)
    board = py_trees.blackboard.Blackboard
    board.storage.clear()
    channel, gasket = straight(gasket_offset)
    board.set(bb.CHANNEL, channel)
    board.set(bb.GASKET, gasket)
    board.set(bb.FRAME, Frame(image=np.zeros((480, 640, 3), np.uint8), camera=overhead()))
    board.set(bb.PLAN, bb.InsertionPlan(strategy="binary_plus", steps=steps,
                                        cursor=len(steps) - 1))
    return root, backend, tick(root, backend)


def statuses(root: py_trees.behaviour.Behaviour) -> dict[str, Status]:
    return {n.name: n.status for n in root.iterate()}


def test_a_press_at_a_point_its_pick_place_seated_and_still_in_the_channel_is_skipped() -> None:
    root, backend, _ = press_step([bb.PickPlace(gasket_s=0.5, channel_s=0.5),
                                   bb.Press(channel_s=0.5)], gasket_offset=0.0)
    assert root.status == Status.SUCCESS
    assert statuses(root)["seated already"] == Status.SUCCESS
    assert backend.started == []  # no press, and no look: nothing changed


def test_a_press_is_kept_where_the_gasket_left_the_channel_or_no_pick_place_seated_it() -> None:
    contact = {"PressUntil": {"contact_z": channel_def("straight").height, "peak_force": 40.0}}
    for steps, offset in (([bb.PickPlace(gasket_s=0.5, channel_s=0.5),
                            bb.Press(channel_s=0.5)], 0.03),  # the gasket moved off
                          ([bb.PickPlace(gasket_s=0.5, channel_s=0.5, seat=False),
                            bb.Press(channel_s=0.5)], 0.0),  # laid, never seated (zipper)
                          ([bb.Press(channel_s=0.5)], 0.0)):  # no pick-place before
        _, backend, seen = press_step(steps, offset, infos=contact)
        assert ("seated already", Status.FAILURE) in seen
        assert ("seated already", Status.SUCCESS) not in seen
        presses = [m for m in backend.started if isinstance(m, PressUntil)]
        assert presses, "the press step did not press"
        failure = py_trees.blackboard.Blackboard.get(bb.LAST_FAILURE)
        assert failure is not None and failure.reason  # its reason is on /last_failure


def test_clear_view_picks_its_pose_for_the_mount_the_backend_has() -> None:
    pytest.importorskip("rtde_control")
    from test_ur5_backend import make_backend, run_motion

    from bt_gasket.backends.ur5.config import RobotConfig
    from bt_gasket.skills.clear_view import DEFAULT_CELL, look_pose, region_of

    channel, gasket = straight(0.06)
    region = region_of(channel, gasket)
    pressed = Pose(-0.1, 0.0, channel.rim_height + 0.025, 0.0)  # the base's links shade it
    default = look_pose(overhead(), region, pressed, ToolSpec(), z=channel.rim_height,
                        cell=DEFAULT_CELL)
    reached = []
    for mount in ({}, {"x": -0.15}):
        config = RobotConfig(gripper={"kind": "none"}, world_in_base=mount)
        backend, _ = make_backend(config)
        root = load_tree_string("version: 1\nroot:\n  clear_view: {}\n", file="<test>")
        root.setup(backend=backend)
        board = py_trees.blackboard.Blackboard
        board.storage.clear()
        assert run_motion(backend, MoveTo(pressed, 0.25))[0] == Status.SUCCESS
        board.set(bb.CHANNEL, channel)
        board.set(bb.GASKET, gasket)
        board.set(bb.FRAME, Frame(image=np.zeros((480, 640, 3), np.uint8), camera=overhead()))
        for _ in range(3000):
            root.tick_once()
            if root.status != Status.RUNNING:
                break
            backend.advance(0.02)
        assert root.status == Status.SUCCESS, root.feedback_message
        want = look_pose(overhead(), region, pressed, backend.tool, z=channel.rim_height,
                         cell=backend.arm_cell)
        assert want is not None
        tcp = backend.tcp_pose()
        assert (tcp.x, tcp.y) == pytest.approx((want.x, want.y), abs=1e-3)
        reached.append((tcp.x, tcp.y))
    assert default is not None
    assert reached[0] == pytest.approx((default.x, default.y), abs=1e-3)  # the default mount
    assert math.dist(reached[0], reached[1]) > 0.01  # another mount: another pose


def test_a_press_comes_down_fast_and_slows_only_just_above_a_rope_on_the_mouth() -> None:
    from bt_gasket.planning import speeds

    rim = channel_def("straight").height
    contact = {"PressUntil": {"contact_z": rim - 0.0005, "peak_force": 41.0}}
    _, backend, _ = press_step([bb.Press(channel_s=0.5)], 0.0, infos=contact)
    moves = [m for m in backend.started if isinstance(m, MoveTo | PressUntil)]
    above, down, press = moves[:3]
    assert isinstance(above, MoveTo) and above.speed == speeds.TRAVEL
    assert above.pose.z == pytest.approx(rim + 0.025)
    assert isinstance(down, MoveTo) and down.speed == speeds.NEAR
    assert down.pose.z == pytest.approx(rim + speeds.PRESS_SLOW_ABOVE)
    # slow only over the last ones: a rope resting on the mouth is met at up to rim + 9.5 mm
    assert 0.0095 < speeds.PRESS_SLOW_ABOVE <= 0.012
    assert isinstance(press, PressUntil) and press.speed == speeds.PRESS_CONTACT == 0.01
    assert press.force_n == 40.0
    assert press.max_travel == pytest.approx(speeds.PRESS_SLOW_ABOVE + 0.0015)
    seated = py_trees.blackboard.Blackboard.get(bb.LAST_PRESS)
    assert seated.reached and seated.contact_z == pytest.approx(rim - 0.0005)
