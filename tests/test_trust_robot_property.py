"""Property: whatever robot.yaml and the motions ask for, nothing unsafe reaches the robot
(issue 19, item 6).

Hypothesis draws robot.yaml fields and motion arguments, NaN, infinity, huge and negative
values included. The robot is the dry run behind autospec mocks of ur_rtde (and the Robotiq
fake for the jaws). The oracle here is written independently of the envelope's code (scipy for
the tool axis, the box and the UR5's reach and joint range stated again): every command the
mocks see must satisfy it, and a motion the oracle calls unsafe must send nothing.
"""

from __future__ import annotations

import math
import tempfile
from pathlib import Path
from typing import Any
from unittest import mock

import pytest
import yaml
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

rtde_control = pytest.importorskip("rtde_control")
rtde_receive = pytest.importorskip("rtde_receive")
rtde_io = pytest.importorskip("rtde_io")

from fake_robotiq import FakeRobotiq  # noqa: E402
from rtde_mocks import driven_mocks  # noqa: E402
from scipy.spatial.transform import Rotation  # noqa: E402

from bt_gasket.backends.base import (  # noqa: E402
    Grasp,
    Home,
    Motion,
    MoveTo,
    Pose,
    PressUntil,
    Release,
    Slide,
    Status,
)
from bt_gasket.backends.ur5.backend import SimulatedClock, UR5Backend  # noqa: E402
from bt_gasket.backends.ur5.config import RobotConfig, load_robot_config  # noqa: E402
from bt_gasket.backends.ur5.dryrun import DryRunRobot  # noqa: E402
from bt_gasket.backends.ur5.frames import CellFrames  # noqa: E402
from bt_gasket.backends.ur5.gripper import GripperError, RobotiqSocketGripper  # noqa: E402
from bt_gasket.backends.ur5.rtde_link import RtdeInterfaces  # noqa: E402
from bt_gasket.errors import BtGasketError, ConfigError, SafetyLimitError  # noqa: E402

REACH = 0.85  # m, the UR5 data sheet
CONE = math.radians(10.0)  # docs/ur5.md: the tool within 10 degrees of straight down
NASTY = [math.nan, math.inf, -math.inf, 1e6, -1e6, 1e300, -0.0, 0.0, -1.0, 7.0]


def numbers(default: float, spread: float) -> st.SearchStrategy[float]:
    """Mostly near the default (so many configs are valid), sometimes anything at all."""
    near = st.floats(default - spread, default + spread)
    return st.one_of(
        *[near] * 12,
        st.sampled_from(NASTY),
        st.floats(allow_nan=True, allow_infinity=True),
    )


def maybe(fields: dict[str, st.SearchStrategy]) -> st.SearchStrategy[dict[str, Any]]:
    return st.fixed_dictionaries({}, optional=fields)


def vec(defaults: tuple[float, ...], spread: float) -> st.SearchStrategy[list[float]]:
    return st.tuples(*(numbers(d, spread) for d in defaults)).map(list)


FIELDS = {
    "world_in_base": maybe({"x": numbers(0.0, 0.1), "y": numbers(0.42, 0.1),
                            "z": numbers(-0.018, 0.05), "yaw": numbers(0.0, 3.5)}),
    "yaw_offset": numbers(0.0, 3.5),
    "neutral_yaw": numbers(0.0, 3.5),
    "tcp_offset": vec((0.0, 0.0, 0.17, 0.0, 0.0, 0.0), 0.1),
    "payload_kg": numbers(1.0, 1.0),
    "payload_cog": vec((0.0, 0.0, 0.06), 0.05),
    "home_joints": vec((-1.0758, -1.5193, -1.6563, -1.5371, 1.5727, 0.4934), 1.0),
    "workspace": maybe({"xmin": numbers(-0.5, 0.2), "xmax": numbers(0.5, 0.2),
                        "ymin": numbers(-0.45, 0.05), "ymax": numbers(0.35, 0.1),
                        "zmin": numbers(0.0, 0.05), "zmax": numbers(0.45, 0.1)}),
    "limits": maybe({"max_speed": numbers(0.25, 0.2), "max_force_n": numbers(60.0, 50.0)}),
    "dry_run": maybe({"surface_z": numbers(0.0125, 0.05)}),
}
# A few fields at a time, so that many files are valid and the motions really run.
ROBOT_YAML = st.lists(st.sampled_from(sorted(FIELDS)), max_size=3, unique=True).flatmap(
    lambda keys: st.fixed_dictionaries({k: FIELDS[k] for k in keys}))

