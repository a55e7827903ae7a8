"""robot.yaml: everything the UR5 backend needs to know about one physical cell, validated.

Every field has a safe default except the robot's address; examples/robot.yaml documents each
one. A bad file is reported as one line naming the field, the value and what is allowed.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Literal

import yaml
from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    ValidationError,
    field_validator,
    model_validator,
)

from bt_gasket.backends.arm.cell import Box, CellModel, base_in_world
from bt_gasket.backends.arm.kinematics import ARMS, ArmModel, forward, matrix_pose
from bt_gasket.backends.base import Pose, ToolSpec, Workspace
from bt_gasket.backends.ur5.envelope import JOINT_LIMIT_RAD, UR5_REACH_M
from bt_gasket.errors import ConfigError

Vec6 = tuple[float, float, float, float, float, float]
Vec3 = tuple[float, float, float]

MAX_TOOL_OFFSET_M = 0.3  # a TCP or centre of gravity further from the flange is a typo
TWO_PI = 2 * math.pi


class _Section(BaseModel):
    # NaN or infinity anywhere would reach ur_rtde as a target (a NaN rotation becomes [0, 0, 0],
    # the tool pointing up), so every number must be finite.
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


class FramePose(_Section):
    """Where the world frame (table surface, z up) lies in the robot's base frame."""

    x: float = Field(0.0, ge=-UR5_REACH_M, le=UR5_REACH_M)  # the table origin is within reach
    y: float = Field(0.42, ge=-UR5_REACH_M, le=UR5_REACH_M)
    z: float = Field(-0.018, ge=-0.5, le=0.5)
    yaw: float = Field(0.0, ge=-TWO_PI, le=TWO_PI)


class WorkspaceBox(_Section):
    """The box, in the world frame, that every commanded TCP target must lie in."""

    # Each bound within the UR5's reach of the world origin (the reach about the base is
    # checked with world_in_base below, and for every target by the envelope).
    xmin: float = Field(-0.50, ge=-2 * UR5_REACH_M, le=2 * UR5_REACH_M)
    xmax: float = Field(0.50, ge=-2 * UR5_REACH_M, le=2 * UR5_REACH_M)
    ymin: float = Field(-0.45, ge=-2 * UR5_REACH_M, le=2 * UR5_REACH_M)
    ymax: float = Field(0.35, ge=-2 * UR5_REACH_M, le=2 * UR5_REACH_M)
    zmin: float = Field(0.0, ge=0.0, le=UR5_REACH_M)  # the table surface: nothing below it
    zmax: float = Field(0.45, ge=0.0, le=UR5_REACH_M)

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

    max_speed: float = Field(0.5, gt=0, le=1.0)  # tool speed, m/s (moveL)
    acceleration: float = Field(1.2, gt=0, le=3.0)  # tool acceleration used for moveL, m/s^2
    max_joint_speed: float = Field(1.05, gt=0, le=3.14)  # rad/s (moveJ to home)
    joint_acceleration: float = Field(1.4, gt=0, le=5.0)  # rad/s^2
    max_force_n: float = Field(60.0, gt=0, le=150.0)  # any press, slide or measured contact
    max_press_speed: float = Field(0.02, gt=0, le=0.1)  # m/s
    max_press_travel: float = Field(0.06, gt=0, le=0.2)  # m
    max_slide_speed: float = Field(0.1, gt=0, le=0.5)  # m/s
    position_tolerance: float = Field(0.002, gt=0, le=0.02)  # arrival check of moves, m
    joint_tolerance: float = Field(0.01, gt=0, le=0.1)  # arrival check of moveJ, rad
    # per joint (base to wrist 3) [min, max] rad, tighter than the arm's (cables); None: +-2 pi
    joint_limits: tuple[tuple[float, float], ...] | None = None
    min_manipulability: float = Field(0.002, ge=0, le=0.1)  # Yoshikawa's measure, m^3

    @field_validator("joint_limits")
    @classmethod
    def _six_ranges(cls, lims: tuple[tuple[float, float], ...] | None
                    ) -> tuple[tuple[float, float], ...] | None:
        if lims is None:
            return None
        if len(lims) != 6:
            raise ValueError(f"give 6 [min, max] ranges (base to wrist 3), not {len(lims)}")
        for i, (lo, hi) in enumerate(lims):
            if not -JOINT_LIMIT_RAD - 1e-4 <= lo < hi <= JOINT_LIMIT_RAD + 1e-4:
                raise ValueError(f"joint {i + 1}: [{lo}, {hi}] must be an increasing range "
                                 "within the UR5's +-2 pi")
        return lims

    @property
    def joint_ranges(self) -> tuple[tuple[float, float], ...]:
        return self.joint_limits or ((-JOINT_LIMIT_RAD, JOINT_LIMIT_RAD),) * 6


