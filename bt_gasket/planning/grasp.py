"""Grasp geometry for a pick-place: the grasp height, the open jaws' clearance from the channel
body, the nearest pick the jaws can reach, and the tool's yaws.

Pure functions of the perceived paths and the gripper's dimensions. Jaws landing on the
channel wall caused most missed picks on the twin, so a gasket point lying beside the body is
picked a little further along the gasket (or a little across it), where the open pads clear
the wall; the caller moves the place point by the same arc length. A pick point beyond the
workspace box's edge (a rope pushed past the reachable area, still in the camera's view) is
passed over the same way, so the robot is never sent a target its box check refuses.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from bt_gasket.geometry.channels import ChannelDef, GasketSpec
from bt_gasket.geometry.frames import wrap_angle
from bt_gasket.geometry.paths import Polyline
from bt_gasket.geometry.workspace import Workspace

PICK_SHIFT_STEP = 0.005  # m along the gasket between the picks tried
PICK_OFFSETS = 7  # tool offsets across the rope tried at each, nearest the rope first
ROPE_CLEARANCE = 0.002  # m the open jaw keeps from the rope when offset across it (default)
# m along the gasket from a stretch on the channel body within which a rope beside the body
# may stand in the air: levered over the body's outer edge by a seated stretch, a rope as
# stiff as the gasket (EI about 1.4e-3 N m^2) droops only about 15 mm over a 115 mm
# overhang (w L^4 / 8 EI), so its free end can stay above the rim well clear of the body
RAISED_REACH = 0.12


class PickBlocked(ValueError):
    """No pick point near the wanted one lets the open jaws clear the channel wall."""


class PickOutOfBox(ValueError):
    """The gasket near the wanted pick lies beyond the workspace box's edge."""


class PlaceOutOfBox(ValueError):
    """The channel point to place at lies outside the workspace box."""


@dataclass(frozen=True)
class Gripper:
    """The open gripper and the pick rules, as the grasp geometry needs them (metres).

    Defaults are the twin's gripper and the PickPlace skill's defaults.
    """

    jaw_opening: float = 0.048  # open gap between the pads
    pad_thickness: float = 0.008  # each pad, across the rope
    pad_length: float = 0.024  # each pad, along the rope
    wall_margin: float = 0.004  # extra room kept from the wall
    max_pick_shift: float = 0.08  # how far along the gasket a pick may move
    grasp_z: float = 0.003  # TCP height picking a rope on the table
    mouth_grasp_dz: float = 0.0015  # TCP above the rim picking a rope resting in the mouth
    rope_radius: float = GasketSpec().diameter / 2
    raised_grasp_dz: float = 0.003  # TCP above the rim picking a rope standing in the air
    # jaw yaws tried, rad from across the rope, in order: a rope meeting the wall at an angle
    # is often clear when the pads turn to lie along the wall
    yaw_offsets: tuple[float, ...] = (0.0,)
    rope_clearance: float = ROPE_CLEARANCE  # open jaw to rope surface, offset across it
    edge_margin: float = 0.002  # tool targets stay this far inside the workspace box's sides


MAX_YAW_OFFSET = math.radians(60)  # past this the rope, seen along the closing axis, is too wide


@dataclass(frozen=True)
class PickChoice:
    """A pick the open jaws can reach: gasket fraction, tool offset along the closing axis,
    the jaws' yaw from across the rope (rad) and a note for the feedback line."""

    s: float
    offset: float
    yaw_offset: float
    note: str


def pick_height(lateral: float, spec: ChannelDef, rim: float,
                gripper: Gripper, raised: bool = False) -> tuple[float, str]:
    """(TCP height, where) for a rope whose axis lies lateral metres from the centreline.

    `raised`: a rope beside the body is taken to stand in the air (`may_stand_raised`), and
    is picked with the jaws' tips at the rim's height instead of on the table.
    """
    if lateral <= spec.inner_width / 2:
        return rim + gripper.mouth_grasp_dz, "in the mouth"
    # only a rope wholly on the top face counts as on it: one beside the wall is on the
    # table, and a wrong guess there would close the jaws a rim's height above it
    if lateral <= spec.body_width / 2 - gripper.rope_radius - gripper.wall_margin:
        return rim + gripper.grasp_z, "on the channel"
    if raised:
        return rim + gripper.raised_grasp_dz, "raised beside the channel"
    return gripper.grasp_z, "on the table"


