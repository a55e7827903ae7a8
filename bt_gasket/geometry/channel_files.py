"""Channel files: a user's channel.yaml (or a drawn .svg) -> a validated ChannelDef.

The centreline is one of: `segments` (lines and arcs walked from the origin along +x, as a
turtle), `points` (a polyline, with an optional `fillet` radius rounding its vertices) or an
SVG path (`svg:` path data or `svg_file:`). The cross-section is the groove's width and depth,
the rim height and the body width. Corners are not written: they come from the geometry
(ChannelDef.bends). Errors name FILE:LINE of the offending value, so a typo reads like a
compiler's error; pydantic checks the fields. The line-marking YAML reader is the tree
language's own (bt_gasket.tree.source, which imports nothing above errors): the one upward
import of geometry, imported lazily, so both kinds of file report errors the same way.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from pathlib import Path
from typing import Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from bt_gasket.errors import ConfigError
from bt_gasket.geometry.channels import (
    INCH,
    SHARP_TURN,
    ChannelDef,
    corner_vertices,
)
from bt_gasket.geometry.paths import cumulative_length, resample
from bt_gasket.geometry.svg_import import svg_document_path, svg_path_points

__all__ = ["ChannelFile", "ChannelFileError", "build_channel", "line_of", "load_channel",
           "parse_channel"]

UNITS = {"m": 1.0, "mm": 1e-3, "cm": 1e-2, "in": INCH}
OPEN_SPACING = 0.0075  # m between an open centreline's vertices (the curved channel's 7.4 mm)
ARC_STEP = math.radians(4.0)  # closed channels: arcs sampled at least this finely
CLOSE_TOLERANCE = 0.001  # m: a closed centreline must end this near its start


class ChannelFileError(ConfigError):
    """A bad channel file, located as FILE:LINE."""

    def __init__(self, message: str, file: str, line: int = 1) -> None:
        self.file, self.line = file, line
        super().__init__(f"{file}:{line}: {' '.join(message.splitlines())}")


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


class Arc(_Strict):
    radius: float = Field(gt=0, description="centreline radius")
    angle: float = Field(description="degrees turned; positive turns left")

    @model_validator(mode="after")
    def _turns(self) -> Arc:
        if not 0 < abs(self.angle) <= 360:
            raise ValueError("an arc's angle must be non-zero and at most 360 degrees")
        return self


class Segment(_Strict):
    line: float | None = Field(None, gt=0, description="a straight run of this length")
    arc: Arc | None = None

    @model_validator(mode="after")
    def _one(self) -> Segment:
        if (self.line is None) == (self.arc is None):
            raise ValueError("each segment is one of `line: LENGTH` or `arc: {radius, angle}`")
        return self


class Centreline(_Strict):
    segments: list[Segment] | None = Field(None, min_length=1)
    points: list[tuple[float, float]] | None = Field(None, min_length=2)
    fillet: float = Field(0.0, ge=0, description="radius rounding every vertex of `points`")
    svg: str | None = Field(None, description="SVG path data, in the file's units")
    svg_file: str | None = Field(None, description="an SVG file, relative to this file")
    path_id: str | None = None

    @model_validator(mode="after")
    def _one(self) -> Centreline:
        given = [k for k in ("segments", "points", "svg", "svg_file") if getattr(self, k)]
        if len(given) != 1:
            raise ValueError("the centreline is exactly one of `segments`, `points`, `svg` or "
                             f"`svg_file` (got {given or 'none'})")
        if self.fillet and not self.points:
            raise ValueError("`fillet` rounds the vertices of `points` only")
        return self


class ChannelFile(_Strict):
    """What a channel.yaml holds (lengths in `units`)."""

    name: str = Field(pattern=r"^[A-Za-z][A-Za-z0-9_-]*$")
    units: Literal["m", "mm", "cm", "in"] = "m"
    closed: bool = False
    centreline: Centreline
    # the cross-section; left out: the paper's curved and trapezoid channels'
    groove_width: float | None = Field(None, gt=0)
    groove_depth: float | None = Field(None, gt=0)
    rim_height: float | None = Field(None, gt=0)
    body_width: float | None = Field(None, gt=0)
    gasket_length: float | None = Field(None, gt=0, description="default: the centreline's")
    side_names: list[str] | None = None


_LENGTH_FIELDS = ("groove_width", "groove_depth", "rim_height", "body_width", "gasket_length")
_DEFAULTS_M = {"groove_width": 0.5 * INCH, "groove_depth": 0.5 * INCH,
               "rim_height": 0.75 * INCH, "body_width": 1.35 * INCH}


def load_channel(path: str | Path) -> ChannelDef:
    """The definition in a channel file (.yaml, or an .svg drawing with the default section)."""
    file = Path(path)
    if not file.is_file():
        raise ChannelFileError(f"no such channel file: {file}", str(file))
    if file.suffix.lower() == ".svg":
        try:
            points, closed = svg_document_path(file)
            spec = ChannelFile(name=_name_of(file), closed=closed,
                               centreline=Centreline(points=[(0.0, 0.0), (1.0, 0.0)]))
            return build_channel(spec, str(file.resolve()), points=points)
        except (ValueError, ValidationError) as exc:
            raise ChannelFileError(_first_line(exc), str(file)) from None
    try:
        text = file.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ChannelFileError(f"cannot read the channel file: {exc}", str(file)) from None
    return parse_channel(text, str(file), base=file.parent)


def parse_channel(text: str, file: str = "<channel>", base: Path | None = None) -> ChannelDef:
    """The definition in channel-file text; ChannelFileError at FILE:LINE when it is bad."""
    from bt_gasket.errors import TreeError
    from bt_gasket.tree.source import parse_yaml  # the line-marking loader of tree files

    try:
        data, mark = parse_yaml(text, file)
    except TreeError as exc:
        raise ChannelFileError(exc.message.replace("a tree file needs at least `root:`",
                                                   "a channel file needs `name:` and "
                                                   "`centreline:`"), file, exc.line) from None
    if not isinstance(data, dict):
        raise ChannelFileError("a channel file is a mapping (name:, centreline:, ...)", file,
                               mark.line)
    try:
        spec = ChannelFile.model_validate(data)
    except ValidationError as exc:
        err = exc.errors()[0]
        where = ".".join(str(p) for p in err["loc"])
        raise ChannelFileError(f"{where}: {err['msg']}" if where else err["msg"], file,
                               line_of(data, err["loc"], mark.line)) from None
    try:
        points = None
        if spec.centreline.svg_file:
            svg = (base or Path(".")) / spec.centreline.svg_file
            if not svg.is_file():
                raise ValueError(f"no such SVG file: {svg}")
            points, closed = svg_document_path(svg, spec.centreline.path_id)
            if closed != spec.closed:
                raise ValueError(f"the SVG path is {'closed' if closed else 'open'} but the "
                                 f"file says closed: {str(spec.closed).lower()}")
        src = str(Path(file).resolve()) if base is not None else file
        return build_channel(spec, src, points=points)
    except ValueError as exc:
        raise ChannelFileError(str(exc), file,
                               line_of(data, ("centreline",), mark.line)) from None


def build_channel(spec: ChannelFile, source: str = "",
                  points: np.ndarray | None = None) -> ChannelDef:
    """The ChannelDef of a validated spec; `points` (metres) overrides its centreline.

    ValueError for a geometry that cannot be a channel (it crosses itself, a closed one with
    fewer than three corners, a fillet too large for its sides...).
    """
    unit = UNITS[spec.units]
    lengths: dict[str, float | None] = {}
    for key in _LENGTH_FIELDS:
        value = getattr(spec, key)
        lengths[key] = _DEFAULTS_M.get(key) if value is None else value * unit
    if lengths["groove_depth"] >= lengths["rim_height"]:  # type: ignore[operator]
        raise ValueError("groove_depth must be less than rim_height (the groove needs a floor)")
    if lengths["groove_width"] >= lengths["body_width"]:  # type: ignore[operator]
        raise ValueError("groove_width must be less than body_width (the groove needs walls)")
    line = spec.centreline
    if points is None:
        if line.segments:
            points = _walk(line.segments, unit, spec.closed)
        elif line.points:
            points = _fillet(np.array(line.points, dtype=float) * unit, line.fillet * unit,
                             spec.closed)
        else:
            assert line.svg is not None
            points, closed = svg_path_points(line.svg, unit)
            if closed != spec.closed:
                raise ValueError(f"the SVG path is {'closed' if closed else 'open'} but the "
                                 f"file says closed: {str(spec.closed).lower()}")
    points = np.asarray(points, dtype=float)
    if spec.closed:
        if len(points) > 2 and np.linalg.norm(points[-1] - points[0]) < CLOSE_TOLERANCE:
            points = points[:-1]
        vertices = _drop_collinear(points)
        if len(vertices) < 3:
            raise ValueError("a closed centreline needs at least 3 vertices")
        if _signed_area(vertices) < 0:  # counter-clockwise, as the trapezoid
            vertices = vertices[::-1].copy()
    else:
        vertices = _even_open(points)
    vertices = vertices - (vertices.min(axis=0) + vertices.max(axis=0)) / 2.0
    _check_simple(vertices, spec.closed)
    corners: tuple[int, ...] = ()
    names: tuple[str, ...] = ()
    if spec.closed:
        corners, _ = corner_vertices(vertices, True)
        if len(corners) < 3:
            raise ValueError(f"a closed channel needs at least 3 corners (sharp vertices, or "
                             f"bends tighter than 50 mm turning 20 degrees or more); this one "
                             f"has {len(corners)}")
        vertices, corners = _start_at_longest_side(vertices, corners)
        names = tuple(spec.side_names or (f"side{i + 1}" for i in range(len(corners))))
        if len(names) != len(corners):
            raise ValueError(f"side_names has {len(names)} names for {len(corners)} sides")
    body, groove = float(lengths["body_width"] or 0), float(lengths["groove_width"] or 0)
    _, tightest = corner_vertices(vertices, spec.closed)
    if 0 < tightest < body / 2:
        raise ValueError(f"the tightest bend, radius {tightest * 1000:.1f} mm, is under half "
                         f"the body width ({body * 500:.1f} mm): its inner wall would fold")
    definition = ChannelDef(
        kind=spec.name,
        vertices=vertices,
        closed=spec.closed,
        inner_width=groove,
        depth=float(lengths["groove_depth"] or 0),
        height=float(lengths["rim_height"] or 0),
        body_width=body,
        corners=corners,
        side_names=names,
        source=source,
        gasket_length=lengths["gasket_length"],
    )
    if definition.gasket_length is None:  # the gasket is cut to the channel's length
        definition = dataclasses.replace(definition, gasket_length=definition.length)
    return definition


def _walk(segments: list[Segment], unit: float, closed: bool) -> np.ndarray:
    """Turtle the segments from the origin along +x: lines keep their ends, arcs are sampled."""
    pos, heading = np.zeros(2), 0.0
    pts = [pos.copy()]
    for seg in segments:
        if seg.line is not None:
            pos = pos + seg.line * unit * np.array([math.cos(heading), math.sin(heading)])
            pts.append(pos.copy())
            continue
        assert seg.arc is not None
        r, turn = seg.arc.radius * unit, math.radians(seg.arc.angle)
        side = math.copysign(1.0, turn)
        centre = pos + side * r * np.array([-math.sin(heading), math.cos(heading)])
        n = max(2, math.ceil(abs(turn) / ARC_STEP), math.ceil(abs(turn) * r / OPEN_SPACING))
        start = math.atan2(*(pos - centre)[::-1])
        for a in start + np.linspace(0.0, turn, n + 1)[1:]:
            pts.append(centre + r * np.array([math.cos(a), math.sin(a)]))
        heading += turn
        pos = pts[-1].copy()
    out = np.array(pts)
    if closed and np.linalg.norm(out[-1] - out[0]) > CLOSE_TOLERANCE:
        gap = np.linalg.norm(out[-1] - out[0]) / unit
        raise ValueError(f"closed: true, but the segments end {gap:.4g} units from where they "
                         "start")
    return out


def _fillet(points: np.ndarray, radius: float, closed: bool) -> np.ndarray:
    """Round each vertex (every one when closed, the interior ones when open) by an arc."""
    if radius <= 0:
        return points
    if closed and np.linalg.norm(points[-1] - points[0]) < CLOSE_TOLERANCE:
        points = points[:-1]
    n = len(points)
    out: list[np.ndarray] = []
    idx = range(n) if closed else range(1, n - 1)
    if not closed:
        out.append(points[0])
    for i in idx:
        p, a, b = points[i], points[i - 1], points[(i + 1) % n]
        t1, t2 = p - a, b - p
        l1, l2 = float(np.linalg.norm(t1)), float(np.linalg.norm(t2))
        t1, t2 = t1 / l1, t2 / l2
        turn = math.atan2(t1[0] * t2[1] - t1[1] * t2[0], float(t1 @ t2))
        if abs(turn) < 1e-6:
            out.append(p)
            continue
        d = radius * math.tan(abs(turn) / 2)
        if d > min(l1, l2) / 2 + 1e-12:
            raise ValueError(f"fillet {radius:.4g} m is too large for vertex {i} of `points`: "
                             f"its sides are {l1:.4g} and {l2:.4g} m long")
        start = p - d * t1
        normal = np.array([-t1[1], t1[0]]) * math.copysign(1.0, turn)
        centre = start + radius * normal
        a0 = math.atan2(*(start - centre)[::-1])
        m = max(2, math.ceil(abs(turn) / ARC_STEP))
        for ang in a0 + np.linspace(0.0, turn, m + 1):
            out.append(centre + radius * np.array([math.cos(ang), math.sin(ang)]))
    if not closed:
        out.append(points[-1])
    return np.array(out)


def _even_open(points: np.ndarray) -> np.ndarray:
    """An open centreline resampled every ~OPEN_SPACING, keeping its sharp vertices."""
    sharp, _ = corner_vertices(points, False)
    cuts = [0] + [i for i in sharp if _turn(points, i) > SHARP_TURN] + [len(points) - 1]
    pieces = [points[:1]]
    for a, b in itertools.pairwise(cuts):
        part = points[a:b + 1]
        length = float(cumulative_length(part)[-1])
        n = max(2, math.ceil(length / OPEN_SPACING) + 1)
        pieces.append(resample(part, n)[1:])
    return np.vstack(pieces)


def _turn(points: np.ndarray, i: int) -> float:
    a, b = points[i] - points[i - 1], points[(i + 1) % len(points)] - points[i]
    return abs(math.atan2(a[0] * b[1] - a[1] * b[0], float(a @ b)))


def _drop_collinear(points: np.ndarray) -> np.ndarray:
    n = len(points)
    keep = [i for i in range(n) if _turn(points, i) > 1e-6]
    return points[keep]


def _signed_area(ring: np.ndarray) -> float:
    x, y = ring[:, 0], ring[:, 1]
    return float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))) / 2.0


def _start_at_longest_side(vertices: np.ndarray,
                           corners: tuple[int, ...]) -> tuple[np.ndarray, tuple[int, ...]]:
    """Rotate a closed centreline so corner 0 starts its longest side (as the trapezoid)."""
    ring = np.vstack([vertices, vertices[:1]])
    cum = cumulative_length(ring)
    total = cum[-1]
    starts = [cum[c] for c in corners]
    lengths = [((starts[(i + 1) % len(starts)] - starts[i]) % total) for i in range(len(starts))]
    first = corners[int(np.argmax(np.round(lengths, 6)))]
    rolled = np.roll(vertices, -first, axis=0)
    n = len(vertices)
    return rolled, tuple(sorted((c - first) % n for c in corners))


def _check_simple(vertices: np.ndarray, closed: bool) -> None:
    """ValueError when the centreline crosses itself."""
    pts = np.vstack([vertices, vertices[:1]]) if closed else vertices
    a, b = pts[:-1], pts[1:]
    m = len(a)
    if m < 3:
        return
    d = b - a

    def cross(u: np.ndarray, v: np.ndarray) -> np.ndarray:
        return u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]

    rel = a[None, :, :] - a[:, None, :]  # a_j - a_i
    denom = cross(d[:, None, :], d[None, :, :])
    with np.errstate(divide="ignore", invalid="ignore"):
        t = cross(rel, d[None, :, :]) / denom
        u = cross(rel, d[:, None, :]) / denom
    hit = (t > 1e-9) & (t < 1 - 1e-9) & (u > 1e-9) & (u < 1 - 1e-9) & (np.abs(denom) > 1e-15)
    i, j = np.nonzero(np.triu(hit, 2))
    for ii, jj in zip(i, j, strict=True):
        if closed and ii == 0 and jj == m - 1:
            continue
        x = a[ii] + t[ii, jj] * d[ii]
        raise ValueError(f"the centreline crosses itself near ({x[0]:.3f}, {x[1]:.3f}) m")


def _name_of(file: Path) -> str:
    stem = "".join(c if c.isalnum() or c in "_-" else "_" for c in file.stem)
    return stem if stem[:1].isalpha() else f"c_{stem}"


def _first_line(exc: Exception) -> str:
    if isinstance(exc, ValidationError):
        err = exc.errors()[0]
        return f"{'.'.join(str(p) for p in err['loc'])}: {err['msg']}"
    return str(exc).splitlines()[0]


def line_of(data: Any, loc: tuple[Any, ...], default: int) -> int:
    """The line of the value at a pydantic error location, walking the marked YAML values."""
    line, node = default, data
    for n, key in enumerate(loc):
        if isinstance(node, dict) and key in node:
            # the key's own line for the last key (an unknown key), else its value's
            marks = getattr(node, "key_marks" if n == len(loc) - 1 else "value_marks", {})
            if key in marks:
                line = marks[key].line
            node = node[key]
        elif isinstance(node, list) and isinstance(key, int) and key < len(node):
            marks = getattr(node, "marks", [])
            if key < len(marks):
                line = marks[key].line
            node = node[key]
        else:
            break
    return line


def random_channel(rng: np.random.Generator, name: str, closed: bool, sides: int = 4,
                   length: float = 26.5 * INCH) -> ChannelDef:
    """A random definition of about `length`: an open path of mixed arcs and lines, or a
    closed polygon of `sides` sides with filleted corners (benches and tests draw these)."""
    for _ in range(100):
        if closed:
            angles = np.sort(2 * math.pi * (np.arange(sides) + rng.uniform(-0.25, 0.25, sides))
                             / sides)
            radii = rng.uniform(0.85, 1.15, sides)
            pts = np.column_stack([radii * np.cos(angles), radii * np.sin(angles)])
            ring = np.vstack([pts, pts[:1]])
            pts *= length / float(cumulative_length(ring)[-1])
            spec = ChannelFile(name=name, closed=True, centreline=Centreline(
                points=[tuple(p) for p in pts], fillet=float(rng.uniform(0.02, 0.03))))
        else:
            segs: list[Segment] = [Segment(line=float(rng.uniform(0.05, 0.12)))]
            for _ in range(int(rng.integers(2, 4))):
                sign = 1 if rng.random() < 0.5 else -1
                segs.append(Segment(arc=Arc(radius=float(rng.uniform(0.15, 0.4)),
                                            angle=sign * float(rng.uniform(20, 50)))))
                if rng.random() < 0.5:
                    segs.append(Segment(line=float(rng.uniform(0.03, 0.1))))
            probe = _walk(segs, 1.0, False)
            extra = length - float(cumulative_length(probe)[-1])
            if extra < 0.03:
                continue
            segs.append(Segment(line=extra))
            spec = ChannelFile(name=name, closed=False, centreline=Centreline(segments=segs))
        try:
            return build_channel(spec, source=f"random:{name}")
        except ValueError:
            continue
    raise ValueError(f"no random {'closed' if closed else 'open'} channel drawn for {name}")
