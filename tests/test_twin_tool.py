"""The backend layer's shared parts, through the Backend protocol and make_backend: each
backend's ToolSpec, the limit checks both run, the motion handle base, the configs, and the
old import paths that now warn."""

from __future__ import annotations

import importlib
import math
import os
import subprocess
import sys
from pathlib import Path

import pytest

from bt_gasket.backends import MujocoConfig, UR5Config, make_backend
from bt_gasket.backends.base import (
    Backend,
    Home,
    MotionHandleBase,
    MoveTo,
    Pose,
    PressUntil,
    Release,
    Slide,
    Status,
    ToolSpec,
)
from bt_gasket.backends.shadow import TwinShadowBackend
from bt_gasket.backends.ur5.backend import UR5Backend
from bt_gasket.backends.ur5.config import RobotConfig
from bt_gasket.bench.scripted import run_motion
from bt_gasket.errors import ConfigError, SafetyLimitError

pytestmark = pytest.mark.twin


@pytest.fixture(scope="module")
def twin() -> Backend:
    backend = make_backend(MujocoConfig(channel="straight", seed=1,
                                        overrides={"gripper.open_width": 0.04}))
    yield backend
    backend.close()


def robot(**settings: object) -> UR5Backend:
    return UR5Backend(RobotConfig(**settings), dry_run=True).connect()


def test_each_backend_exposes_its_tool_from_its_own_settings(twin: Backend) -> None:
    assert isinstance(twin, Backend) and isinstance(twin.tool, ToolSpec)
    assert twin.tool.jaw_open_width == pytest.approx(0.04)  # the override, not the default
    assert twin.tool.pad_length == pytest.approx(ToolSpec().pad_length)
    ur5 = robot(gripper={"open_width_m": 0.05, "stroke_m": 0.07}, limits={"max_speed": 0.2})
    assert (ur5.tool.jaw_open_width, ur5.tool.jaw_stroke, ur5.tool.max_speed) == (0.05, 0.07, 0.2)
    # The twin's jaws are built from the spec: Release() opens them to its pick opening.
    result = run_motion(twin, Release())
    assert result.status == Status.SUCCESS
    assert result.info["width"] == pytest.approx(0.04, abs=2e-3)
    ur5.close()


@pytest.mark.parametrize("motion, setting", [
    (MoveTo(Pose(0.0, 0.0, 0.1), speed=0.9), "max_speed"),
    (MoveTo(Pose(0.0, 0.0, 0.1), speed=math.nan), "must be a positive number"),
    (MoveTo(Pose(0.0, math.inf, 0.1)), "not a finite point"),
    (MoveTo(Pose(0.0, 0.0, -0.05)), "outside the workspace box"),
    (PressUntil(force_n=500.0), "max_force_n"),
    (PressUntil(max_travel=1.0), "max_press_travel"),
    (Slide.along([(0.0, 0.0), (0.1, 0.0)], down_force_n=-1.0), "must be a positive number"),
    (Release(width=0.5), "Release width 0.5 m is outside"),
])
def test_both_backends_refuse_the_same_unsafe_motions(twin: Backend, motion: object,
                                                      setting: str) -> None:
    ur5 = robot()
    for backend in (twin, ur5):
        with pytest.raises(SafetyLimitError, match=setting):
            backend.start(motion)  # type: ignore[arg-type]
    ur5.close()


def test_refusals_name_the_setting_where_the_user_sets_it(twin: Backend) -> None:
    ur5 = robot()
    with pytest.raises(SafetyLimitError, match=r"limits\.max_speed = 0\.5 m/s \(robot\.yaml\)"):
        ur5.start(MoveTo(Pose(0.0, 0.0, 0.1), speed=0.6))
    with pytest.raises(SafetyLimitError, match=r"max_speed = 0\.5 m/s \(the twin's tool\)"):
        twin.start(MoveTo(Pose(0.0, 0.0, 0.1), speed=0.6))
    assert twin.start(MoveTo(Pose(0.0, 0.0, 0.1), speed=0.4)).poll()[0] == Status.RUNNING
    twin.stop()
    ur5.close()


