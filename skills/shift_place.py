"""ShiftPlace: pick-place that keeps the gasket low, so inserted neighbours stay in.

The paper's "shift and place": instead of lifting 3 cm and travelling through the air, the
tool rises only enough to clear the rim and slides across to the target. Near a corner of the
trapezoid a high lift pulls the already seated side out of its groove (the paper's failure).
"""

from __future__ import annotations

from pydantic import Field

from . import pick_place


class ShiftPlaceParams(pick_place.PickPlaceParams):
    clearance: float = Field(0.006, gt=0, description="m: travel this far above the higher "
                             "of the pick and the place height")


class ShiftPlace(pick_place.PickPlace):
    """Pick the gasket at s and shift it low across to the channel point s, then release."""

    Params = ShiftPlaceParams
    params: ShiftPlaceParams

    def carry_height(self, t: pick_place.Target) -> tuple[float, float]:
        low = max(t.pick.z, t.place.z) + self.params.clearance
        return low, low