class PressSettings(_Section):
    """The authors' press: servo down one small step per control period, stop on force."""

    control_period_s: float = Field(0.01, gt=0, le=0.05)  # the seed's 10 ms
    force_window: int = Field(4, ge=1, le=50)  # mean of the last N readings (the seed's 4)
    timeout_s: float = Field(10.0, gt=0, le=120)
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
    frequency: float = Field(-1.0, ge=-1, le=500)  # RTDE Hz; -1: 500 on e-Series, 125 on CB3
    retries: int = Field(3, ge=0, le=20)  # reconnect attempts after a lost connection
    retry_delay_s: float = Field(1.0, ge=0, le=30)
    watchdog_hz: float = Field(0.0, ge=0, le=500)  # 0: off (see docs/ur5.md)
    upper_range_registers: bool = False  # when fieldbuses use the lower RTDE registers


class DryRunSettings(_Section):
    """What `--dry-run` pretends: a spring-like surface so presses and slides can end."""

    # world x y z yaw of the TCP at home; None: where home_joints put it (forward kinematics).
    # When given it must agree with home_joints to within HOME_POSE_TOLERANCE_M.
    home_pose: tuple[float, float, float, float] | None = None
    # world z of pretend contact (-1: none): above every shipped channel's rim (14.2 and
    # 19.1 mm) so 40 N (2 mm into the spring) is met above the lowest point a press may reach
    surface_z: float = Field(0.021, ge=-1.0, le=1.0)
    stiffness: float = Field(20000.0, gt=0, le=1e7)  # N/m
    grasp_width_m: float = Field(0.0127, ge=0, le=0.3)

    @field_validator("home_pose")
    @classmethod
    def _yaw_in_range(cls, pose: tuple[float, float, float, float] | None
                      ) -> tuple[float, ...] | None:
        if pose is not None and abs(pose[3]) > TWO_PI:
            raise ValueError(f"yaw {pose[3]} must be radians within +-2 pi")
        return pose


class BoxSettings(_Section):
    """A box in the world frame: centre, full size (m) and yaw (rad)."""

    center: Vec3
    size: tuple[float, float, float]
    yaw: float = Field(0.0, ge=-TWO_PI, le=TWO_PI)

    @field_validator("size")
    @classmethod
    def _positive(cls, size: tuple[float, float, float]) -> tuple[float, float, float]:
        if min(size) <= 0 or max(size) > 5.0:
            raise ValueError(f"{list(size)} must be three sizes in (0, 5] m")
        return size


