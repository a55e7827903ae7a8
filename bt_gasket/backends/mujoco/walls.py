"""Channel bodies: boxes along the groove, and one convex corner piece on the inside of each
corner, so the groove keeps its width and depth everywhere.

The groove is the set of points within half the groove width of its centreline. Where the
definition's centreline turns sharply (a trapezoid corner), the groove's centreline is that
polyline with the corner filleted at radius `corner_radius + w/2` (`ChannelDef.corner_radius`
is the radius of the inner, island-side face; 0 leaves a sharp island corner and an outer face
of radius w), so no point of the groove is wider or narrower than w.

Boxes, not meshes, wherever they are exact: MuJoCo collides a mesh as its convex hull, which
fills a U-channel in, and box collisions are cheaper than general convex ones. A box ends
square, so on the inside of a turn of more than 90 degrees its far corner would jut into the
next stretch of groove (by up to 3 mm at the trapezoid's 106 degree turns): there the boxes
end short of the corner and a small convex prism (a mesh, its own hull) fills the corner.
The outside of a turn is built of boxes along the filleted face (their notches lie outside
the groove).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from bt_gasket.geometry.channels import ChannelDef, Pose2D

# Arcs are split into segments of at least this length: 2 degrees on the curved channel,
# whose chords then stray 0.07 mm from the arc (small against the 0.15 mm interference).
MIN_SEGMENT = 0.014
# A centreline turn larger than this is a corner: filleted, with a corner piece inside it.
CORNER_TURN = math.radians(20.0)
# The fillet is drawn in steps of at most this turn: a 12.7 mm outer face then strays
# 0.003 mm from its arc, and a ray across the groove at a step sees at most 0.01 mm extra.
FILLET_STEP = math.radians(4.0)
# Clearance between a shortened box's far corner and the next face of the groove.
CORNER_CLEARANCE = 0.0005


@dataclass(frozen=True)
class Box:
    """A box on the table: centre (x, y, z), half sizes (along, across, up), yaw."""

    centre: tuple[float, float, float]
    half: tuple[float, float, float]
    yaw: float
    kind: str  # "wall" or "floor"


@dataclass(frozen=True)
class Prism:
    """A vertical convex prism standing on the table: its footprint (K,2, world) and height."""

    footprint: np.ndarray
    height: float
    kind: str = "corner"

    def vertices(self) -> np.ndarray:
        """(2K,3) vertices of the prism, bottom ring then top ring."""
        k = len(self.footprint)
        bottom = np.column_stack([self.footprint, np.zeros(k)])
        top = np.column_stack([self.footprint, np.full(k, self.height)])
        return np.vstack([bottom, top])


def simplified_centreline(channel: ChannelDef) -> np.ndarray:
    """Centreline vertices thinned so no segment is shorter than MIN_SEGMENT (ends kept)."""
    v = np.asarray(channel.vertices, dtype=float)
    if channel.closed or len(v) <= 2:
        return v
    seg = float(np.median(np.linalg.norm(np.diff(v, axis=0), axis=1)))
    step = max(1, math.ceil(MIN_SEGMENT / max(seg, 1e-9)))
    idx = list(range(0, len(v), step))
    if idx[-1] != len(v) - 1:
        idx[-1] = len(v) - 1
    return v[idx]


@dataclass(frozen=True)
class _Corner:
    """One filleted corner of the groove centreline: its arc's vertex indices and geometry."""

    first: int  # index of the arc's first point (tangent point on the incoming side)
    last: int  # index of its last point
    turn: float  # total turn, rad (> 0)
    side: float  # +1: turns left (inside on the left), -1: turns right
    apex: np.ndarray  # the definition's sharp vertex


def _turn(t1: np.ndarray, t2: np.ndarray) -> float:
    return math.atan2(float(t1[0] * t2[1] - t1[1] * t2[0]), float(t1 @ t2))


def _fillet(channel: ChannelDef, v: np.ndarray) -> tuple[np.ndarray, list[_Corner]]:
    """Centreline v (channel frame) with its corners filleted, and the corners."""
    n = len(v)
    radius = channel.corner_radius + channel.inner_width / 2
    out: list[np.ndarray] = []
    corners: list[_Corner] = []
    for i in range(n):
        if not channel.closed and i in (0, n - 1):
            out.append(v[i])
            continue
        prev_pt, next_pt = v[i - 1], v[(i + 1) % n]
        t1 = (v[i] - prev_pt) / np.linalg.norm(v[i] - prev_pt)
        t2 = (next_pt - v[i]) / np.linalg.norm(next_pt - v[i])
        turn = _turn(t1, t2)
        if abs(turn) <= CORNER_TURN:
            out.append(v[i])
            continue
        side = 1.0 if turn > 0 else -1.0
        turn = abs(turn)
        tangent = radius * math.tan(turn / 2)
        room = min(np.linalg.norm(v[i] - prev_pt), np.linalg.norm(next_pt - v[i])) / 2
        if tangent > room:
            raise ValueError(f"corner {i} of the {channel.kind} channel is too tight for a "
                             f"fillet of radius {radius * 1000:.1f} mm")
        start = v[i] - tangent * t1
        centre = start + side * radius * np.array([-t1[1], t1[0]])
        steps = max(1, math.ceil(turn / FILLET_STEP))
        first = len(out)
        for k in range(steps + 1):
            a = side * turn * k / steps
            c, s = math.cos(a), math.sin(a)
            r = start - centre
            out.append(centre + np.array([c * r[0] - s * r[1], s * r[0] + c * r[1]]))
        corners.append(_Corner(first, len(out) - 1, turn, side, v[i].copy()))
    return np.asarray(out), corners


