"""DragAlong: pull a rope lying snug along the wall by one end, along the channel and past its end.

A way out of a wall-blocked pick (/last_failure code wall_blocked) where every other one has
failed: a rope lying against the channel's inner (concave) side all along it has no point a
pad fits beside, rolls barely move it (a rope bent along an arc barely rolls) and the re-lay
needs a pick too. A person pins it near one end with a fingertip and slides that end along the
channel and out past the channel's end: the rope behind is pulled taut, and a taut rope on the
concave side of an arc takes the chord, away from the wall, so the next pick finds room for a
pad; the pulled end lies past the channel's end, where no wall is. A wanted point between the
jaws and the pulled end is pushed along, not pulled taut: it is slid only until it lies just
past the channel's end, clear of the wall, where the next pick finds it. The closed jaws press
the rope's top as the roll does (the descent force-guarded, the pads' wall-side edge off the body),
then follow the channel at that offset, and past its end go straight on along its last tangent.
"""

from __future__ import annotations

import math
from typing import ClassVar, Literal

import numpy as np
from pydantic import Field

from bt_gasket.backends.base import MoveTo, Pose
from bt_gasket.planning import speeds
from bt_gasket.planning.grasp import PickOutOfBox
from bt_gasket.skill import Motions

from . import pick_place
from .roll_off_wall import FeelParams, feel_rope


class DragAlongParams(FeelParams):
    end: Literal["nearer", "start", "end"] = Field("nearer", description="which end of the "
                                                    "gasket is pulled: the one nearer the "
                                                    "wanted point, its start (s=0) or its end")
    grip_from_end: float = Field(0.05, gt=0, le=0.2, description="m along the gasket from "
                                 "the pulled end where the jaws press it")
    distance: float = Field(0.15, gt=0, le=0.3, description="m the jaws slide the rope along "
                            "the channel (past its end, straight on; cut short at the "
                            "workspace box's edge). On the twin's curved channel 80 mm left "
                            "the middle 2 mm off the wall, 150 mm 9-11 mm (a pad's room)")
    squeeze: float = Field(0.002, ge=0, le=0.004, description="m: the slide runs this far "
                           "below the felt height, to hold the rope as it is pulled")
    drag_speed: float = Field(0.01, gt=0, le=0.1, description="m/s of the slide")
    end_clear: float = Field(0.03, ge=0, le=0.15, description="m: a wanted point between "
                             "the jaws and the pulled end is pushed, not pulled taut, so the "
                             "slide stops once it lies this far past the channel's end (on the "
                             "twin's snug scene, a point 30 mm from the rope's end: slides of "
                             "40-42 mm let the pick seat it, 32 mm left it off the channel, 52 "
                             "mm and more a pick stopped on the body, 150 mm laid it on the "
                             "mouth). 0: the full distance")
    step: float = Field(0.005, gt=0, le=0.02, description="m between waypoints along the "
                        "channel (the slide follows its curve)")


class DragAlong(pick_place.PickPlace):
    """Press the rope near one end with the closed jaws and slide it along the channel and out
    past its end (a way out for a rope snug along the wall its whole length)."""

    Params = DragAlongParams
    params: DragAlongParams
    WRITES: ClassVar[dict[str, str]] = {}
    _distance: float = 0.0  # m: the slide path() planned (cut short for a point at the end)

    def path(self) -> list[tuple[float, float, float]]:
        """(x, y, yaw) waypoints of the slide, the first where the jaws press the rope; the
        slide stops at the last one inside the workspace box (PickOutOfBox: none is)."""
        p = self.params
        _, spec, channel, gasket, g, _, _, flipped = self.located()
        phys_wanted = 1.0 - g if flipped else g
        if p.end == "nearer":
            pulled = 0.0 if phys_wanted <= 0.5 else 1.0
        else:
            pulled = 0.0 if (p.end == "start") != flipped else 1.0
        g_len = max(gasket.length, 1e-6)
        from_end = abs(phys_wanted - pulled) * g_len
        grip = min(p.grip_from_end / g_len, 0.5)
        phys = grip if pulled == 0.0 else 1.0 - grip
        xy = np.asarray(gasket.point(phys), dtype=float)
        u0, _ = channel.nearest(xy)
        u_end, _ = channel.nearest(np.asarray(gasket.point(pulled), dtype=float))
        sign = 1.0 if u_end > u0 or (u_end == u0 and u0 >= 0.5) else -1.0
        centre = np.asarray(channel.point(u0), dtype=float)
        t0 = channel.tangent(u0)
        normal0 = np.array([-t0[1], t0[0]])
        side = 1.0 if float(np.dot(xy - centre, normal0)) >= 0 else -1.0
        lateral = max(abs(float(np.dot(xy - centre, normal0))),
                      spec.body_width / 2 + p.pad_thickness + p.pad_clearance)
        c_len = max(channel.length, 1e-6)
        distance = p.distance
        if p.end_clear > 0 and from_end <= p.grip_from_end:
            u_w, _ = channel.nearest(np.asarray(gasket.point(phys_wanted), dtype=float))
            to_end = (u_w if sign < 0 else 1.0 - u_w) * c_len
            distance = min(distance, to_end + p.end_clear)
        self._distance = distance
        box = self.workspace()
        out: list[tuple[float, float, float]] = []
        n = max(math.ceil(distance / p.step), 1)
        for k in range(n + 1):
            d = k * distance / n
            u = u0 + sign * d / c_len
            inside = min(max(u, 0.0), 1.0)
            t = channel.tangent(inside)
            normal = np.array([-t[1], t[0]])
            point = (np.asarray(channel.point(inside), dtype=float) + side * lateral * normal
                     + (u - inside) * c_len * t)  # past the end: straight on
            if not box.contains_xy(float(point[0]), float(point[1]), p.edge_margin):
                break
            out.append((float(point[0]), float(point[1]), math.atan2(t[1], t[0]) + math.pi / 2))
        if len(out) < 2:
            raise PickOutOfBox(f"the rope {1000 * p.grip_from_end:.0f} mm from its "
                               f"{'start' if pulled == 0.0 else 'end'} lies at the workspace "
                               "box's edge: no room to slide it along the channel")
        return out

    def motions(self) -> Motions:
        p = self.params
        path = self.path()
        x0, y0, yaw0 = path[0]
        top = yield from feel_rope(self, x0, y0, yaw0)
        z = top - p.squeeze
        self._stage = "drag"
        for x, y, yaw in path[1:]:
            yield MoveTo(Pose(x, y, z, yaw), p.drag_speed)
        x1, y1, yaw1 = path[-1]
        yield MoveTo(Pose(x1, y1, z + p.height, yaw1), speeds.NEAR)
        self._stage = "done"
        self.feedback_message = (f"slid the rope {1000 * self._distance:.0f} mm along the "
                                 f"channel by its end (felt its top at "
                                 f"{1000 * (z + p.squeeze):.1f} mm)")
