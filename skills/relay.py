"""Relay: pick the gasket further along, where the jaws clear the wall, and lay it back down on
the table farther from the channel.

A way out of a wall-blocked pick (/last_failure code wall_blocked): the rope is picked at the
nearest point the open jaws can reach (up to max_pick_shift along it, farther than a pick-place
looks) and laid down on the table `away` metres farther from the channel, so it drags the
blocked stretch off the wall with it (where the workspace box's edge or the camera image's is
nearer than that, only as far as the box allows and the camera still sees it). Nothing is
placed in the channel: the step's own pick-place follows, on a fresh look.
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import ClassVar

from pydantic import Field

from bt_gasket import blackboard as bb
from bt_gasket.backends.base import Motion, Pose
from bt_gasket.geometry.channels import channel_def
from bt_gasket.planning.channel_path import ChannelPath, gasket_flipped, gasket_path
from bt_gasket.planning.grasp import PlaceOutOfBox, away_from_wall

from . import pick_place


class RelayParams(pick_place.PickPlaceParams):
    max_pick_shift: float = Field(0.16, ge=0, description="m: how far along the gasket the "
                                  "pick may move to clear the wall")
    yaw_offsets: list[float] = Field([0.0, 30.0, -30.0], min_length=1, description="deg: "
                                     "jaw yaws from across the rope tried at each pick point")
    away: float = Field(0.04, gt=0, le=0.1, description="m: lay the picked point down this "
                        "much farther from the channel")


class Relay(pick_place.PickPlace):
    """Pick the gasket at the nearest clear point beyond s and lay it down farther from the
    wall (a way out of a wall-blocked pick)."""

    Params = RelayParams
    params: RelayParams
    WRITES: ClassVar[dict[str, str]] = {}

    def compute_target(self) -> pick_place.Target:
        t = self.unchecked_target()  # the channel point is not placed at: only the pick counts
        channel_est, gasket_est = self.perceived(bb.CHANNEL), self.perceived(bb.GASKET)
        channel = ChannelPath.of(channel_est)
        gasket = gasket_path(gasket_est)
        plan = self.read(bb.PLAN)
        flipped = plan is not None and gasket_flipped(plan, channel, gasket)
        xy, away, _ = away_from_wall(gasket, channel, channel_def(channel_est.kind),
                                     t.gasket_s, flipped)
        box = self.workspace()
        down = box.pulled_in(xy, self.laid_in_view(xy, xy + self.params.away * away),
                             self.params.edge_margin)
        if down is None:
            raise PlaceOutOfBox(f"the rope at s={t.gasket_s:.3f} ({xy[0]:.4f}, {xy[1]:.4f}) "
                                "m lies outside the workspace box: nowhere to lay it down")
        place = Pose(float(down[0]), float(down[1]), t.pick.z + self.params.place_dz,
                     t.pick.yaw)
        return pick_place.Target(pick=t.pick, place=place, gasket_s=t.gasket_s,
                                 channel_u=t.channel_u, note=f"re-lay {t.note}")

    def motions(self) -> Iterator[Motion]:
        self.target = self.compute_target()
        yield from self.lay_low(self.target)