def groove_centreline(channel: ChannelDef, pose: Pose2D | None = None) -> np.ndarray:
    """The polyline the groove is built around (closed channels: without the repeated start).

    The definition's centreline where it bends gently; filleted at its corners. (The walls
    follow the same polyline thinned to MIN_SEGMENT.)
    """
    pts, _ = _fillet(channel, np.asarray(channel.vertices, dtype=float))
    return pose.apply(pts) if pose is not None else pts


def _mitre_offsets(v: np.ndarray, offset: float, closed: bool) -> tuple[np.ndarray, np.ndarray]:
    """Left and right mitred offsets of polyline v at distance offset."""
    n = len(v)
    left, right = np.zeros_like(v), np.zeros_like(v)
    for i in range(n):
        if closed:
            prev_pt, next_pt = v[i - 1], v[(i + 1) % n]
        else:
            prev_pt = v[i - 1] if i > 0 else 2 * v[i] - v[i + 1]
            next_pt = v[i + 1] if i < n - 1 else 2 * v[i] - v[i - 1]
        t1 = (v[i] - prev_pt) / np.linalg.norm(v[i] - prev_pt)
        t2 = (next_pt - v[i]) / np.linalg.norm(next_pt - v[i])
        n1 = np.array([-t1[1], t1[0]])
        n2 = np.array([-t2[1], t2[0]])
        bis = (n1 + n2) / np.linalg.norm(n1 + n2)
        scale = offset / max(float(bis @ n1), 0.2)
        left[i] = v[i] + bis * scale
        right[i] = v[i] - bis * scale
    return left, right


def _corner_piece(corner: _Corner, v: np.ndarray, channel: ChannelDef,
                  margin: float) -> np.ndarray:
    """Footprint of the convex piece inside a corner: the inner face (an arc of the corner
    radius, or the sharp apex) from `margin` before the fillet to `margin` after it, closed by
    the mitre point of the wall's far side. Built from the fillet's exact centre, not from
    mitred offsets, so no two of its points are closer than the hull's tolerance."""
    half = channel.inner_width / 2
    wall = (channel.body_width - channel.inner_width) / 2
    radius = channel.corner_radius + half
    t_in = v[corner.first] - v[corner.first - 1]
    t_in = t_in / np.linalg.norm(t_in)
    normal_in = corner.side * np.array([-t_in[1], t_in[0]])  # toward the inside of the turn
    centre = v[corner.first] + radius * normal_in
    steps = max(1, math.ceil(corner.turn / FILLET_STEP)) if channel.corner_radius > 1e-4 else 0
    arc = []
    for k in range(steps + 1):
        a = corner.side * corner.turn * k / max(steps, 1)
        c, s = math.cos(a), math.sin(a)
        r = -normal_in * channel.corner_radius
        arc.append(centre + np.array([c * r[0] - s * r[1], s * r[0] + c * r[1]]))
    c, s = math.cos(corner.side * corner.turn), math.sin(corner.side * corner.turn)
    t_out = np.array([c * t_in[0] - s * t_in[1], s * t_in[0] + c * t_in[1]])
    inward = normal_in + corner.side * np.array([-t_out[1], t_out[0]])
    inward = inward / np.linalg.norm(inward)  # from the apex into the wall inside the turn
    far = corner.apex + inward * (half + wall) / math.cos(corner.turn / 2)
    return np.vstack([arc[0] - margin * t_in, *arc, arc[-1] + margin * t_out, far])


