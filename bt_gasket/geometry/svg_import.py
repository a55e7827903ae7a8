"""A channel's centreline from an SVG path, so a user can draw one (svgelements parses it).

Path data (M/L/H/V/A/C/S/Q/T/Z, absolute or relative) is read by svgelements; straight
segments keep only their ends (so a polygon's corners stay sharp) and curves are sampled
every CURVE_STEP. SVG's y axis points down; the points come back with y up.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

__all__ = ["PX", "svg_document_path", "svg_path_points"]

PX = 0.0254 / 96  # metres per SVG pixel (CSS: 96 px to the inch)
CURVE_STEP = 0.002  # m


def svg_path_points(d: str, scale: float) -> tuple[np.ndarray, bool]:
    """(points (N,2) in metres with y up, closed) of the first subpath of path data `d`.

    `scale` is metres per path unit. A path with a second subpath (a second M) is refused:
    a channel is one line.
    """
    import svgelements as se

    try:
        path = se.Path(d)
    except Exception as exc:  # svgelements raises plain errors for bad path data
        raise ValueError(f"cannot parse the SVG path data: {exc}") from None
    return _points(path, scale)


def svg_document_path(file: Path, path_id: str | None = None) -> tuple[np.ndarray, bool]:
    """(points in metres, closed) of a path element of an SVG file (`path_id`, or the only one).

    Lengths follow the document's width/height units and viewBox (svgelements resolves them
    to pixels at 96 per inch) and every transform on the way.
    """
    import svgelements as se

    try:
        doc = se.SVG.parse(str(file), ppi=96.0)
    except Exception as exc:
        raise ValueError(f"cannot read the SVG file: {exc}") from None
    paths = [e for e in doc.elements() if isinstance(e, se.Path)]
    shapes = [e for e in doc.elements() if isinstance(e, se.Shape) and not isinstance(e, se.Path)]
    if path_id is not None:
        paths = [p for p in paths if p.id == path_id]
        if not paths:
            raise ValueError(f"no <path id={path_id!r}> in the SVG file")
    if not paths and shapes:  # a <polyline>, <polygon>, <rect> or <circle> drawn as a shape
        paths = [se.Path(shapes[0])]
    if not paths:
        raise ValueError("the SVG file has no path: draw the centreline as one <path>")
    if len(paths) > 1:
        ids = [p.id for p in paths]
        raise ValueError(f"the SVG file has {len(paths)} paths ({ids}); name one with path_id")
    return _points(paths[0], PX)


def _points(path: object, scale: float) -> tuple[np.ndarray, bool]:
    import svgelements as se

    pts: list[tuple[float, float]] = []
    closed = False
    moves = 0
    for seg in path:  # type: ignore[attr-defined]
        if isinstance(seg, se.Move):
            moves += 1
            if moves > 1:
                raise ValueError("the SVG path has more than one subpath (a second M/m): a "
                                 "channel is one line")
            pts.append((seg.end.x, seg.end.y))
        elif isinstance(seg, se.Close):
            closed = True
            if pts and seg.end is not None:
                pts.append((seg.end.x, seg.end.y))
            break
        elif isinstance(seg, se.Line):
            pts.append((seg.end.x, seg.end.y))
        else:
            length = float(seg.length()) * scale
            n = max(2, math.ceil(length / CURVE_STEP))
            for t in np.linspace(0.0, 1.0, n + 1)[1:]:
                p = seg.point(float(t))
                pts.append((p.x, p.y))
    arr = np.array(pts, dtype=float) * scale
    if len(arr) < 2:
        raise ValueError("the SVG path has fewer than two points")
    arr[:, 1] = -arr[:, 1]
    keep = np.concatenate([[True], np.linalg.norm(np.diff(arr, axis=0), axis=1) > 1e-9])
    arr = arr[keep]
    if closed and len(arr) > 1 and np.linalg.norm(arr[-1] - arr[0]) < 1e-9:
        arr = arr[:-1]
    return arr, closed
