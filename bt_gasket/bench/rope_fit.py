"""Rope calibration: the user's three bench tests simulated in the twin, and a fit per setting.

Each test is rebuilt from the twin's own pieces (rope.py's flexcomp, plasticity.py's bending
law, walls.py's groove, params.py's solver settings), so it follows whatever rope the
parameters describe, and each setting is found by a 1-D root find (scipy's brentq) on the
one twin setting the test depends on:

* droop (a level-clamped overhang's tip drop) -> rope.young, which with rope.radius sets the
  rod's bending stiffness EI = E pi r^4 / 4. Each overhang is fitted on its own; a linear
  (Euler-Bernoulli) rope gives the same EI at every overhang, so they must agree within
  EI_TOLERANCE, else the fit names the one that does not.
* pin bend (bent round a pin, released with nothing holding it) -> rope.yield_curvature: the
  bend kept is what the elasto-plastic law keeps; it springs back by about the yield
  curvature times the bent length. Measured on a smooth surface, so the twin runs it with
  no gravity (no friction holds the shape).
* press-in (a straight piece pressed evenly into a straight groove) -> rope.radius, relative
  to the groove's half-width: the interference. The force on the presser while the piece
  slides in is the walls' friction on its squeezed section, and the squeeze is set by how far
  the collision radius overlaps the walls (0.1 mm more interference is about twice the force
  at the default). The wall's contact softness (solver.wall_solimp) shapes the same curve,
  but it is shared by every channel contact (floor, corner pieces, presses and slides) and is
  a solver setting; the interference is the rope's own and acts only between the walls.

The rod's damping is raised for the tests (scaled with 1 / sqrt(E), about critical for the
slowest mode): statics do not depend on it, and the tests settle in well under a second.
`python -m bt_gasket.bench.rope_fit` prints the round trip of docs/results.md.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from bt_gasket.backends.mujoco.param_files import FittedSetting
from bt_gasket.backends.mujoco.params import TwinParams, with_overrides
from bt_gasket.bench.rope_measurements import Droop, Measurements, PinBend, PressIn, RopeSize
from bt_gasket.errors import ConfigError
from bt_gasket.geometry.channels import Pose2D, straight

__all__ = ["EI_TOLERANCE", "Calibration", "NonlinearDroopError", "calibrate", "check_linear",
           "droop_drop", "elastica_drop", "fit_interference", "fit_yield", "fit_young",
           "pin_residual", "press_in_force", "report", "simulate_measurements"]

EI_TOLERANCE = 0.20  # each overhang's EI within 20 % of their geometric mean
TWIN_GROOVE_HALF = straight().inner_width / 2  # every shipped channel's 0.5 in groove
YOUNG_RANGE = (10**3.5, 1e9)  # Pa: from a limp string to a stiff hose
MAX_INTERFERENCE = 0.003  # m: the soft section layer's width; stiff walls take the cap by 1 mm
PRESS_SPEED = 0.02  # m/s: slow enough that the force is the static one
PRESS_CAP = 250.0  # N: the press stops there (past any measurement's 200 N)
ELASTIC_BELOW_DEG = 0.5  # a residual under this is "it sprang back fully"


class NonlinearDroopError(ConfigError):
    """The overhangs give different stiffnesses: a misreading, or a rope that is not linear."""


@dataclass(frozen=True)
class Calibration:
    """The fitted settings (in fitting order), each overhang's own young, and warnings."""

    settings: dict[str, FittedSetting]
    young_per_overhang: dict[float, float] = field(default_factory=dict)  # cm -> Pa
    warnings: tuple[str, ...] = ()

    def overrides(self) -> dict[str, float]:
        return {key: s.value for key, s in self.settings.items()}


# --- the experiments -------------------------------------------------------------------------


def _piece(params: TwinParams, length: float, vertices: int, **changes: float) -> TwinParams:
    """params with the rope cut to a piece of this length (same weight per metre)."""
    rope = params.rope
    piece = dataclasses.replace(rope, length=length, vertices=vertices,
                                mass=rope.mass / rope.length * length, **changes)
    return dataclasses.replace(params, rope=piece)


def _damping(young: float, at_1mpa: float) -> float:
    return float(np.clip(at_1mpa * math.sqrt(1e6 / young), 1e-3, 5.0))