class CellSettings(_Section):
    """The fixed bodies the arm must keep clear of (see bt_gasket/backends/arm/cell.py)."""

    # the table top at z = 0 under the whole reachable area and the robot's mount
    table: BoxSettings | None = BoxSettings(center=(0.0, -0.075, -0.02), size=(1.2, 1.05, 0.04))
    # the plate the base stands on: from the table to the base (world_in_base.z below it)
    base_mount: BoxSettings | None = BoxSettings(center=(0.0, -0.42, 0.009),
                                                 size=(0.2, 0.2, 0.018))
    # the channel body (the straight channel at the world origin); null where it moves
    channel: BoxSettings | None = BoxSettings(center=(0.0, 0.0, 0.0071),
                                              size=(0.673, 0.068, 0.0142))
    # the overhead camera, 97.1 cm above the workspace centre (the paper's ZED 2 is 175 mm wide)
    camera_mount: BoxSettings | None = BoxSettings(center=(0.0, 0.0, 0.99),
                                                   size=(0.18, 0.05, 0.04))
    obstacles: tuple[BoxSettings, ...] = ()  # anything else: poles, fixtures, walls
    clearance: float = Field(0.005, ge=0, le=0.1)  # m between any capsule and any box
    finger_length: float = Field(0.05, ge=0, le=0.3)  # jaws below the gripper body, m


HOME_POSE_TOLERANCE_M = 0.005