def channel_pieces(channel: ChannelDef, pose: Pose2D) -> list[Box | Prism]:
    """The walls, floor and corner pieces of channel placed at pose, in world coordinates."""
    local, corners = _fillet(channel, simplified_centreline(channel))
    v = pose.apply(local)
    corners = [_Corner(c.first, c.last, c.turn, c.side, pose.apply(c.apex[None, :])[0])
               for c in corners]
    half_groove = channel.inner_width / 2
    wall = (channel.body_width - channel.inner_width) / 2
    left, right = _mitre_offsets(v, half_groove, channel.closed)
    n = len(v)
    h = channel.height
    # Per vertex: on which side a corner's inside lies (+1 left, -1 right, 0 none), and how
    # far the boxes beside it stop short of its arc.
    inside = np.zeros(n)
    short = np.zeros(n)
    pieces: list[Box | Prism] = []
    for c in corners:
        inside[c.first:c.last + 1] = c.side
        tangent = channel.corner_radius * math.tan(c.turn / 2)
        margin = max(0.0, -wall / math.tan(c.turn)) - tangent + CORNER_CLEARANCE
        margin = max(margin, CORNER_CLEARANCE)
        # The box must still end behind the far mitre point, or the piece leaves a hole.
        if margin > (wall - channel.corner_radius) * math.tan(c.turn / 2):
            raise ValueError(f"a {math.degrees(c.turn):.0f} degree corner of the "
                             f"{channel.kind} channel is too sharp for its wall")
        short[c.first] = short[c.last] = margin
        pieces.append(Prism(_corner_piece(c, v, channel, margin), h))
    pairs = [(i, (i + 1) % n) for i in range(n if channel.closed else n - 1)]
    for a, b in pairs:
        tangent = v[b] - v[a]
        length = float(np.linalg.norm(tangent))
        t = tangent / length
        normal = np.array([-t[1], t[0]])
        yaw = math.atan2(t[1], t[0])
        arc_segment = inside[a] != 0 and inside[a] == inside[b] and b == a + 1 and (
            any(c.first <= a and b <= c.last for c in corners))
        for face, side in ((left, 1.0), (right, -1.0)):
            if arc_segment and inside[a] == side:
                continue  # the corner piece is this face
            p, q = face[a].copy(), face[b].copy()
            if inside[a] == side:
                p = p + short[a] * t
            if inside[b] == side:
                q = q - short[b] * t
            along = float((q - p) @ t)
            mid = (p + q) / 2 + side * normal * wall / 2
            pieces.append(Box((mid[0], mid[1], h / 2), (along / 2, wall / 2, h / 2), yaw, "wall"))
        floor_h = channel.floor_z
        if floor_h <= 0:
            continue
        # Each floor reaches past its ends far enough to cover the groove's outer mitre.
        turns = [_end_turn(v, i, channel.closed) for i in (a, b)]
        extend = [(half_groove + 0.001) * math.tan(tn / 2) + 0.001 for tn in turns]
        if not channel.closed:
            extend = [0.001 if i in (0, n - 1) else e for i, e in zip((a, b), extend, strict=True)]
        centre = (v[a] + v[b]) / 2 + t * (extend[1] - extend[0]) / 2
        pieces.append(Box(
            (centre[0], centre[1], floor_h / 2),
            ((length + extend[0] + extend[1]) / 2, half_groove + 0.001, floor_h / 2),
            yaw, "floor"))
    return pieces


def _end_turn(v: np.ndarray, i: int, closed: bool) -> float:
    n = len(v)
    if not closed and i in (0, n - 1):
        return 0.0
    t1 = v[i] - v[i - 1]
    t2 = v[(i + 1) % n] - v[i]
    return abs(_turn(t1 / np.linalg.norm(t1), t2 / np.linalg.norm(t2)))


def channel_boxes(channel: ChannelDef, pose: Pose2D) -> list[Box]:
    """The boxes of channel_pieces (the corner prisms left out)."""
    return [p for p in channel_pieces(channel, pose) if isinstance(p, Box)]


def _f(values: tuple[float, ...] | list[float] | np.ndarray) -> str:
    return " ".join(f"{float(v):.6g}" for v in values)


def channel_mjcf(channel: ChannelDef, pose: Pose2D, friction: float,
                 solimp: tuple[float, ...] | None = None,
                 floor_solimp: tuple[float, ...] | None = None) -> tuple[str, str]:
    """(asset XML, worldbody geom XML) of the channel body.

    priority 1: the channel's own friction governs every pair it is in (rope and jaws sliding
    on the rim), instead of the larger of the two; so do its solimp where one is given: the
    walls' and corner pieces' (params.py, wall_solimp: the braid's soft section layer, which
    takes the rope's sideways interference) and the floor's (floor_solimp, default the same),
    which a press pushes the rope onto.
    """
    assets: list[str] = []
    geoms: list[str] = []
    base = f'material="channel" friction="{friction} 0.005 0.0001" priority="1"'
    common = base + (f' solimp="{_f(solimp)}"' if solimp is not None else "")
    floor = floor_solimp if floor_solimp is not None else solimp
    on_floor = base + (f' solimp="{_f(floor)}"' if floor is not None else "")
    for i, piece in enumerate(channel_pieces(channel, pose)):
        if isinstance(piece, Box):
            quat = (math.cos(piece.yaw / 2), 0.0, 0.0, math.sin(piece.yaw / 2))
            geoms.append(f'<geom name="channel_{piece.kind}_{i}" type="box" '
                         f'pos="{_f(piece.centre)}" size="{_f(piece.half)}" quat="{_f(quat)}" '
                         f'{on_floor if piece.kind == "floor" else common}/>')
        else:
            name = f"channel_corner_{i}"
            assets.append(f'<mesh name="{name}" vertex="{_f(piece.vertices().ravel())}"/>')
            geoms.append(f'<geom name="{name}" type="mesh" mesh="{name}" {common}/>')
    return "\n    ".join(assets), "\n    ".join(geoms)