def droop_drop(params: TwinParams, overhang: float) -> float:
    """Drop (m) of the tip of a level-clamped overhang of this length (m), at rest.

    The overhang is cut into whole segments about the twin's spacing long, and two clamped
    vertices set the slope at the clamp's edge (as rope.droop does).
    """
    import mujoco

    from bt_gasket.backends.mujoco.rope import flexcomp_xml

    spacing = params.rope.length / (params.rope.vertices - 1)
    segments = max(2, round(overhang / spacing))
    step = overhang / segments
    piece = _piece(params, (segments + 1) * step, segments + 2,
                   damping=_damping(params.rope.young, 0.1))
    flex = flexcomp_xml(piece, 1.0, "1 1 1 1").replace("</flexcomp>", '<pin id="0 1"/></flexcomp>')
    flex = flex.replace('<contact condim="3"', '<contact contype="0" conaffinity="0" condim="3"')
    xml = (f'<mujoco><option timestep="{params.solver.timestep}" integrator="discrete"/>'
           f"<worldbody>{flex}</worldbody></mujoco>")
    model = mujoco.MjModel.from_xml_string(xml)
    data = mujoco.MjData(model)
    chunk = max(1, round(0.1 / model.opt.timestep))
    previous = math.inf
    for _ in range(60):  # at most 6 s; a test settles in well under 1 s
        mujoco.mj_step(model, data, nstep=chunk)
        drop = float(data.flexvert_xpos[1, 2] - data.flexvert_xpos[-1, 2])
        if abs(drop - previous) < 1e-5:
            break
        previous = drop
    return drop


def pin_residual(params: TwinParams, pin_diameter: float = 0.0127,
                 bend_deg: float = 106.0) -> float:
    """Degrees of bend kept by a rope bent round a pin (m) and released with no forces.

    The bend is laid on the twin's rod as the wrap gives it: its arc of radius pin radius
    plus rope radius turns over whole vertices (at least one); it is held (the plastic law
    applied to the held shape), then released and left to come to rest.
    """
    import mujoco

    from bt_gasket.backends.mujoco.plasticity import bend_plasticity
    from bt_gasket.backends.mujoco.rope import RopeState, flexcomp_xml

    rope = params.rope
    spacing = rope.length / (rope.vertices - 1)
    theta = math.radians(bend_deg)
    arc = max(1, round(theta * (pin_diameter / 2 + rope.radius) / spacing))
    leg = max(6, math.ceil(0.06 / spacing))
    n = 2 * leg + arc + 1
    piece = _piece(params, (n - 1) * spacing, n, damping=_damping(rope.young, 0.05))
    flex = flexcomp_xml(piece, 0.5, "1 1 1 1")
    flex = flex.replace('<contact condim="3"', '<contact contype="0" conaffinity="0" condim="3"')
    xml = (f'<mujoco><option timestep="{params.solver.timestep}" integrator="discrete" '
           f'gravity="0 0 0"/><worldbody>{flex}</worldbody></mujoco>')
    model = mujoco.MjModel.from_xml_string(xml)
    data = mujoco.MjData(model)
    state = RopeState(model)
    heading = np.zeros(n - 1)
    for j in range(arc):
        heading[leg + j:] += theta / arc
    xy = np.vstack([[0.0, 0.0], np.cumsum(spacing * np.column_stack(
        [np.cos(heading), np.sin(heading)]), axis=0)])
    state.set_positions(data, np.column_stack([xy - xy.mean(axis=0), np.full(n, 0.5)]))
    plastic = bend_plasticity(model, state, rope.yield_curvature)
    if plastic is not None:
        plastic.step(data)  # the hold: the held bend yields before it is let go

    def angle() -> float:
        v = state.positions(data)
        a, b = v[leg - 1] - v[0], v[-1] - v[leg + arc + 1]
        cos = float(a @ b / np.linalg.norm(a) / np.linalg.norm(b))
        return math.degrees(math.acos(max(-1.0, min(1.0, cos))))

    chunk = max(1, round(0.1 / model.opt.timestep))
    previous = math.inf
    for _ in range(40):  # at most 4 s
        for _ in range(chunk):
            mujoco.mj_step(model, data)
            if plastic is not None:
                plastic.step(data)
        now = angle()
        if abs(now - previous) < 0.02:
            break
        previous = now
    return now