def may_stand_raised(gasket: Polyline, channel: Polyline, spec: ChannelDef, phys: float,
                     reach: float = RAISED_REACH) -> bool:
    """Whether the rope at physical fraction phys, beside the channel body, has a stretch on
    the body within `reach` along the gasket.

    A single overhead camera cannot tell a rope on the table from one standing in the air
    above it, and a rope whose neighbour lies seated or on the rim is levered over the
    body's outer edge: its free end can stand at the rim's height or higher, where jaws
    closed at table height close under it (the zipper's lay past a seated corner).
    """
    length = max(gasket.length, 1e-9)
    fractions = np.linspace(max(phys - reach / length, 0.0), min(phys + reach / length, 1.0),
                            25)
    points = np.array([gasket.point(float(f)) for f in fractions])
    return bool(np.min(channel.distances(points)) <= spec.body_width / 2)


def jaw_clearance(channel: Polyline, body_half: float, centre: np.ndarray, across: np.ndarray,
                  along: np.ndarray, gripper: Gripper) -> float:
    """Least distance from the open pads' footprint to the channel body, m (< 0: on it).

    The pads may clear the body on both sides of it: then the jaws straddle the channel and
    close on its walls, so everything between the pads must be off the body too.
    """
    half = gripper.jaw_opening / 2
    reach = np.array([half, half + gripper.pad_thickness / 2, half + gripper.pad_thickness])
    length = np.array([-gripper.pad_length / 2, 0.0, gripper.pad_length / 2])
    pads = [centre + side * a * across + b * along
            for side in (-1.0, 1.0) for a in reach for b in length]
    gap = [centre + a * across + b * along
           for a in np.linspace(-reach[0], reach[0], 9) for b in length]
    distances = channel.distances(np.array(pads + gap))
    clear = float(np.min(distances[: len(pads)])) - body_half
    straddle = float(np.min(distances[len(pads):])) - body_half
    return min(clear, straddle)


def clear_pick(gasket: Polyline, channel: Polyline, spec: ChannelDef, g: float, flipped: bool,
               margin: float, rim: float, gripper: Gripper) -> tuple[float, float, str]:
    """(gasket fraction, tool offset across the rope, note) of a pick the jaws can reach
    (`find_pick`, for callers that keep the jaws across the rope)."""
    pick = find_pick(gasket, channel, spec, g, flipped, margin, rim, gripper)
    return pick.s, pick.offset, pick.note