class RobotConfig(_Section):
    robot_ip: str | None = None
    arm: Literal["ur5", "ur5e"] = "ur5"  # the kinematic model (DH table) joints are checked on
    world_in_base: FramePose = FramePose()
    tcp_offset: Vec6 = (0.0, 0.0, 0.17, 0.0, 0.0, 0.0)  # flange to TCP, m and rotation vector
    payload_kg: float = Field(1.0, ge=0, le=5.0)  # the UR5's rated payload is 5 kg
    payload_cog: Vec3 = (0.0, 0.0, 0.06)
    # the TCP at world (0.25, -0.40, 0.30) pointing down, beside the base and out of the
    # overhead camera's view (the twin's HOME)
    home_joints: Vec6 = (0.5301, -0.9474, -1.9362, -1.8288, 1.5708, -1.0407)
    yaw_offset: float = Field(0.0, ge=-TWO_PI, le=TWO_PI)  # jaw axis from the tool x axis, rad
    neutral_yaw: float = Field(0.0, ge=-TWO_PI, le=TWO_PI)  # targets fold to within 90 deg
    workspace: WorkspaceBox = WorkspaceBox()
    limits: Limits = Limits()
    press: PressSettings = PressSettings()
    slide: SlideSettings = SlideSettings()
    gripper: GripperSettings = GripperSettings()
    camera: CameraSettings = CameraSettings()
    connection: ConnectionSettings = ConnectionSettings()
    dry_run: DryRunSettings = DryRunSettings()
    cell: CellSettings = CellSettings()

    @field_validator("tcp_offset")
    @classmethod
    def _tcp_near_flange(cls, tcp: Vec6) -> Vec6:
        if any(abs(v) > MAX_TOOL_OFFSET_M for v in tcp[:3]):
            raise ValueError(f"the TCP {list(tcp[:3])} m must lie within "
                             f"{MAX_TOOL_OFFSET_M} m of the flange on every axis")
        if math.hypot(*tcp[3:]) > math.pi:
            raise ValueError(f"the rotation vector {list(tcp[3:])} must have a norm of at most "
                             "pi rad")
        return tcp

    @field_validator("payload_cog")
    @classmethod
    def _cog_near_flange(cls, cog: Vec3) -> Vec3:
        if any(abs(v) > MAX_TOOL_OFFSET_M for v in cog):
            raise ValueError(f"{list(cog)} m must lie within {MAX_TOOL_OFFSET_M} m of the "
                             "flange on every axis")
        return cog

    @field_validator("home_joints")
    @classmethod
    def _joints_in_range(cls, q: Vec6) -> Vec6:
        if any(abs(v) > JOINT_LIMIT_RAD for v in q):
            raise ValueError(f"{list(q)} must be radians within the UR5's +-2 pi joint range")
        return q

    @model_validator(mode="after")
    def _home_inside(self) -> RobotConfig:
        home = self.home_from_joints()
        if not self.workspace.as_workspace().contains(home.x, home.y, home.z):
            raise ValueError(f"home_joints put the TCP at world ({home.x:.3f}, {home.y:.3f}, "
                             f"{home.z:.3f}) m, outside the workspace box")
        given = self.dry_run.home_pose
        if given is not None:
            off = math.dist(given[:3], (home.x, home.y, home.z))
            if off > HOME_POSE_TOLERANCE_M:
                raise ValueError(
                    f"dry_run.home_pose {list(given[:3])} lies {off:.3f} m from where "
                    f"home_joints put the TCP ({home.x:.3f}, {home.y:.3f}, {home.z:.3f}); "
                    "leave it unset to use the joints")
        self._box_within_reach()
        return self

    @property
    def arm_model(self) -> ArmModel:
        return ARMS[self.arm]

    def home_from_joints(self) -> Pose:
        """The world TCP pose home_joints give (forward kinematics with tcp_offset)."""
        from bt_gasket.backends.ur5.frames import CellFrames

        w = self.world_in_base
        frames = CellFrames(w.x, w.y, w.z, w.yaw, self.yaw_offset, self.neutral_yaw)
        return frames.to_world(matrix_pose(forward(self.arm_model, self.home_joints,
                                                   self.tcp_offset)))

    def cell_model(self) -> CellModel:
        """The arm on its mount and the cell's boxes, for the joint-space checks."""
        c, w = self.cell, self.world_in_base
        named = [(n, getattr(c, n)) for n in ("table", "base_mount", "channel", "camera_mount")]
        named += [(f"obstacle {i + 1}", b) for i, b in enumerate(c.obstacles)]
        boxes = tuple(Box(n, b.center, b.size, b.yaw) for n, b in named if b is not None)
        return CellModel(self.arm_model, base_in_world(w.x, w.y, w.z, w.yaw),
                         tuple(self.tcp_offset), boxes, c.clearance, c.finger_length)

    def _box_within_reach(self) -> None:
        """A box reaching past the arm or below the table would let the envelope pass targets
        the arm cannot reach or the tool would drive into the table."""
        w, box = self.world_in_base, self.workspace
        c, s = math.cos(w.yaw), math.sin(w.yaw)
        for x in (box.xmin, box.xmax):
            for y in (box.ymin, box.ymax):
                bx, by = w.x + c * x - s * y, w.y + s * x + c * y
                if max(abs(bx), abs(by)) > UR5_REACH_M:
                    raise ValueError(
                        f"workspace corner ({x:g}, {y:g}) lies at base ({bx:.3f}, {by:.3f}) m, "
                        f"beyond the UR5's {UR5_REACH_M} m reach of the base along an axis")
        for name in ("zmin", "zmax"):
            bz = w.z + getattr(box, name)
            if abs(bz) > UR5_REACH_M:
                raise ValueError(f"workspace.{name} lies at base z {bz:.3f} m, beyond the "
                                 f"UR5's {UR5_REACH_M} m reach")

    @property
    def box(self) -> Workspace:
        return self.workspace.as_workspace()

    @property
    def dry_run_home(self) -> Pose:
        given = self.dry_run.home_pose
        return Pose(*given) if given is not None else self.home_from_joints()


def load_robot_config(path: str | Path | None) -> RobotConfig:
    """Read and validate robot.yaml (None: every default); ConfigError names the bad field."""
    if path is None:
        return RobotConfig()
    p = Path(path)
    try:
        raw = yaml.safe_load(p.read_text(encoding="utf-8")) or {}
    except OSError as exc:
        raise ConfigError(f"{p}: cannot read robot config ({exc.strerror})") from None
    except UnicodeDecodeError:
        raise ConfigError(f"{p}: not a text file (robot.yaml is UTF-8 YAML)") from None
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
        where = ".".join(str(part) for part in err["loc"])
        shown = "input" in err and err["type"] not in ("missing", "value_error")
        value = f" (got {_short(err['input'])})" if shown else ""
        if err["type"] == "extra_forbidden":
            raise ConfigError(f"{p}: unknown setting {where!r}; see examples/robot.yaml") from None
        msg = str(err["msg"]).removeprefix("Value error, ")
        raise ConfigError(f"{p}: {where + ': ' if where else ''}{msg}{value}") from None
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