def press_in_force(params: TwinParams, groove_width: float = 0.0127,
                   piece_length: float = 0.10, interference: float | None = None) -> float:
    """Peak force (N) on a flat bar pressing a straight piece evenly into a straight groove.

    The twin's own groove section and contact settings; the piece is laid on the mouth, and
    the bar (narrower than the groove) goes down at PRESS_SPEED until the rope is 1 mm off
    the floor. `interference` (m) sets the rope's radius over this groove's half-width; by
    default it is the twin's (rope.radius over the twin's 0.5 in groove).
    """
    import mujoco

    from bt_gasket.backends.mujoco.rope import RopeState, flexcomp_xml
    from bt_gasket.backends.mujoco.walls import channel_mjcf

    rope, sol = params.rope, params.solver
    delta = rope.radius - TWIN_GROOVE_HALF if interference is None else interference
    radius = groove_width / 2 + delta
    spacing = rope.length / (rope.vertices - 1)
    segments = max(2, round(piece_length / spacing))
    piece = _piece(params, piece_length, segments + 1, radius=radius)
    channel = dataclasses.replace(straight(), inner_width=groove_width,
                                  vertices=np.array([[-piece_length, 0.0], [piece_length, 0.0]]))
    assets, walls = channel_mjcf(channel, Pose2D(0.0, 0.0, 0.0), params.friction.channel,
                                 sol.wall_solimp)
    z0 = channel.height + radius + 0.0005
    bar_half = (piece_length / 2 + 0.01, min(0.005, 0.4 * groove_width), 0.002)
    bar_z = z0 + radius + bar_half[2] + 0.002
    contact = (f'solref="{" ".join(f"{v:g}" for v in sol.solref)}" '
               f'solimp="{" ".join(f"{v:g}" for v in sol.solimp)}"')
    xml = f"""<mujoco>
      <option timestep="{sol.timestep}" integrator="discrete" solver="{sol.solver}"
              iterations="{sol.iterations}" cone="elliptic" impratio="{sol.impratio}"/>
      <asset><material name="channel"/>{assets}</asset>
      <default><geom {contact} friction="0.5 0.005 0.0001"/></default>
      <worldbody>{walls}
        <body name="bar" mocap="true" pos="0 0 {bar_z}">
          <geom name="bar" type="box" size="{" ".join(f"{v:g}" for v in bar_half)}"
                friction="{params.friction.tip} 0.005 0.0001"/></body>
        {flexcomp_xml(piece, z0, "1 1 1 1")}
      </worldbody></mujoco>"""
    model = mujoco.MjModel.from_xml_string(xml)
    data = mujoco.MjData(model)
    state = RopeState(model)
    bar = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "bar")
    mujoco.mj_step(model, data, nstep=round(0.3 / model.opt.timestep))  # it rests on the mouth
    floor = channel.floor_z
    wrench = np.zeros(6)
    peak = 0.0
    z = bar_z
    while float(state.positions(data)[:, 2].min()) - radius > floor + 0.001:
        z -= PRESS_SPEED * model.opt.timestep
        data.mocap_pos[0, 2] = z
        mujoco.mj_step(model, data)
        force = 0.0
        for i in range(data.ncon):
            if bar in (data.contact[i].geom[0], data.contact[i].geom[1]):
                mujoco.mj_contactForce(model, data, i, wrench)
                force += float(wrench[0])
        peak = max(peak, force)
        if peak > PRESS_CAP or z < floor:
            break
    return peak


# --- the fits --------------------------------------------------------------------------------


def _brentq(f: Callable[[float], float], lo: float, hi: float, xtol: float) -> float:
    from scipy.optimize import brentq

    return float(brentq(f, lo, hi, xtol=xtol, rtol=1e-6))


def _with(params: TwinParams, **rope: Any) -> TwinParams:
    return dataclasses.replace(params, rope=dataclasses.replace(params.rope, **rope))