POSE = st.builds(Pose, numbers(0.0, 0.5), numbers(-0.1, 0.4), numbers(0.1, 0.12),
                 numbers(0.0, 4.0))
MOTION = st.one_of(
    st.builds(MoveTo, POSE, numbers(0.15, 0.15)),
    st.builds(PressUntil, numbers(40.0, 30.0), numbers(0.03, 0.04), numbers(0.01, 0.012)),
    st.builds(Slide.along, st.lists(st.tuples(numbers(0.0, 0.55), numbers(-0.1, 0.5)),
                                    min_size=0, max_size=3),
              numbers(20.0, 40.0), numbers(0.05, 0.1)),
    st.builds(Home, numbers(0.5, 1.0)),
    st.builds(Grasp, numbers(15.0, 30.0)),
    st.builds(Release, st.one_of(st.none(), numbers(0.04, 0.1))),
)


def frames_of(config: RobotConfig) -> CellFrames:
    w = config.world_in_base
    return CellFrames(w.x, w.y, w.z, w.yaw, config.yaw_offset, config.neutral_yaw)


def mocked_backend(config: RobotConfig, gripper: Any = None) -> tuple[UR5Backend, mock.Mock]:
    clock = SimulatedClock()
    sim = DryRunRobot(config, frames_of(config), clock.now)
    mocks = driven_mocks(sim)
    backend = UR5Backend(config, interfaces=lambda: RtdeInterfaces(*mocks), clock=clock,
                         gripper=gripper)
    return backend, mocks[0]


def flat(value: Any) -> list[float]:
    if isinstance(value, list | tuple):
        return [x for v in value for x in flat(v)]
    return [float(value)] if isinstance(value, int | float) else []


def pose_ok(vec: list[float], config: RobotConfig) -> str | None:
    """Why a base-frame TCP pose is unsafe, or None."""
    w = config.world_in_base
    dx, dy = vec[0] - w.x, vec[1] - w.y
    c, s = math.cos(w.yaw), math.sin(w.yaw)
    x, y, z = c * dx + s * dy, -s * dx + c * dy, vec[2] - w.z
    b = config.workspace
    if not (b.xmin - 1e-9 <= x <= b.xmax + 1e-9 and b.ymin - 1e-9 <= y <= b.ymax + 1e-9
            and b.zmin - 1e-9 <= z <= b.zmax + 1e-9):
        return f"world ({x}, {y}, {z}) outside the box"
    if math.dist(vec[:3], (0, 0, 0)) > REACH + 1e-9:
        return "beyond reach"
    axis = Rotation.from_rotvec(vec[3:6]).apply([0.0, 0.0, 1.0])
    if axis[2] > -math.cos(CONE) + 1e-9:
        return f"tool axis {axis} not within 10 deg of down"
    return None


def command_ok(name: str, args: tuple, config: RobotConfig) -> str | None:
    """Why a command the mock saw is unsafe, or None."""
    numbers_ = flat(list(args))
    if not all(math.isfinite(v) for v in numbers_):
        return "non-finite argument"
    lim = config.limits
    if name == "moveL":
        rows = args[0] if isinstance(args[0][0], list) else [[*args[0], args[1]]]
        for row in rows:
            why = pose_ok(list(row[:6]), config)
            if why or not 0 < row[6] <= max(lim.max_speed, lim.max_slide_speed):
                return why or f"speed {row[6]}"
    if name == "servoL":
        return pose_ok(list(args[0]), config)
    joints_bad = name == "moveJ" and (any(abs(q) > 2 * math.pi for q in args[0])
                                      or not 0 < args[1] <= lim.max_joint_speed)
    if joints_bad:
        return "joints or joint speed"
    if name == "forceMode" and math.hypot(*args[2][:3]) > lim.max_force_n:
        return "force over the cap"
    if name == "setTcp" and (len(args[0]) != 6 or max(map(abs, args[0][:3])) > 0.3):
        return "tcp offset"
    if name == "setPayload" and not 0 <= args[0] <= 5:
        return "payload"
    return None


