"""An overlay a person can check at a glance: what perception saw and what it concluded.

Observed channel contour (yellow), fitted template silhouette outline (magenta), the ordered
channel centreline and the gasket with an index colour ramp (start dark, end bright), channel
ends or corners (numbered), gasket ends g0/g1, the plan's waypoints when given, and a caption
with the kind, pose, score, or the reason perception failed.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from bt_gasket.blackboard import ChannelEstimate, InsertionPlan, PickPlace, Press, SlideStep
from bt_gasket.geometry.camera import CameraModel, Frame
from bt_gasket.geometry.paths import Polyline
from bt_gasket.perception.channel import ChannelDetection
from bt_gasket.perception.gasket import GasketDetection

YELLOW, MAGENTA, GREEN, RED, CYAN, WHITE = (
    (255, 220, 0), (255, 0, 255), (0, 255, 0), (255, 40, 40), (0, 220, 255), (255, 255, 255))


def _pt(p: np.ndarray) -> tuple[int, int]:
    return round(float(p[0])), round(float(p[1]))


def _ramp(n: int, colormap: int) -> np.ndarray:
    idx = np.linspace(0, 255, max(n, 1)).astype(np.uint8).reshape(-1, 1)
    return cv2.applyColorMap(idx, colormap).reshape(-1, 3)[:, ::-1]  # BGR -> RGB


def _polyline_ramp(image: np.ndarray, px: np.ndarray, colormap: int, thickness: int) -> None:
    colors = _ramp(len(px) - 1, colormap)
    pts = np.rint(px).astype(int)
    for i in range(len(pts) - 1):
        cv2.line(image, tuple(pts[i]), tuple(pts[i + 1]), tuple(int(c) for c in colors[i]),
                 thickness, cv2.LINE_AA)


def _label(image: np.ndarray, text: str, at: np.ndarray, color: tuple[int, int, int]) -> None:
    x, y = _pt(at)
    x, y = x + 6, y - 6
    cv2.putText(image, text, (x, y), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (0, 0, 0), 3, cv2.LINE_AA)
    cv2.putText(image, text, (x, y), cv2.FONT_HERSHEY_SIMPLEX, 0.45, color, 1, cv2.LINE_AA)


def _to_px(camera: CameraModel, points: np.ndarray, z: float) -> np.ndarray:
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    return camera.world_to_pixel(np.column_stack([pts, np.full(len(pts), z)]))


def draw_overlay(frame: Frame, channel: ChannelDetection | None = None,
                 gasket: GasketDetection | None = None, plan: InsertionPlan | None = None,
                 errors: list[str] | None = None) -> np.ndarray:
    """An RGB image: the frame with everything perception found drawn over it."""
    image = np.ascontiguousarray(frame.image.copy())
    camera = frame.camera
    caption: list[tuple[str, tuple[int, int, int]]] = []
    if channel is not None:
        est = channel.estimate
        rim = camera.table_z + est.rim_height
        cv2.polylines(image, [channel.candidate.contour_px.astype(np.int32).reshape(-1, 1, 2)],
                      True, YELLOW, 1, cv2.LINE_AA)
        roi = channel.candidate.roi
        sil = channel.template.render(channel.pose, camera, roi.shape, roi.offset)
        contours, _ = cv2.findContours(sil, cv2.RETR_LIST, cv2.CHAIN_APPROX_SIMPLE)
        cv2.drawContours(image, contours, -1, MAGENTA, 1, cv2.LINE_AA, offset=(roi.x0, roi.y0))
        line = est.centreline if not est.closed else np.vstack([est.centreline,
                                                                 est.centreline[:1]])
        _polyline_ramp(image, _to_px(camera, line, rim), cv2.COLORMAP_VIRIDIS, 2)
        marks = est.corners if est.closed else est.endpoints
        prefix = "k" if est.closed else "c"
        for i, p in enumerate(_to_px(camera, marks, rim) if marks is not None else []):
            cv2.circle(image, _pt(p), 5, RED if est.closed
                       else GREEN, 2, cv2.LINE_AA)
            _label(image, f"{prefix}{i}", p, WHITE)
        caption.append((f"{est.kind}  x={est.pose.x * 1000:.1f} mm  y={est.pose.y * 1000:.1f} mm"
                        f"  yaw={math.degrees(est.pose.yaw):.2f} deg  overlap={est.score:.2f}",
                        WHITE))
        if plan is not None:
            _draw_plan(image, camera, est, plan)
    if gasket is not None:
        _polyline_ramp(image, gasket.path_px, cv2.COLORMAP_PLASMA, 2)
        for i, p in enumerate([gasket.path_px[0], gasket.path_px[-1]]):
            cv2.circle(image, _pt(p), 5, CYAN, 2, cv2.LINE_AA)
            _label(image, f"g{i}", p, CYAN)
        caption.append((f"gasket {gasket.estimate.length * 1000:.0f} mm", WHITE))
    for reason in errors or []:
        caption.append((reason, RED))
    for i, (text, color) in enumerate(caption):
        y = 18 + 18 * i
        cv2.putText(image, text[:110], (8, y), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (0, 0, 0), 3,
                    cv2.LINE_AA)
        cv2.putText(image, text[:110], (8, y), cv2.FONT_HERSHEY_SIMPLEX, 0.45, color, 1,
                    cv2.LINE_AA)
    return image


def plan_points(channel: ChannelEstimate, plan: InsertionPlan) -> list[tuple[str, np.ndarray]]:
    """(label, world xy) of every step's channel point: place/press points, slide starts."""
    out = []
    for i, step in enumerate(plan.steps):
        if isinstance(step, PickPlace | Press):
            s = step.channel_s
        elif isinstance(step, SlideStep):
            s = step.from_s
        else:  # pragma: no cover - the Step union is closed
            continue
        line = channel.centreline
        if step.segment is not None and channel.segments:
            line = channel.segments[step.segment % len(channel.segments)]
        out.append((f"{i}{step.op[0]}", Polyline(line).point(s)))
    return out


def _draw_plan(image: np.ndarray, camera: CameraModel, channel: ChannelEstimate,
               plan: InsertionPlan) -> None:
    rim = camera.table_z + channel.rim_height
    for label, point in plan_points(channel, plan):
        p = _to_px(camera, point, rim)[0]
        cv2.drawMarker(image, _pt(p), WHITE, cv2.MARKER_CROSS, 9,
                       1, cv2.LINE_AA)
        _label(image, label, p, WHITE)