def fit_young(params: TwinParams, droops: list[Droop]) -> tuple[float, dict[float, float]]:
    """The young of each overhang (cm -> Pa) and their geometric mean."""
    each: dict[float, float] = {}
    lo, hi = (math.log10(v) for v in YOUNG_RANGE)
    for d in droops:
        overhang, target = d.overhang_cm / 100, d.drop_cm / 100

        def gap(log_e: float, overhang: float = overhang, target: float = target) -> float:
            return droop_drop(_with(params, young=10**log_e), overhang) - target

        low, high = gap(lo), gap(hi)
        if low < 0 or high > 0:
            raise ConfigError(
                f"droop at {d.overhang_cm:g} cm: a drop of {d.drop_cm:g} cm is outside what "
                f"the twin's rope gives ({100 * (high + target):.2f} to "
                f"{100 * (low + target):.2f} cm for young {YOUNG_RANGE[0]:.0e} to "
                f"{YOUNG_RANGE[1]:.0e} Pa)")
        each[d.overhang_cm] = 10 ** _brentq(gap, lo, hi, xtol=1e-3)
    mean = float(np.exp(np.mean(np.log(list(each.values())))))
    return mean, each


def check_linear(each: dict[float, float], mean: float, droops: list[Droop],
                 accept: bool) -> str | None:
    """None when every overhang's EI is within EI_TOLERANCE of the mean; else the message
    naming the worst one (raised unless accepted)."""
    worst = max(each, key=lambda k: abs(math.log(each[k] / mean)))
    off = each[worst] / mean - 1
    if abs(off) <= EI_TOLERANCE:
        return None
    drop = next(d.drop_cm for d in droops if d.overhang_cm == worst)
    listing = ", ".join(f"{k:g} cm: {v:.3g} Pa" for k, v in each.items())
    message = (f"droop: the {worst:g} cm overhang (drop {drop:g} cm) disagrees: its EI is "
               f"{100 * off:+.0f} % from the mean of all overhangs, over the "
               f"{100 * EI_TOLERANCE:.0f} % a linear rope allows (young {listing}); measure it "
               "again, or pass --accept-nonlinear to use the mean")
    if not accept:
        raise NonlinearDroopError(message)
    return message


def fit_interference(params: TwinParams, press: PressIn) -> tuple[float, float, str | None]:
    """(interference m, residual N, warning): the interference giving the measured force."""
    width, length = press.groove_width_mm / 1000, press.piece_length_cm / 100

    def gap(delta: float) -> float:
        return press_in_force(params, width, length, delta) - press.force_n

    low = gap(0.0)
    if low >= 0:  # even a rope that just fits needs this force: no interference
        return 0.0, low, (f"press_in: {press.force_n:g} N is at or below what a rope that just "
                          f"fits the groove takes in the twin ({low + press.force_n:.2f} N); "
                          "interference 0")
    if gap(MAX_INTERFERENCE) <= 0:
        raise ConfigError(f"press_in: {press.force_n:g} N is more than the twin takes at "
                          f"{1000 * MAX_INTERFERENCE:g} mm interference; check the groove "
                          "width and the reading")
    delta = _brentq(gap, 0.0, MAX_INTERFERENCE, xtol=2e-7)
    return delta, gap(delta), None


def fit_yield(params: TwinParams, pin: PinBend) -> tuple[float, float]:
    """(yield curvature 1/m, residual degrees); 0 for a rope that springs back fully."""
    d, bend = pin.pin_diameter_mm / 1000, pin.bend_deg
    if pin.residual_deg < ELASTIC_BELOW_DEG:
        return 0.0, pin_residual(_with(params, yield_curvature=0.0), d, bend) - pin.residual_deg

    def gap(kappa: float) -> float:
        return pin_residual(_with(params, yield_curvature=kappa), d, bend) - pin.residual_deg

    spacing = params.rope.length / (params.rope.vertices - 1)
    arc = max(1, round(math.radians(bend) * (d / 2 + params.rope.radius) / spacing))
    hi = 1.2 * math.radians(bend) / (arc * spacing)  # past it the bend springs back fully
    lo = 1e-3
    if gap(lo) < 0:  # keeps more than a nearly rigid-plastic rope: the fit's floor
        return lo, gap(lo)
    kappa = _brentq(gap, lo, hi, xtol=1e-3)
    return kappa, gap(kappa)


