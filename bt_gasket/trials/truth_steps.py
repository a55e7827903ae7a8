"""The twin's truth after every skill that moved the rope: how a trial got to its outcome.

The paper explains its failures step by step (a first press that did not seat, a slide that
caught a raised stretch and dragged it out, a corner that unseated the long side). A final
insertion share cannot show that; this trace can. After each skill ends, the rope is compared
with the last recorded state, and where it moved the outcome is scored again from ground truth,
with the inserted share of each eighth of the rope (rope order, from its first vertex) and, on
a closed channel, the share of each side's length that holds inserted gasket (the paper's
trapezoid story is of sides: the long one in, then unseated going round a corner). Reading the
state changes nothing, so a trial with the trace runs tick for tick as one without it.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from py_trees.behaviour import Behaviour

from bt_gasket.evaluation.truth import SAMPLES, aligned_mask, inserted_mask
from bt_gasket.events import RunResult, TickFrame, kind_of
from bt_gasket.geometry.channels import ChannelDef, Pose2D
from bt_gasket.geometry.paths import resample

__all__ = ["MOVED", "PIECES", "TruthSteps", "side_coverage"]

MOVED = 0.001  # m a rope vertex must have moved since the last entry for a new one
PIECES = 8  # the rope's eighths, the paper's finest plan points on open channels
SIDE_STEP = 0.002  # m between the samples of a side's centreline


def side_coverage(held_xy: np.ndarray, channel: ChannelDef, pose: Pose2D) -> dict[str, float]:
    """{side name: share of its centreline within one groove width of inserted gasket} for a
    closed channel, sides in perimeter order from corner 0 (a repeated name gets " 2")."""
    if not channel.closed or not channel.corners:
        return {}
    v = np.asarray(channel.vertices, dtype=float)
    ends = [*channel.corners[1:], len(v)]
    out: dict[str, float] = {}
    for k, (a, b) in enumerate(zip(channel.corners, ends, strict=True)):
        line = np.vstack([v[a:b + 1], v[:1]]) if b == len(v) else v[a:b + 1]
        pts = resample(line, max(int(np.sum(np.linalg.norm(np.diff(line, axis=0), axis=1))
                                     / SIDE_STEP), 2))
        world = pose.apply(pts)
        if len(held_xy):
            d = np.linalg.norm(world[:, None, :] - held_xy[None, :, :], axis=2).min(axis=1)
            share = float(np.mean(d <= channel.inner_width))
        else:
            share = 0.0
        name = channel.side_names[k] if k < len(channel.side_names) else f"side {k + 1}"
        while name in out:
            name = f"{name} 2"
        out[name] = round(share, 3)
    return out


class TruthSteps:
    """An executive observer keeping [{t, skill, name, status, alignment, insertion, eighths,
    moved_mm}, ...]: one entry at the start and one after every skill that moved the rope."""

    def __init__(self, backend: Any) -> None:
        self.backend = backend
        self.entries: list[dict[str, Any]] = []
        self._skills: dict[int, tuple[str, str]] = {}
        self._last: np.ndarray | None = None

    def start(self, root: Behaviour, nodes: Sequence[Behaviour]) -> None:
        from bt_gasket.skill import Skill

        self._skills = {i: (kind_of(n), n.name) for i, n in enumerate(nodes)
                        if isinstance(n, Skill)}
        self.entries = []
        self._last = None
        self._record(0.0, 0, "start", "", "")

    def tick(self, frame: TickFrame) -> None:
        for i, status in frame.finished:
            skill = self._skills.get(i)
            if skill is not None:
                self._record(frame.time, frame.tick, skill[0], skill[1], status)

    def end(self, result: RunResult) -> None:
        pass

    def _record(self, t: float, tick: int, skill: str, name: str, status: str) -> None:
        truth = self.backend.truth()
        vertices = np.asarray(truth.vertices, dtype=float)
        moved = 0.0 if self._last is None else float(
            np.linalg.norm(vertices - self._last, axis=1).max())
        if self._last is not None and moved < MOVED:
            return
        self._last = vertices.copy()
        pts = resample(vertices, SAMPLES)
        aligned = aligned_mask(pts, truth.channel, truth.pose)
        inserted = inserted_mask(pts, truth.channel, truth.pose, truth.rope_radius)
        self.entries.append({
            "t": round(float(t), 3), "tick": int(tick), "skill": skill, "name": name,
            "status": status, "alignment": round(float(aligned.mean()), 4),
            "insertion": round(float(inserted.mean()), 4),
            "eighths": [round(float(p.mean()), 3) for p in np.array_split(inserted, PIECES)],
            "moved_mm": round(moved * 1000, 1),
        })
        sides = side_coverage(pts[inserted][:, :2], truth.channel, truth.pose)
        if sides:
            self.entries[-1]["sides"] = sides
