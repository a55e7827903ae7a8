"""The twin's physical parameters, in one place, each with the reason for its value.

docs/twin.md gives the sources and a sensitivity table; change a value here, not in the scene
builder, so every module (scene, motions, metrics, docs) agrees on it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Any

from bt_gasket.backends.base import ToolSpec
from bt_gasket.geometry.channels import GasketSpec

# The cell's tool (base.py) sizes the twin's jaws; these are the twin's own caps on it.
TOOL = ToolSpec()
TWIN_MAX_SPEED = 0.5  # m/s, a UR5 tool speed well inside its limits for this cell
TWIN_MAX_FORCE = 120.0  # N: a press or slide past this is stopped (a UR5's protective limit)
TWIN_MAX_TRAVEL = 0.2  # m: a press may travel at most the cell's working height
TWIN_RELEASE_SPARE = 0.02  # m a Release may open past the pick opening


@dataclass(frozen=True)
class RopeParams:
    """The gasket: 26.5 in of 0.5 in braided nylon rope, 65 g (the paper's)."""

    length: float = GasketSpec().length
    mass: float = GasketSpec().mass
    # Collision radius 0.15 mm over the 6.35 mm half-groove: the interference that makes the
    # rope rest on the mouth until pressed and stay in once pressed (in our MuJoCo tests a
    # 6.35 mm rope fell in by itself and a 6.8 mm one jammed at the mouth).
    radius: float = 0.0065
    # 121 vertices (5.6 mm apart, a `direct` flexcomp): the tightest bend of any shipped
    # channel is the rope's axis round a sharp island corner, rho = 6.35 mm, where a chord of
    # length l falls inside the bend by l^2 / (8 rho): 0.62 mm here (5.6 mm at 41 vertices,
    # which put a seated corner 5 mm inside the wall). 114 vertices is the fewest under the
    # 6 mm / 1 mm bounds; 121 is the resolution every fidelity check was made at.
    vertices: int = 121
    # Young's modulus of the rod model, chosen for its bending stiffness EI = E pi r^4 / 4:
    # the droop test (a 20 cm overhang clamped level) is the calibration, 12.09 cm as the
    # 41-vertex rope drooped, the 10-15 cm a hand droop test of 0.5 in braided nylon rope
    # shows (EI of order 1e-3 N m^2). 0.85e6 Pa (EI = 1.19e-3 N m^2) droops 12.14 cm at 121
    # vertices with inextensible edges (rope.py: the edges' solimp; with MuJoCo's default
    # edge solimp the light vertices let a held rope stretch 2.5 %, which had added to the
    # droop: 1e6 gave 12.74 cm and 1.07e6 12.09 cm that way).
    young: float = 0.85e6
    poisson: float = 0.3
    damping: float = 0.01
    # Bend hysteresis (plasticity.py): the rest curvature follows the current one wherever
    # they differ by more than this, 1/m; 0 = purely elastic. Nobody has measured it for this
    # rope, so every trapezoid table carries the band elastic / 30 / 20 / 10. 20 /m because:
    # a braid keeps part of a bend (a dropped gasket lies in curves, it does not spring
    # straight), so not elastic; the paper's robot saw corners unseat inserted stretches, so
    # it springs back noticeably, so not tiny; and the droop test that calibrates EI bends the
    # rope at most w L^2 / (2 EI) = 15.9 /m at the clamp, which must stay elastic for that
    # calibration to hold: 20 /m is the lowest value of the band above it (10 /m would yield
    # in the droop test). At a seated corner (157 /m) it springs back 13 %.
    yield_curvature: float = 20.0
    # Low on purpose: MuJoCo takes the larger of the two frictions of a pair, so the table,
    # channel and pads set each pair's coefficient.
    friction: float = 0.1


@dataclass(frozen=True)
class FrictionParams:
    """Coulomb coefficients of the rope against each surface (pairwise max with rope's)."""

    table: float = 0.8  # nylon braid on a cotton tablecloth: 0.6-1.0
    channel: float = 0.3  # nylon on 3D-printed PLA / ABS: 0.2-0.35
    pad: float = 1.0  # rubber gripper pads on nylon: 0.8-1.2
    tip: float = 0.3  # the hard plastic jaw tips that press the rope into the groove


# The braid is compliant across its section, so the 0.15 mm interference of rope.radius (and
# the 0.62 mm chord inset round a sharp island corner) is taken by a soft layer on the walls:
# impedance 0.88 at first touch, stiffening to 0.999 over 3 mm. A contact's steady squeeze is
# about m k d^2 x / (1 - d) (MuJoCo's regularised constraint), so 1 - d sets it: a seated rope
# at rest is pressed on with 4.8 N summed instead of 140 N (stiff, d 0.99), under its 0.64 N
# weight times ten, while a rope laid on the mouth still rests on it and a 40 N press still
# seats it. 0.85 (3.6 N) diverged in 1 of 30 stability runs, a press on a trapezoid corner
# snapping the squeezed rope through (so did 0.85 over 1 mm, and 0.85 with impratio 1).
SOFT_SECTION: tuple[float, float, float, float, float] = (0.88, 0.999, 0.003, 0.5, 2.0)


@dataclass(frozen=True)
class SolverParams:
    """MuJoCo options: the ones that kept a 40 N press from crushing through the rope."""

    # 4 ms: twice the spike's 2 ms, for 2x the real-time factor in contact. MuJoCo needs
    # solref time constants of at least 2 dt, hence 0.008. Against 2 ms / 0.004 a 40 N
    # press ends 0.05 mm lower and seats the same vertices (docs/twin.md, sensitivity).
    timestep: float = 0.004
    iterations: int = 50
    solver: str = "Newton"
    # Contact stiffness: MuJoCo's default solref/solimp let 40 N push a 1.6 g vertex
    # 30 mm into the finger; these give about 1 mm at 80 N. Set on every geom, since
    # equal-priority pairs average them; the rope's edge constraints use the same solref.
    solref: tuple[float, float] = (0.008, 1.0)
    solimp: tuple[float, float, float, float, float] = (0.99, 0.999, 0.0005, 0.5, 2.0)
    # The channel walls' and corner pieces' contacts (the channel's priority makes them
    # govern every pair it is in; the floor keeps `solimp`, so a press still stops on it):
    # the soft section layer above. Stiff walls (solimp) jam a seated rope (140 N).
    wall_solimp: tuple[float, float, float, float, float] = SOFT_SECTION
    impratio: float = 10.0




@dataclass(frozen=True)
class GripperParams:
    """A parallel-jaw gripper whose jaws close along the tool x axis (base.py convention)."""

    open_width: float = TOOL.jaw_open_width  # pick opening; 72 mm put the pads on the walls
    pad_half: tuple[float, float, float] = (
        TOOL.pad_thickness / 2, TOOL.pad_length / 2, TOOL.pad_height / 2)  # 8 x 24 x 14 mm
    tip_height: float = TOOL.tip_height  # the tips below the pads, 9 mm across when closed
    tip_half_thickness: float = TOOL.tip_thickness / 2
    close_overtravel: float = 0.005  # close target past contact: ~11 N squeeze on the rope
    pad_kp: float = 1000.0
    # The jaw drive's reflected inertia (a geared gripper): it also makes the closed-limit
    # stop stiff, since MuJoCo scales constraint stiffness with the effective mass.
    jaw_armature: float = 0.5
    jaw_damping: float = 45.0  # about critical for kp with the armature
    pad_force: float = 15.0
    hand_mass: float = 0.5
    # A pick misses when the closed gap is below this: the jaws met with no rope between.
    missed_gap: float = 0.004


def twin_tool(gripper: GripperParams) -> ToolSpec:
    """The twin's ToolSpec: its jaws as built (overrides included) and the twin's caps."""
    px, py, pz = gripper.pad_half
    return ToolSpec(
        jaw_open_width=gripper.open_width,
        jaw_stroke=gripper.open_width + TWIN_RELEASE_SPARE,
        pad_thickness=2 * px, pad_length=2 * py, pad_height=2 * pz,
        tip_height=gripper.tip_height, tip_thickness=2 * gripper.tip_half_thickness,
        max_speed=TWIN_MAX_SPEED, max_home_speed=TWIN_MAX_SPEED,
        max_press_speed=TWIN_MAX_SPEED, max_slide_speed=TWIN_MAX_SPEED,
        max_force_n=TWIN_MAX_FORCE, max_press_travel=TWIN_MAX_TRAVEL,
        source="the twin's tool",
    )


@dataclass(frozen=True)
class TwinParams:
    """Everything physical the twin is built from."""

    rope: RopeParams = RopeParams()
    friction: FrictionParams = FrictionParams()
    solver: SolverParams = SolverParams()
    gripper: GripperParams = GripperParams()


def with_overrides(params: TwinParams, overrides: dict[str, Any]) -> TwinParams:
    """TwinParams with dotted overrides such as {"rope.young": 1e5, "friction.table": 0.5}.

    For a tuple setting (solver.solref, solver.solimp, solver.wall_solimp) the value replaces
    its first element.
    """
    groups = {f.name: getattr(params, f.name) for f in fields(params)}
    for key, value in overrides.items():
        group_name, _, field_name = key.partition(".")
        known = {f.name for f in fields(groups[group_name])} if group_name in groups else set()
        if field_name not in known:
            allowed = sorted(f"{g}.{f.name}" for g, obj in groups.items() for f in fields(obj))
            raise ValueError(f"unknown twin parameter {key!r}; expected one of {allowed}")
        current = getattr(groups[group_name], field_name)
        if isinstance(current, str):
            raise ValueError(f"twin parameter {key!r} is not a number; it cannot be overridden")
        number = float(value)
        if not math.isfinite(number) or number < 0 or (number == 0 and field_name in _POSITIVE):
            low = "> 0" if field_name in _POSITIVE else ">= 0"
            raise ValueError(f"twin parameter {key!r} must be a finite number {low}, got {value}")
        # A tuple (solref, solimp) takes the value as its first element.
        new = (float(value), *current[1:]) if isinstance(current, tuple) else type(current)(value)
        groups[group_name] = _replace(groups[group_name], **{field_name: new})
    return TwinParams(**groups)


# Settings for which zero makes no physical sense (a massless rope, a zero time step).
_POSITIVE = frozenset({"length", "mass", "radius", "vertices", "young", "timestep", "iterations",
                       "open_width", "pad_kp", "pad_force", "hand_mass", "solref"})


def _replace(obj: Any, **changes: Any) -> Any:
    from dataclasses import replace

    return replace(obj, **changes)