def calibrate(measured: Measurements, base: TwinParams | None = None,
              accept_nonlinear: bool = False) -> Calibration:
    """The twin settings that reproduce the measurements, each with its residual.

    Order: the weight per metre; the interference (the radius), then young at that radius
    (EI depends on both), twice, since the press-in depends a little on young; then the
    yield curvature.
    """
    params = base or TwinParams()
    settings: dict[str, FittedSetting] = {}
    warnings: list[str] = []
    if measured.rope is not None:  # its weight per metre, on the twin's gasket length
        size = measured.rope
        per_metre = size.mass_g / 1000 / (size.length_cm / 100)
        params = _with(params, mass=per_metre * params.rope.length)
        settings["rope.mass"] = FittedSetting(
            value=float(f"{params.rope.mass:.5g}"),
            fitted_to=f"weighed: {size.mass_g:g} g over {size.length_cm:g} cm "
                      f"({1000 * per_metre:.4g} g/m over the twin's "
                      f"{100 * params.rope.length:.4g} cm)")
    each: dict[float, float] = {}
    residual_n, note = 0.0, None
    for _ in range(2 if measured.press_in and measured.droop else 1):
        if measured.press_in:
            delta, residual_n, note = fit_interference(params, measured.press_in)
            params = _with(params, radius=TWIN_GROOVE_HALF + delta)
        if measured.droop:
            young, each = fit_young(params, measured.droop)
            params = _with(params, young=young)
    if measured.press_in:
        p = measured.press_in
        if note:
            warnings.append(note)
        settings["rope.radius"] = FittedSetting(
            value=round(params.rope.radius, 7), residual=_round(residual_n, 4), residual_unit="N",
            fitted_to=f"press-in force {p.force_n:g} N ({p.piece_length_cm:g} cm piece, "
                      f"{p.groove_width_mm:g} mm groove): interference "
                      f"{1000 * (params.rope.radius - TWIN_GROOVE_HALF):.3f} mm over the "
                      f"twin's {1000 * TWIN_GROOVE_HALF:.3f} mm half-groove")
    if measured.droop:
        message = check_linear(each, params.rope.young, measured.droop, accept_nonlinear)
        if message:
            warnings.append(message)
        sims = [droop_drop(params, d.overhang_cm / 100) * 100 - d.drop_cm
                for d in measured.droop]
        rms = math.sqrt(sum(s * s for s in sims) / len(sims))
        settings["rope.young"] = FittedSetting(
            value=float(f"{params.rope.young:.4g}"), residual=_round(rms, 4), residual_unit="cm",
            fitted_to="droop " + ", ".join(f"{d.drop_cm:g} cm at {d.overhang_cm:g} cm"
                                           for d in measured.droop)
            + f" (rms of the drops; EI {_ei(params):.3g} N m^2)")
    if measured.pin_bend:
        pin = measured.pin_bend
        kappa, residual_deg = fit_yield(params, pin)
        params = _with(params, yield_curvature=kappa)
        settings["rope.yield_curvature"] = FittedSetting(
            value=_round(kappa, 3), residual=_round(residual_deg, 3), residual_unit="deg",
            fitted_to=f"{pin.residual_deg:g} deg kept of {pin.bend_deg:g} deg round a "
                      f"{pin.pin_diameter_mm:g} mm pin")
    return Calibration(settings, each, tuple(warnings))


def _round(value: float, digits: int) -> float:
    return round(value, digits) + 0.0  # no "-0.0" in the file


def _ei(params: TwinParams) -> float:
    return params.rope.young * math.pi * params.rope.radius**4 / 4


def simulate_measurements(params: TwinParams, like: Measurements) -> Measurements:
    """The readings this twin rope gives in the tests `like` describes (its overhangs, pin,
    groove and piece): the round trip's input, and the default rope's example file."""
    out: dict[str, object] = {}
    if like.rope is not None:  # the same weight per metre
        out["rope"] = RopeSize(length_cm=like.rope.length_cm, mass_g=round(
            like.rope.length_cm / 100 * params.rope.mass / params.rope.length * 1000, 3))
    if like.droop:
        out["droop"] = [Droop(overhang_cm=d.overhang_cm,
                              drop_cm=round(100 * droop_drop(params, d.overhang_cm / 100), 2))
                        for d in like.droop]
    if like.pin_bend:
        pin = like.pin_bend
        kept = pin_residual(params, pin.pin_diameter_mm / 1000, pin.bend_deg)
        out["pin_bend"] = pin.model_copy(update={"residual_deg": round(kept, 1)})
    if like.press_in:
        press = like.press_in
        force = press_in_force(params, press.groove_width_mm / 1000, press.piece_length_cm / 100)
        out["press_in"] = press.model_copy(update={"force_n": round(force, 2)})
    return Measurements.model_validate(out)


