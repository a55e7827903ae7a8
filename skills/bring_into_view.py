"""BringIntoView: pick the gasket where it runs out of the camera's image and lay it back inward.

The recovery for "the gasket runs out of the image" (/last_failure code gasket_out_of_view):
the overhead camera does not see the whole workspace box (on the twin, the strip of table
near the robot's base below about y = -0.38 m), and a gasket that leaves the image cannot be
seen end to end, so every plan on it is a guess about the hidden part. A person picks the
rope just inside the edge where it leaves the view and lays it down further in, the hidden
stretch trailing after it; the next look then sees both ends.

It needs a look that accepted the partial gasket (`perceive` with `min_visible` below 0.85):
its end at the image edge is where the rope leaves the view. The pick is `inset` along the
rope from that end (the jaws then close on rope the camera saw), further along where the arm
does not reach there (beside the robot's base), found as a pick-place finds one (clear of
the wall, inside the workspace box). The lay-down moves it the hidden length plus `extra`
(at most `max_distance`) away from that edge and across the rope, away from the rest of it,
so the rope bends in rather than being pushed along or laid across itself; it stays
`margin_px` inside the image and inside the workspace box.
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import ClassVar

import numpy as np
from pydantic import Field

from bt_gasket import blackboard as bb
from bt_gasket.backends.base import Motion, Pose
from bt_gasket.geometry.camera import CameraModel
from bt_gasket.geometry.camera_view import (
    VIEW_MARGIN_PX,
    edge_distance_px,
    in_view,
    inward,
    pulled_into_view,
)
from bt_gasket.geometry.paths import Polyline
from bt_gasket.geometry.workspace import REACHABLE
from bt_gasket.planning.channel_path import ChannelPath, gasket_flipped, gasket_path
from bt_gasket.planning.grasp import PlaceOutOfBox

from . import pick_place


class BringIntoViewParams(pick_place.PickPlaceParams):
    inset: float = Field(0.04, gt=0, le=0.2, description="m along the rope from its end at "
                         "the image edge to pick (rope the camera saw)")
    extra: float = Field(0.04, ge=0, le=0.2, description="m the lay-down moves beyond the "
                         "hidden length (the trailing rope comes in less than the jaws move)")
    max_search: float = Field(0.25, ge=0, description="m further along the rope the pick may "
                              "move to reach a point the arm reaches (near the robot's base)")
    reach_margin: float = Field(0.03, ge=0, description="m the pick stays inside the "
                                "reachable area (clear of the base's folded-wrist zone)")
    max_distance: float = Field(0.2, gt=0, le=0.4, description="m: the longest lay-down")
    edge_px: float = Field(4.0, ge=0, description="px: an end this close to the image edge "
                           "is where the rope leaves the view")
    margin_px: float = Field(VIEW_MARGIN_PX, ge=0, description="px the lay-down stays inside "
                             "the image")
    gasket_length: float = Field(0.673, gt=0, description="m: the whole gasket (the paper's "
                                 "26.5 in), for the length hidden out of view")


class BringIntoView(pick_place.PickPlace):
    """Pick the gasket just inside the image edge it runs out of and lay it down further in
    (the recovery for a gasket out of the camera's view)."""

    Params = BringIntoViewParams
    params: BringIntoViewParams
    READS: ClassVar[dict[str, str]] = {
        bb.FRAME: "the camera model of the last look",
        bb.CHANNEL: "the perceived channel",
        bb.GASKET: "the perceived gasket, partly out of view",
        bb.PLAN: "the plan, for the gasket's orientation (when there is one)",
    }
    WRITES: ClassVar[dict[str, str]] = {}

    def wanted(self) -> tuple[float | None, float, int | None]:
        """The gasket fraction (in the plan's sense) `inset` in from the end at the edge."""
        p = self.params
        gasket_est = self.perceived(bb.GASKET)
        gasket = gasket_path(gasket_est)
        camera = self.camera()
        z = camera.table_z + self.rope_radius
        near = edge_distance_px(camera, gasket_est.endpoints, z)
        if float(near.min()) > p.edge_px:
            raise ValueError("the gasket's ends both lie inside the image: no end runs out of "
                             "view to bring in")
        phys = self._reachable_inset(gasket, camera, z, first=int(np.argmin(near)) == 0)
        plan = self.read(bb.PLAN)
        flipped = plan is not None and gasket_flipped(
            plan, ChannelPath.of(self.perceived(bb.CHANNEL)), gasket)
        g = 1.0 - phys if flipped else phys
        return g, g, None

    def _reachable_inset(self, gasket: Polyline, camera: CameraModel, z: float,
                         first: bool) -> float:
        """The physical fraction nearest the end at the edge, at least `inset` in, that the
        arm reaches and the camera sees: beside the robot's base (where the image ends) the
        wrist folds into the arm closer than 0.22 m to the base axis, and a pick there meets
        a singularity or a self-collision."""
        p = self.params
        length = max(gasket.length, 1e-6)
        for d in np.arange(p.inset, min(p.inset + p.max_search, length / 2), 0.005):
            phys = d / length if first else 1.0 - d / length
            xy = gasket.point(phys)
            r = float(np.linalg.norm(xy - np.asarray(REACHABLE.base_xy)))
            if (REACHABLE.reach_min + p.reach_margin <= r <= REACHABLE.reach_max - p.reach_margin
                    and in_view(camera, xy[None], p.edge_px + 10.0, z)[0]):
                return float(phys)
        raise ValueError(f"no point of the gasket within {1000 * (p.inset + p.max_search):.0f} "
                         "mm of its end at the image edge that the arm reaches")

    def camera(self) -> CameraModel:
        frame = self.read(bb.FRAME)
        if frame is None:
            raise ValueError("no /frame: run perceive first")
        camera: CameraModel = frame.camera
        return camera

    def compute_target(self) -> pick_place.Target:
        p = self.params
        t = self.unchecked_target()  # only the pick counts: nothing is placed in the channel
        gasket_est = self.perceived(bb.GASKET)
        camera = self.camera()
        z = camera.table_z + self.rope_radius
        near = edge_distance_px(camera, gasket_est.endpoints, z)
        end = np.asarray(gasket_est.endpoints[int(np.argmin(near))], dtype=float)
        pick = np.array([t.pick.x, t.pick.y])
        # away from the edge, and across the rope away from the rest of it: a rope running
        # straight out of the image is bent in, not pushed along or laid across itself
        n_in = inward(camera, end, z)
        tangent = end - pick
        tangent = tangent / max(float(np.linalg.norm(tangent)), 1e-9)
        across = np.array([-tangent[1], tangent[0]])
        body = np.asarray(gasket_est.centreline, dtype=float).mean(axis=0) - pick
        if float(across @ body) > 0:
            across = -across
        direction = n_in + across
        direction = direction / max(float(np.linalg.norm(direction)), 1e-9)
        if float(direction @ n_in) < 0.5:  # across points back out: straight in instead
            direction = n_in
        hidden = max(p.gasket_length - gasket_est.length, 0.0)
        distance = min(hidden + p.extra, p.max_distance)
        down = pulled_into_view(camera, pick, pick + distance * direction, p.margin_px, z)
        box = self.workspace()
        inside = box.pulled_in(pick, down, p.edge_margin)
        if inside is None:
            raise PlaceOutOfBox(f"the rope at ({pick[0]:.4f}, {pick[1]:.4f}) m lies outside "
                                "the workspace box: it cannot be picked")
        place = Pose(float(inside[0]), float(inside[1]), t.pick.z + p.place_dz, t.pick.yaw)
        moved = float(np.linalg.norm(inside - pick))
        return pick_place.Target(pick=t.pick, place=place, gasket_s=t.gasket_s,
                                 channel_u=t.channel_u,
                                 note=f"into view by {moved * 1000:.0f} mm, {t.note}")

    def motions(self) -> Iterator[Motion]:
        self.target = self.compute_target()
        yield from self.lay_low(self.target, joint_ok=True)
