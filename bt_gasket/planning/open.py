"""Plans for the open channels (straight, curved): gasket fraction s onto channel fraction s."""

from __future__ import annotations

from bt_gasket.blackboard import InsertionPlan, PickPlace, Press, SlideStep, Step
from bt_gasket.planning.orders import OPEN_DEPTH, Strategy, open_order


def plan_open(strategy: Strategy, depth: float = OPEN_DEPTH) -> InsertionPlan:
    """The plan for a straight or curved channel: the strategy's placements, then its
    reinforcing presses, then its slides (see `open_order`)."""
    order = open_order(strategy, depth)
    steps: list[Step] = [PickPlace(gasket_s=s, channel_s=s) for s in order.places]
    steps += [Press(channel_s=s) for s in order.presses]
    steps += [SlideStep(from_s=a, to_s=b) for a, b in order.slides]
    return InsertionPlan(strategy=strategy, steps=steps)