def elastica_drop(params: TwinParams, overhang: float) -> float:
    """Drop (m) of a continuous, linear (Euler-Bernoulli) rod with the twin rope's EI and
    weight: the heavy elastica EI theta'' = -w (L - s) cos theta, clamped level. A real
    rope that is linear gives these drops; the twin's discrete rod gives others (its young is
    a model setting), which is why the fit simulates the twin rather than using the formula.
    """
    from scipy.integrate import solve_bvp

    rope = params.rope
    weight = rope.mass / rope.length * 9.81
    ei = _ei(params)
    s = np.linspace(0.0, overhang, 200)

    def slope(x: np.ndarray, y: np.ndarray) -> np.ndarray:
        return np.vstack([y[1], -weight * (overhang - x) * np.cos(y[0]) / ei])

    solved = solve_bvp(slope, lambda a, b: np.array([a[0], b[1]]), s, np.zeros((2, s.size)),
                       tol=1e-8, max_nodes=100_000)
    return float(np.trapezoid(np.sin(solved.sol(s)[0]), s))


DEVELOPED_ON = {"rope.young": 2.5e6, "rope.yield_curvature": 15.0, "rope.radius": 0.0066}
HELD_OUT = {"rope.young": 5.0e5, "rope.yield_curvature": 30.0, "rope.radius": 0.00645}


def report(ropes: dict[str, dict[str, float]] | None = None) -> str:
    """Markdown: known ropes fitted back, and a linear rope's overhangs, per twin rope."""
    import time

    ropes = ropes or {"41 vertices (default)": {},
                      "121 vertices": {"rope.vertices": 121, "rope.young": 1.07e6}}
    like = Measurements(droop=[Droop(overhang_cm=c, drop_cm=1.0) for c in (10, 15, 20)],
                        pin_bend=PinBend(residual_deg=1.0), press_in=PressIn(force_n=1.0))
    linear = [Droop(overhang_cm=c, drop_cm=round(100 * elastica_drop(TwinParams(), c / 100), 2))
              for c in (10, 15, 20)]
    lines = ["| twin rope | known rope | its readings | fitted young (known) | yield 1/m | "
             "interference mm | CPU s |", "|---|---|---|---|---|---|---|"]
    spreads = []
    for label, change in ropes.items():
        base = with_overrides(TwinParams(), change)
        for name, known in (("developed on", DEVELOPED_ON), ("held out", HELD_OUT)):
            readings = simulate_measurements(with_overrides(base, known), like)
            started = time.process_time()
            fitted = calibrate(readings, base).overrides()
            cpu = time.process_time() - started
            assert readings.droop and readings.pin_bend and readings.press_in
            shown = (", ".join(f"{d.drop_cm:g}" for d in readings.droop) + " cm; "
                     f"{readings.pin_bend.residual_deg:g} deg; {readings.press_in.force_n:g} N")
            lines.append(
                f"| {label} | {name} | {shown} | {fitted['rope.young']:.4g} "
                f"({known['rope.young']:.4g}) | {fitted['rope.yield_curvature']:.3f} "
                f"({known['rope.yield_curvature']:g}) | "
                f"{1000 * (fitted['rope.radius'] - TWIN_GROOVE_HALF):.4f} "
                f"({1000 * (known['rope.radius'] - TWIN_GROOVE_HALF):.2f}) | {cpu:.1f} |")
        mean, each = fit_young(base, linear)
        spreads.append(f"{label}: " + ", ".join(f"{k:g} cm {100 * (v / mean - 1):+.0f} %"
                                                for k, v in each.items())
                       + f" (mean young {mean:.3g})")
    drops = ", ".join(f"{d.drop_cm:.2f}" for d in linear)
    return "\n".join([*lines, "", f"A linear rope (heavy elastica, the default's EI; drops {drops}"
                       " cm at 10, 15, 20 cm), young per overhang against the mean:", "",
                       *(f"- {s}" for s in spreads)])


if __name__ == "__main__":
    print(report())
