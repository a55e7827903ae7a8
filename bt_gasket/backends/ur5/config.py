"""robot.yaml: everything the UR5 backend needs to know about one physical cell, validated.

Every field has a safe default except the robot's address; examples/robot.yaml documents each
one. A bad file is reported as one line naming the field, the value and what is allowed.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Literal

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from bt_gasket.backends.base import Pose, ToolSpec, Workspace
from bt_gasket.errors import ConfigError

Vec6 = tuple[float, float, float, float, float, float]
Vec3 = tuple[float, float, float]


class _Section(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class FramePose(_Section):
    """Where the world frame (table surface, z up) lies in the robot's base frame."""

    x: float = 0.0
    y: float = 0.42
    z: float = -0.018
    yaw: float = 0.0


class WorkspaceBox(_Section):
    """The box, in the world frame, that every commanded TCP target must lie in."""

    xmin: float = -0.50
    xmax: float = 0.50
    ymin: float = -0.45
    ymax: float = 0.35
    zmin: float = 0.0  # the table surface: nothing is commanded below it
    zmax: float = 0.45

    @model_validator(mode="after")
    def _ordered(self) -> WorkspaceBox:
        for axis in "xyz":
            lo, hi = getattr(self, f"{axis}min"), getattr(self, f"{axis}max")
            if not lo < hi:
                raise ValueError(f"{axis}min ({lo}) must be below {axis}max ({hi})")
        return self

    def as_workspace(self) -> Workspace:
        return Workspace(self.xmin, self.xmax, self.ymin, self.ymax, self.zmin, self.zmax)


class Limits(_Section):
    """Caps: a motion asking for more is refused before the robot moves."""

    max_speed: float = Field(0.25, gt=0, le=1.0)  # tool speed, m/s (moveL)
    acceleration: float = Field(1.2, gt=0, le=3.0)  # tool acceleration used for moveL, m/s^2
    max_joint_speed: float = Field(1.05, gt=0, le=3.14)  # rad/s (moveJ to home)
    joint_acceleration: float = Field(1.4, gt=0, le=5.0)  # rad/s^2
    max_force_n: float = Field(60.0, gt=0, le=150.0)  # any press, slide or measured contact
    max_press_speed: float = Field(0.02, gt=0, le=0.1)  # m/s
    max_press_travel: float = Field(0.06, gt=0, le=0.2)  # m
    max_slide_speed: float = Field(0.1, gt=0, le=0.5)  # m/s
    position_tolerance: float = Field(0.002, gt=0, le=0.02)  # arrival check of moves, m
    joint_tolerance: float = Field(0.01, gt=0, le=0.1)  # arrival check of moveJ, rad


class PressSettings(_Section):
    """The authors' press: servo down one small step per control period, stop on force."""

    control_period_s: float = Field(0.01, gt=0, le=0.05)  # the seed's 10 ms
    force_window: int = Field(4, ge=1, le=50)  # mean of the last N readings (the seed's 4)
    timeout_s: float = Field(10.0, gt=0)
    servo_lookahead_s: float = Field(0.1, ge=0.03, le=0.2)
    servo_gain: float = Field(300.0, ge=100, le=2000)


class SlideSettings(_Section):
    """URScript force mode on z while moveL follows the path (see docs/ur5.md)."""

    damping: float = Field(0.5, ge=0, le=1)  # forceModeSetDamping (the seed's 0.5)
    gain_scaling: float | None = Field(None, ge=0, le=1)  # e-Series only; None: leave as is
    z_speed_limit: float = Field(0.03, gt=0, le=0.1)  # compliant axis speed limit, m/s
    deviation_limit: float = Field(0.05, gt=0, le=0.5)  # non-compliant axes, m / rad
    blend: float = Field(0.003, ge=0, le=0.05)  # blend radius between path points, m
    settle_s: float = Field(0.05, ge=0.02, le=1.0)  # pause before entering force mode


class GripperSettings(_Section):
    """Robotiq 2F over its URCap socket, a tool digital output, or no gripper."""

    kind: Literal["robotiq", "tool_output", "none"] = "robotiq"
    host: str | None = None  # default: the robot's address
    port: int = Field(63352, ge=1, le=65535)
    timeout_s: float = Field(2.0, gt=0, le=30)
    speed: int = Field(255, ge=0, le=255)
    stroke_m: float = Field(ToolSpec.jaw_stroke, gt=0, le=0.3)  # jaw gap at position 0 (2F-85)
    open_width_m: float = Field(ToolSpec.jaw_open_width, gt=0, le=0.3)  # Release() w/o width
    require_object: bool = True  # Grasp fails when the jaws close on nothing
    output_pin: int = Field(0, ge=0, le=1)  # tool_output: which tool output
    close_level: bool = True  # tool_output: the level that closes the jaws
    actuation_time_s: float = Field(0.5, ge=0, le=5)  # tool_output: time to open or close