def motion_unsafe(motion: Motion, config: RobotConfig) -> bool:
    """The oracle's own view: a motion that must be refused before anything is sent."""
    lim, b = config.limits, config.workspace
    values = flat([v for v in vars(motion).values() if v is not None]
                  + ([list(vars(motion.pose).values())] if isinstance(motion, MoveTo) else []))
    if not all(math.isfinite(v) for v in values):
        return True
    if isinstance(motion, MoveTo):
        p = motion.pose
        inside = b.xmin <= p.x <= b.xmax and b.ymin <= p.y <= b.ymax and b.zmin <= p.z <= b.zmax
        return not inside or not 0 < motion.speed <= lim.max_speed
    if isinstance(motion, PressUntil):
        return not (0 < motion.force_n <= lim.max_force_n
                    and 0 < motion.speed <= lim.max_press_speed
                    and 0 < motion.max_travel <= lim.max_press_travel)
    if isinstance(motion, Slide):
        inside = all(b.xmin <= x <= b.xmax and b.ymin <= y <= b.ymax for x, y in motion.path)
        return not (motion.path and inside and 0 < motion.down_force_n <= lim.max_force_n
                    and 0 < motion.speed <= lim.max_slide_speed)
    if isinstance(motion, Home):  # the tool's speed, m/s
        return not 0 < motion.speed <= lim.max_speed
    return False


def load(raw: dict[str, Any]) -> RobotConfig | None:
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "robot.yaml"
        path.write_text(yaml.safe_dump({"gripper": {"kind": "none"}, **raw}))
        try:
            return load_robot_config(path)
        except ConfigError as exc:
            assert "\n" not in str(exc)
            return None


def seen(control: mock.Mock) -> list[tuple[str, tuple]]:
    return [(c[0], c.args) for c in control.method_calls
            if not c[0].startswith(("is", "get"))]


def test_the_oracle_is_not_the_envelope_itself() -> None:
    """The oracle must reject what the issue showed: NaN rotations [0, 0, 0] and NaN joints."""
    config = RobotConfig()
    assert pose_ok([0.0, 0.2, 0.1, 0.0, 0.0, 0.0], config) is not None  # tool up
    assert pose_ok([0.0, 0.2, 0.1, math.pi, 0.0, 0.0], config) is None
    assert command_ok("moveJ", ([math.nan] * 6, 1.0, 1.4, True), config) is not None


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(raw=ROBOT_YAML, motions=st.lists(MOTION, min_size=1, max_size=3))
def test_nothing_unsafe_is_ever_sent(raw: dict[str, Any], motions: list[Motion]) -> None:
    config = load(raw)
    event("config refused" if config is None else "config accepted")
    if config is None:
        return  # refused with one line before any backend exists: nothing can be sent
    backend, control = mocked_backend(config)
    try:
        backend.connect()
    except BtGasketError:
        pass
    else:
        for motion in motions:
            before = len(seen(control))
            try:
                handle = backend.start(motion)
            except SafetyLimitError:
                assert len(seen(control)) == before, "a refused motion sent a command"
                event("motion refused")
                continue
            event(f"{type(motion).__name__} started")
            assert not motion_unsafe(motion, config), f"{motion} was not refused"
            for _ in range(60):
                if handle.poll()[0] != Status.RUNNING:
                    break
                try:
                    backend.advance(0.02)
                except BtGasketError:
                    break
    for name, args in seen(control):
        why = command_ok(name, args, config)
        assert why is None, f"{name}{args}: {why} (config {raw})"


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(motion=st.one_of(st.builds(Grasp, numbers(15.0, 100.0)),
                        st.builds(Release, st.one_of(st.none(), numbers(0.04, 0.2)))))
def test_the_robotiq_fake_sees_only_jaw_commands_in_range(motion: Motion) -> None:
    config = RobotConfig()
    with FakeRobotiq(object_at=200) as fake:
        settings_ = config.gripper.model_copy(update={"port": fake.port, "timeout_s": 0.5})
        config = config.model_copy(update={"gripper": settings_})
        backend, _ = mocked_backend(config, RobotiqSocketGripper(settings_, "127.0.0.1"))
        backend.connect()
        connected = list(fake.commands)
        try:
            handle = backend.start(motion)
        except SafetyLimitError:
            assert fake.commands == connected, "a refused jaw motion reached the gripper"
        else:
            for _ in range(200):
                if handle.poll()[0] != Status.RUNNING:
                    break
                try:
                    backend.advance(0.02)
                except (BtGasketError, GripperError):
                    break
        backend.close()
    for line in fake.commands:
        parts = line.split()
        if parts and parts[0] == "SET":
            for value in parts[2::2]:
                assert 0 <= int(value) <= 255, line
