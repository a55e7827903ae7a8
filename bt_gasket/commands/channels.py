"""`bt-gasket channels [FILE...] [--thumbnails DIR] [--json]`: the registered channels.

Lists the built-in channels, those of BT_GASKET_CHANNELS and the files given (each is read and
validated, so this also checks a new channel.yaml: a bad one exits 2 with FILE:LINE), with
their shape figures; `--thumbnails DIR` draws a PNG of each (OpenCV).
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from bt_gasket.geometry.channels import ChannelDef


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("channels", help="list the channels (built-in and files), thumbnails",
                       description="List every registered channel with its figures; FILEs "
                       "(channel .yaml or .svg) are validated and added to the list.")
    p.add_argument("files", nargs="*", metavar="FILE", help="channel files to add and check")
    p.add_argument("--thumbnails", metavar="DIR", help="write NAME.png of each channel here")
    p.add_argument("--json", action="store_true", help="print the list as JSON")
    p.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    from bt_gasket.geometry import channel_registry

    for file in args.files:
        channel_registry.register_file(file)
    rows = [describe(d) for d in channel_registry.definitions()]
    if args.thumbnails:
        out = Path(args.thumbnails)
        out.mkdir(parents=True, exist_ok=True)
        for definition in channel_registry.definitions():
            write_thumbnail(definition, out / f"{definition.kind}.png")
    if args.json:
        print(json.dumps(rows, indent=2))
        return 0
    from rich.console import Console
    from rich.table import Table

    table = Table(title="channels")
    for col in ("name", "shape", "length mm", "corners", "tightest bend mm", "body mm",
                "groove mm", "source"):
        table.add_column(col)
    for r in rows:
        bend = r["tightest_bend_mm"]
        table.add_row(r["name"], "closed" if r["closed"] else "open", f"{r['length_mm']:.1f}",
                      str(r["corners"]), "straight" if bend is None else f"{bend:.1f}",
                      f"{r['body_width_mm']:.1f}", f"{r['groove_width_mm']:.1f}", r["source"])
    Console().print(table)
    return 0


def describe(definition: ChannelDef) -> dict[str, Any]:
    """The figures of one channel, in millimetres."""
    bend = definition.tightest_bend
    return {
        "name": definition.kind,
        "closed": definition.closed,
        "length_mm": round(definition.length * 1000, 1),
        "corners": definition.n_corners,
        "tightest_bend_mm": None if math.isinf(bend) else round(bend * 1000, 1),
        "body_width_mm": round(definition.body_width * 1000, 1),
        "groove_width_mm": round(definition.inner_width * 1000, 1),
        "groove_depth_mm": round(definition.depth * 1000, 1),
        "rim_height_mm": round(definition.height * 1000, 1),
        "source": definition.source or "built-in",
    }


def write_thumbnail(definition: ChannelDef, path: Path, size: int = 320) -> None:
    """A top view: the body (grey), the centreline (white), its start (green), corners (red)."""
    import cv2
    import numpy as np

    from bt_gasket.errors import ConfigError

    rings = definition.outline()
    pts = np.vstack(rings)
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    margin = 16
    scale = (size - 2 * margin) / float(max(hi - lo))

    def px(xy: np.ndarray) -> np.ndarray:
        p = (np.asarray(xy) - (lo + hi) / 2) * scale
        return np.round(np.column_stack([size / 2 + p[:, 0], size / 2 - p[:, 1]]) * 16).astype(
            np.int32)

    image = np.full((size, size, 3), 235, np.uint8)
    cv2.fillPoly(image, [px(r) for r in rings], (70, 70, 70), cv2.LINE_AA, shift=4)
    line = definition.polyline()
    cv2.polylines(image, [px(line)], False, (255, 255, 255), 1, cv2.LINE_AA, shift=4)
    start = px(line[:1])[0]
    cv2.circle(image, (int(start[0]), int(start[1])), 5 * 16, (40, 170, 40), -1, cv2.LINE_AA,
               shift=4)
    corners = definition.corners if definition.closed else definition.bends()[0]
    for c in px(np.asarray(definition.vertices)[list(corners)]) if len(corners) else []:
        cv2.circle(image, (int(c[0]), int(c[1])), 4 * 16, (40, 40, 220), -1, cv2.LINE_AA,
                   shift=4)
    cv2.putText(image, definition.kind, (8, 20), cv2.FONT_HERSHEY_SIMPLEX, 0.55, (0, 0, 0), 1,
                cv2.LINE_AA)
    if not cv2.imwrite(str(path), image):
        raise ConfigError(f"{path}: cannot write the thumbnail")