class CameraSettings(_Section):
    """The overhead camera and its calibration (written by `bt-gasket calibrate`)."""

    source: int | str = 0  # OpenCV VideoCapture device index or URL
    images: Path | None = None  # a folder of images instead of a live camera
    calibration: Path = Path("camera.yaml")
    warmup_frames: int = Field(5, ge=0, le=100)


class ConnectionSettings(_Section):
    frequency: float = -1.0  # RTDE frequency, Hz; -1: 500 on e-Series, 125 on CB3
    retries: int = Field(3, ge=0, le=20)  # reconnect attempts after a lost connection
    retry_delay_s: float = Field(1.0, ge=0, le=30)
    watchdog_hz: float = Field(0.0, ge=0, le=500)  # 0: off (see docs/ur5.md)
    upper_range_registers: bool = False  # when fieldbuses use the lower RTDE registers


class DryRunSettings(_Section):
    """What `--dry-run` pretends: a spring-like surface so presses and slides can end."""

    home_pose: tuple[float, float, float, float] = (0.0, -0.40, 0.30, 0.0)  # world x y z yaw
    surface_z: float = 0.0125  # world z where pretend contact begins, m
    stiffness: float = Field(20000.0, gt=0)  # N/m
    grasp_width_m: float = Field(0.0127, ge=0)


class RobotConfig(_Section):
    robot_ip: str | None = None
    world_in_base: FramePose = FramePose()
    tcp_offset: Vec6 = (0.0, 0.0, 0.17, 0.0, 0.0, 0.0)  # flange to TCP, m and rotation vector
    payload_kg: float = Field(1.0, ge=0, le=5.0)
    payload_cog: Vec3 = (0.0, 0.0, 0.06)
    home_joints: Vec6 = (-1.0758, -1.5193, -1.6563, -1.5371, 1.5727, 0.4934)
    yaw_offset: float = 0.0  # jaw closing axis relative to the tool x axis, rad
    neutral_yaw: float = 0.0  # targets are folded to within 90 deg of this (jaws are symmetric)
    workspace: WorkspaceBox = WorkspaceBox()
    limits: Limits = Limits()
    press: PressSettings = PressSettings()
    slide: SlideSettings = SlideSettings()
    gripper: GripperSettings = GripperSettings()
    camera: CameraSettings = CameraSettings()
    connection: ConnectionSettings = ConnectionSettings()
    dry_run: DryRunSettings = DryRunSettings()

    @model_validator(mode="after")
    def _home_inside(self) -> RobotConfig:
        x, y, z, _ = self.dry_run.home_pose
        if not self.workspace.as_workspace().contains(x, y, z):
            raise ValueError(f"dry_run.home_pose {self.dry_run.home_pose} lies outside workspace")
        if any(abs(q) > 2 * math.pi for q in self.home_joints):
            raise ValueError("home_joints must be radians within +-2 pi")
        return self

    @property
    def box(self) -> Workspace:
        return self.workspace.as_workspace()

    @property
    def dry_run_home(self) -> Pose:
        return Pose(*self.dry_run.home_pose)


def load_robot_config(path: str | Path | None) -> RobotConfig:
    """Read and validate robot.yaml (None: every default); ConfigError names the bad field."""
    if path is None:
        return RobotConfig()
    p = Path(path)
    try:
        raw = yaml.safe_load(p.read_text()) or {}
    except OSError as exc:
        raise ConfigError(f"{p}: cannot read robot config ({exc.strerror})") from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f":{mark.line + 1}:{mark.column + 1}" if mark else ""
        raise ConfigError(f"{p}{where}: not valid YAML") from None
    if not isinstance(raw, dict):
        raise ConfigError(f"{p}: expected a mapping of settings, got {type(raw).__name__}")
    try:
        config = RobotConfig.model_validate(raw)
    except ValidationError as exc:
        err = exc.errors()[0]
        where = ".".join(str(part) for part in err["loc"]) or "(top level)"
        shown = "input" in err and err["type"] != "missing"
        value = f" (got {_short(err['input'])})" if shown else ""
        if err["type"] == "extra_forbidden":
            raise ConfigError(f"{p}: unknown setting {where!r}; see examples/robot.yaml") from None
        raise ConfigError(f"{p}: {where}: {err['msg']}{value}") from None
    base = p.parent
    camera = config.camera
    updates = {"calibration": _relative(base, camera.calibration)}
    if camera.images is not None:
        updates["images"] = _relative(base, camera.images)
    return config.model_copy(update={"camera": camera.model_copy(update=updates)})


def _short(value: object) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _relative(base: Path, path: Path) -> Path:
    return path if path.is_absolute() else base / path
