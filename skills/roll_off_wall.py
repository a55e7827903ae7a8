"""RollOffWall: drag a rope lying against the channel wall away from it with the closed jaws.

A way out of a wall-blocked pick (/last_failure code wall_blocked): no pad fits between the
rope and the wall, so the closed jaws come down on the rope's top at the wanted point, across it,
press 1 mm into it and move straight away from the channel, dragging and rolling the rope
out; the next pick there finds room for a pad. The same
non-prehensile move a person makes with a fingertip.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from typing import ClassVar

import numpy as np
from pydantic import Field

from bt_gasket.backends.base import Motion, MoveTo, Pose, Release
from bt_gasket.planning import speeds
from bt_gasket.planning.grasp import away_from_wall

from . import pick_place


class RollOffWallParams(pick_place.PickPlaceParams):
    distance: float = Field(0.04, gt=0, le=0.08, description="m: how far to drag the rope "
                            "away from the wall")
    squeeze: float = Field(0.001, ge=0, le=0.004, description="m: the closed tips come down "
                           "this far into the rope's top (on the twin 1 mm holds it with "
                           "about 15 N; 2 mm, 40 to 70 N, slips over it)")
    drag_speed: float = Field(0.02, gt=0, le=0.1, description="m/s of the drag")
    start_in: float = Field(0.001, ge=0, description="m: come down this far from the rope's "
                            "axis toward the wall (the pads must still clear the wall)")
    height: float = Field(0.03, gt=0, description="m above the rope's top to approach from")


class RollOffWall(pick_place.PickPlace):
    """Drag the rope at s away from the channel wall with the closed jaws (a non-prehensile
    way out of a wall-blocked pick)."""

    Params = RollOffWallParams
    params: RollOffWallParams
    WRITES: ClassVar[dict[str, str]] = {}

    def drag(self) -> tuple[np.ndarray, np.ndarray, float]:
        """(start xy, end xy, jaw yaw) of the drag at the wanted point."""
        p = self.params
        _, spec, channel, gasket, g, _, _, flipped = self.located()
        margin = p.end_margin / max(gasket.length, 1e-6)
        s = min(max(g, margin), 1.0 - margin)
        xy, away, _ = away_from_wall(gasket, channel, spec, s, flipped)
        t = gasket.tangent(1.0 - s if flipped else s)
        start = xy - p.start_in * away
        return start, start + p.distance * away, math.atan2(t[1], t[0]) + math.pi / 2

    def motions(self) -> Iterator[Motion]:
        p = self.params
        start, end, yaw = self.drag()
        z = 2 * self.rope_radius - p.squeeze  # the closed tips, into the rope's top
        above = Pose(float(start[0]), float(start[1]), z + p.height, yaw)
        self._stage = "drag"
        yield Release(width=0.0)
        yield MoveTo(above, speeds.TRAVEL)
        yield MoveTo(above.moved(dz=-p.height), speeds.NEAR)
        yield MoveTo(Pose(float(end[0]), float(end[1]), z, yaw), p.drag_speed)
        yield MoveTo(Pose(float(end[0]), float(end[1]), z + p.height, yaw), speeds.NEAR)
        self._stage = "done"
        self.feedback_message = f"dragged the rope {1000 * p.distance:.0f} mm off the wall"
