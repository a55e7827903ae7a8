"""Insertion planning: pure functions from the perceived channel (and gasket) to a plan.

A plan is an `InsertionPlan` of `PickPlace`, `Press` and `Slide` steps whose positions are
arc-length fractions s in [0, 1] (per side on the trapezoid). Modules, lowest first:

- orders: the strategies' fraction orders (the paper's, one source);
- channel_path: where fractions lie on the perceived channel and gasket;
- open, closed, zipper: the plans for open channels, the trapezoid, and our anchored zipper;
- plan: `make_plan`, the entry point the plan skill calls;
- replan: re-queueing placements that slipped out; grasp: the pick-place's grasp geometry.
"""

from bt_gasket.geometry.frames import wrap_angle
from bt_gasket.geometry.paths import Polyline, covered
from bt_gasket.planning.channel_path import (
    ChannelPath,
    gasket_flipped,
    gasket_fraction_at,
    gasket_path,
)
from bt_gasket.planning.closed import (
    CORNER_PRESS,
    CORNER_ZONE,
    FLANK,
    is_corner_step,
    plan_closed,
    plan_corners,
)
from bt_gasket.planning.open import plan_open
from bt_gasket.planning.orders import (
    CLOSED_DEPTH,
    OPEN_DEPTH,
    STRATEGIES,
    Strategy,
    binary_fractions,
    binary_plus_fractions,
    open_order,
    unidirectional_fractions,
)
from bt_gasket.planning.plan import make_plan
from bt_gasket.planning.replan import misplaced_placements, replan

__all__ = [
    "CLOSED_DEPTH",
    "CORNER_PRESS",
    "CORNER_ZONE",
    "FLANK",
    "OPEN_DEPTH",
    "STRATEGIES",
    "ChannelPath",
    "Polyline",
    "Strategy",
    "binary_fractions",
    "binary_plus_fractions",
    "covered",
    "gasket_flipped",
    "gasket_fraction_at",
    "gasket_path",
    "is_corner_step",
    "make_plan",
    "misplaced_placements",
    "open_order",
    "plan_closed",
    "plan_corners",
    "plan_open",
    "replan",
    "unidirectional_fractions",
    "wrap_angle",
]