def find_pick(gasket: Polyline, channel: Polyline, spec: ChannelDef, g: float, flipped: bool,
              margin: float, rim: float, gripper: Gripper,
              box: Workspace | None = None) -> PickChoice:
    """The pick nearest to gasket fraction g whose open pads clear the channel body (and
    whose rope point and tool point lie edge_margin inside box, when given: past the box's
    edge the pick moves along the gasket, never across it onto the edge of the rope).

    Nearest first along the gasket, then by the gripper's yaw offsets in order, then by the
    smallest offset along the closing axis; a rope on the channel (or in the mouth) is picked
    from above the rim, so any point there is clear. `flipped`: the perceived gasket runs
    against the plan's fractions. Raises PickOutOfBox when the rope at g lies beyond the box
    and no point within max_pick_shift inside it can be picked, PickBlocked when no pick
    within max_pick_shift is clear of the wall.
    """

    passed_over = False  # whether a pick was passed over for lying outside the box

    def inside(xy: np.ndarray) -> bool:
        nonlocal passed_over
        ok = box is None or box.contains_xy(float(xy[0]), float(xy[1]), gripper.edge_margin)
        passed_over = passed_over or not ok
        return ok

    body_half = spec.body_width / 2
    step = PICK_SHIFT_STEP
    shifts = [0.0] + [k * sgn * step for k in range(1, int(gripper.max_pick_shift / step) + 1)
                      for sgn in (1.0, -1.0)]
    for shift in shifts:
        s = g + shift / gasket.length
        if not margin <= s <= 1.0 - margin:
            continue
        phys = 1.0 - s if flipped else s
        xy = gasket.point(phys)
        if not inside(xy):  # the rope point itself, not only the tool: jaws centred on it
            continue
        if pick_height(channel.distance(xy), spec, rim, gripper)[0] >= rim:
            why = " inside the workspace box" if passed_over else ""
            return PickChoice(s, 0.0, 0.0,
                              "" if shift == 0 else f", {1000 * abs(shift):.0f} mm along{why}")
        tangent = gasket.tangent(phys)
        for yaw in gripper.yaw_offsets:
            if abs(yaw) > MAX_YAW_OFFSET:
                continue
            c, si = math.cos(yaw), math.sin(yaw)
            along = np.array([c * tangent[0] - si * tangent[1], si * tangent[0] + c * tangent[1]])
            across = np.array([-along[1], along[0]])
            # the rope's width along the closing axis grows as the jaws turn from across it
            max_off = max(gripper.jaw_opening / 2 - gripper.rope_radius / c
                          - gripper.rope_clearance, 0.0)
            offsets = sorted(np.linspace(-max_off, max_off, PICK_OFFSETS), key=abs)
            for off in offsets:
                centre = xy + off * across
                if inside(centre) and jaw_clearance(channel, body_half, centre, across, along,
                                                    gripper) >= gripper.wall_margin:
                    turned = f", jaws turned {math.degrees(yaw):+.0f} deg" if yaw else ""
                    why = "stay inside the workspace box" if passed_over else "clear the wall"
                    note = "" if shift == 0 and off == 0 and not yaw else (
                        f", {1000 * abs(shift):.0f} mm along and {1000 * off:+.0f} mm across"
                        f"{turned} to {why}")
                    return PickChoice(s, float(off), float(yaw), note)
    wanted = gasket.point(1.0 - g if flipped else g)
    if box is not None and not inside(wanted):
        raise PickOutOfBox(
            f"no pick within {1000 * gripper.max_pick_shift:.0f} mm of s={g:.3f} inside the "
            f"workspace box: the gasket lies at ({wanted[0]:.4f}, {wanted[1]:.4f}) m, at or past "
            f"the edge of x[{box.xmin}, {box.xmax}] y[{box.ymin}, {box.ymax}]")
    raise PickBlocked(f"no pick within {1000 * gripper.max_pick_shift:.0f} mm of s={g:.3f} "
                      "where the open jaws clear the channel wall")


def away_from_wall(gasket: Polyline, channel: Polyline, spec: ChannelDef, g: float,
                   flipped: bool) -> tuple[np.ndarray, np.ndarray, float]:
    """(rope point, unit vector from the channel out through it, gap to the body in m).

    The way a rope lying against the wall at gasket fraction g must move to leave room for
    a pad between it and the wall; the gap is from the rope's surface to the body's side.
    """
    phys = 1.0 - g if flipped else g
    xy = np.asarray(gasket.point(phys), dtype=float)
    u, _ = channel.nearest(xy)
    out = xy - np.asarray(channel.point(u), dtype=float)
    dist = float(np.linalg.norm(out))
    if dist < 1e-9:  # on the centreline: out along the channel's normal
        t = channel.tangent(u)
        out, dist = np.array([-t[1], t[0]]), 0.0
    gap = dist - spec.body_width / 2 - GasketSpec().diameter / 2
    return xy, out / max(float(np.linalg.norm(out)), 1e-9), gap


def pick_place_yaws(gasket_tangent: np.ndarray,
                    channel_tangent: np.ndarray) -> tuple[float, float]:
    """(pick yaw, place yaw): the jaws close across the rope (yaw = heading + pi/2, the tool
    convention of the Backend protocol), then turn with it from the rope's heading onto the
    channel's, by that difference wrapped to [-pi, pi)."""
    heading = math.atan2(gasket_tangent[1], gasket_tangent[0])
    yaw_pick = wrap_angle(heading + math.pi / 2)
    turn = wrap_angle(math.atan2(channel_tangent[1], channel_tangent[0]) - heading)
    return yaw_pick, yaw_pick + turn
