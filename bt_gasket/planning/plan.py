"""The planning entry point: the plan for a strategy on the channel (and gasket) perceived."""

from __future__ import annotations

from bt_gasket.blackboard import ChannelEstimate, GasketEstimate, InsertionPlan
from bt_gasket.planning.channel_path import ChannelPath, gasket_path
from bt_gasket.planning.closed import corner_anchor, plan_closed, plan_corners
from bt_gasket.planning.open import plan_open
from bt_gasket.planning.orders import CLOSED_DEPTH, OPEN_DEPTH, Strategy
from bt_gasket.planning.zipper import STEP, plan_zipper


def make_plan(
    strategy: Strategy,
    channel: ChannelEstimate,
    depth: float | None = None,
    corner_guard: bool = False,
    gasket: GasketEstimate | None = None,
    step: float | None = None,
) -> InsertionPlan:
    """The plan for this strategy on the channel perception sees (and, for the zipper, the
    gasket: it chooses which gasket point to lay first)."""
    if strategy == "zipper":
        if gasket is None:
            raise ValueError("the zipper plans from the perceived gasket: run perceive first")
        return plan_zipper(ChannelPath.of(channel), gasket_path(gasket),
                           step=STEP if step is None else step)
    if strategy == "corners":
        if not channel.closed:
            raise ValueError("the corners plan is for closed channels; this one is open")
        path = ChannelPath.of(channel)
        if gasket is None:
            return plan_corners(path.side_lengths(), step=STEP if step is None else step)
        g_path = gasket_path(gasket)
        anchor_g, start = corner_anchor(path, g_path)
        return plan_corners(path.side_lengths(), g_path.length, anchor_g,
                            step=STEP if step is None else step, gasket_start=start)
    if not channel.closed:
        return plan_open(strategy, OPEN_DEPTH if depth is None else depth)
    path = ChannelPath.of(channel)
    return plan_closed(strategy, path.side_lengths(), CLOSED_DEPTH if depth is None else depth,
                       corner_guard=corner_guard)
