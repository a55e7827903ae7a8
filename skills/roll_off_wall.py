"""RollOffWall: drag a rope lying against the channel wall away from it with the closed jaws.

A way out of a wall-blocked pick (/last_failure code wall_blocked): no pad fits between the
rope and the wall, so the closed jaws come down on the rope's top, feel for it (a press until a
small down force) and move straight away from the channel at the height where they felt it,
dragging and rolling the rope out; the next pick there finds room for a pad. The same
non-prehensile move a person makes with a fingertip.

Where the jaws come down is set from the channel, not from the rope: a rope against the wall
has its axis one radius off the body's side, and closed pads centred on it reach over the body
(they are 16 mm across) and land on its top edge (on the twin, the 120 N protective stop at
z = 17-19 mm, once taken for a rope leaning on the wall). So the pads' wall-side edge stays
`pad_clearance` off the body and the 9 mm tips below them cover the rope's axis. The descent is
force-guarded, not to a height: a perceived rope may be a few millimetres off, and a descent
to a fixed height then squeezes it or meets nothing.
"""

from __future__ import annotations

import math
from collections.abc import Generator
from typing import Any, ClassVar

import numpy as np
from pydantic import Field

from bt_gasket.backends.base import Motion, MoveTo, Pose, PressUntil, Release
from bt_gasket.planning import speeds
from bt_gasket.planning.grasp import away_from_wall
from bt_gasket.skill import Motions

from . import pick_place

DWELL_SPEED = 0.002  # m/s: the drag's last millimetres


class FeelParams(pick_place.PickPlaceParams):
    """What a closed-jaw move on the rope shares: it feels for the rope's top before it
    moves, and keeps the pads off the channel body's side."""

    down_force: float = Field(10.0, gt=0, le=30.0, description="N: the press that feels "
                              "the rope's top; the move holds the height where it was felt")
    pad_clearance: float = Field(0.0015, ge=0, le=0.01, description="m: the closed pads' "
                                 "wall-side edge stays this far off the channel body's side")
    height: float = Field(0.03, gt=0, description="m above the rope's top to approach from")
    feel_from: float = Field(0.008, gt=0, le=0.03, description="m above the top of a rope "
                             "lying on the table where the descent slows to feel for it")
    feel_depth: float = Field(0.006, gt=0, le=0.013, description="m below that top the "
                              "feel may go before it counts as no rope there")


class RollOffWallParams(FeelParams):
    distance: float = Field(0.04, gt=0, le=0.08, description="m the jaws drag away from the "
                            "wall (the rope rolls under them and moves a fraction of it: on "
                            "the twin's straight wall scene 9 mm of 40)")
    squeeze: float = Field(0.001, ge=0, le=0.004, description="m: the drag runs this far "
                           "below the felt height, to hold the rope (2 mm slips over it)")
    drag_speed: float = Field(0.004, gt=0, le=0.1, description="m/s of the drag: slow, so "
                              "the rope rolls no faster than 2 mm/s as the jaws leave it (the "
                              "twin's rope rolls on without resistance; a real one stops)")
    dwell: float = Field(0.004, ge=0, le=0.02, description="m of the drag's end covered at a "
                         "crawl (2 mm/s) before the jaws lift (on the twin's wall scenes the "
                         "rope has left the tips by then; 0: none)")


def feel_rope(skill: pick_place.PickPlace, x: float, y: float, yaw: float
              ) -> Generator[Motion, dict[str, Any], float]:
    """Close the jaws, travel above (x, y) and press down until the rope's top is felt: the
    z of that top (a rope lying on the table's when nothing was met)."""
    p = skill.params
    assert isinstance(p, FeelParams)
    top = 2 * skill.rope_radius  # of a rope lying on the table; the feel finds the real one
    above = Pose(x, y, top + p.height, yaw)
    skill._stage = "feel"
    yield Release(width=0.0)
    yield MoveTo(above, speeds.TRAVEL, joint_ok=True)  # the travel there: nothing carried
    yield MoveTo(above.moved(dz=p.feel_from - p.height), speeds.NEAR)
    info = yield PressUntil(force_n=p.down_force, max_travel=p.feel_from + p.feel_depth,
                            speed=speeds.PRESS_CONTACT)
    return float(info.get("contact_z", top))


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
        # the closed pads (one pad thickness each side of the tool) clear the body's side
        u, _ = channel.nearest(xy)
        centre = np.asarray(channel.point(u), dtype=float)
        lateral = max(float(np.dot(xy - centre, away)),
                      spec.body_width / 2 + p.pad_thickness + p.pad_clearance)
        start = centre + lateral * away
        # the rope rolls ahead of the jaws: their end stays inside the camera's view
        end = self.laid_in_view(start, start + p.distance * away)
        return start, end, math.atan2(t[1], t[0]) + math.pi / 2

    def motions(self) -> Motions:
        p = self.params
        start, end, yaw = self.drag()
        top = yield from feel_rope(self, float(start[0]), float(start[1]), yaw)
        z = top - p.squeeze
        self._stage = "drag"
        stop = end - p.dwell * (end - start) / max(float(np.linalg.norm(end - start)), 1e-9)
        yield MoveTo(Pose(float(stop[0]), float(stop[1]), z, yaw), p.drag_speed)
        if p.dwell > 0:  # a rope still under the tips comes to rest with them
            yield MoveTo(Pose(float(end[0]), float(end[1]), z, yaw), DWELL_SPEED)
        yield MoveTo(Pose(float(end[0]), float(end[1]), z + p.height, yaw), speeds.NEAR)
        self._stage = "done"
        self.feedback_message = (f"dragged the rope {1000 * p.distance:.0f} mm off the wall "
                                 f"(felt its top at {1000 * (z + p.squeeze):.1f} mm)")