def test_motion_handles_share_the_base_and_cancel_to_failure(twin: Backend) -> None:
    ur5 = robot()
    for backend in (twin, ur5):
        handle = backend.start(MoveTo(Pose(0.2, 0.1, 0.15), speed=0.05))
        assert isinstance(handle, MotionHandleBase)
        assert handle.poll()[0] == Status.RUNNING
        backend.advance(0.02)
        handle.cancel()
        status, feedback = handle.poll()
        assert status == Status.FAILURE and "cancelled" in feedback, feedback
        handle.cancel()  # idempotent
        assert handle.poll() == (status, feedback)
        done = run_motion(backend, Home())
        assert done.status == Status.SUCCESS, done.feedback
    ur5.close()


def test_make_backend_builds_the_shadowed_dry_run_and_refuses_bad_configs(
        tmp_path: Path) -> None:
    stream = tmp_path / "s.jsonl"
    both = make_backend(UR5Config(dry_run=True, stream=str(stream),
                                  twin=MujocoConfig(channel="curved", seed=2, settle=False)))
    try:
        assert isinstance(both, TwinShadowBackend)
        assert both.tool.source == "robot.yaml"  # the robot's caps are the ones that count
        assert both.twin.truth().channel.kind == "curved"  # type: ignore[attr-defined]
    finally:
        both.close()
    assert stream.read_text().count('"setTcp"') == 1
    with pytest.raises(ConfigError, match="--twin only goes with --dry-run"):
        make_backend(UR5Config(twin=MujocoConfig()))
    with pytest.raises(ConfigError, match=r"unknown twin parameter 'rope\.colour'"):
        make_backend(MujocoConfig(overrides={"rope.colour": 1.0}))
    with pytest.raises(ValueError, match="channel"):
        MujocoConfig(channel="round")  # type: ignore[arg-type]


@pytest.mark.parametrize("old, name, new", [
    ("bt_gasket.backends.mujoco.scene", "build_mjcf", "bt_gasket.backends.mujoco.mjcf"),
    ("bt_gasket.backends.mujoco.scenes", "along_channel", "bt_gasket.backends.mujoco.sampling"),
    ("bt_gasket.backends.mujoco.script", "run_motion", "bt_gasket.bench.scripted"),
    ("bt_gasket.backends.mujoco.calibration", "droop", "bt_gasket.bench.rope_calibration"),
    ("bt_gasket.backends.ur5.shadow", "TwinShadowBackend", "bt_gasket.backends.shadow"),
    ("bt_gasket.backends.ur5.preview", "preview", "bt_gasket.backends.preview"),
])
def test_old_import_paths_warn_and_give_the_moved_object(old: str, name: str,
                                                         new: str) -> None:
    sys.modules.pop(old, None)
    with pytest.warns(DeprecationWarning, match=new.replace(".", r"\.")):
        module = importlib.import_module(old)
    assert getattr(module, name) is getattr(importlib.import_module(new), name)


def test_old_camera_loaders_warn_and_give_the_factorys() -> None:
    from bt_gasket.backends import factory
    from bt_gasket.backends.ur5 import backend, camera

    with pytest.warns(DeprecationWarning, match="backends.factory.load_camera"):
        assert backend.load_camera is factory.load_camera
    with pytest.warns(DeprecationWarning, match="backends.factory.load_camera_model"):
        assert camera.load_camera_model is factory.load_camera_model


def _gl_after(code: str, preset: str | None) -> str:
    env = {k: v for k, v in os.environ.items() if k != "MUJOCO_GL"}
    if preset is not None:
        env["MUJOCO_GL"] = preset
    script = f"import os\n{code}\nprint(os.environ.get('MUJOCO_GL', 'unset'))"
    out = subprocess.run([sys.executable, "-c", script], env=env, capture_output=True,
                         text=True, check=True)
    return out.stdout.strip().splitlines()[-1]


def test_only_the_twin_sets_the_gl_backend_and_only_when_unset() -> None:
    robot_side = "import bt_gasket, bt_gasket.backends.ur5.backend, bt_gasket.backends.factory"
    assert _gl_after(robot_side, None) == "unset"
    assert _gl_after("import bt_gasket.backends.mujoco.physics", None) == "egl"
    assert _gl_after("import bt_gasket.backends.mujoco.physics", "osmesa") == "osmesa"
