"""Re-planning after a re-perception: which placements slipped out, and the plan that redoes them.

Global recovery calls these: every finished pick-place whose channel point the gasket no
longer covers is placed (and pressed) again before the plan goes on.
"""

from __future__ import annotations

from collections.abc import Iterable

from bt_gasket.blackboard import InsertionPlan, PickPlace, Press, Step
from bt_gasket.geometry.paths import Polyline, covered
from bt_gasket.planning.channel_path import ChannelPath


def replan(
    plan: InsertionPlan, misplaced: Iterable[int], drop_current: bool = False,
    defer_current: bool = False,
) -> InsertionPlan:
    """The plan with the done placements at indices misplaced queued again before the rest.

    Global recovery calls this after re-perceiving: every earlier PickPlace whose point is
    no longer in the channel is placed (and pressed) again before the plan goes on. The failed
    current step is kept, dropped (drop_current), or, when it is a pick-place, deferred after
    the remaining pick-places of its side (defer_current): by then its neighbours have pulled
    the gasket closer. Finished steps stay in the plan (before the cursor), so a later re-plan
    still knows what was placed.
    """
    redo: list[Step] = []
    for i in sorted(set(misplaced)):
        step = plan.steps[i]
        if not isinstance(step, PickPlace) or i >= plan.cursor:
            raise ValueError(f"step {i} is not a finished pick-place of this plan")
        redo += [step.model_copy(), Press(channel_s=step.channel_s, segment=step.segment)]
    done = plan.steps[: plan.cursor]
    current = plan.current
    skip = current is not None and (drop_current or defer_current)
    rest = list(plan.steps[plan.cursor + (1 if skip else 0):])
    if defer_current and isinstance(current, PickPlace):
        later = [i for i, st in enumerate(rest)
                 if isinstance(st, PickPlace) and st.segment == current.segment]
        at = later[-1] + 1 if later else 0
        rest.insert(at, current.model_copy())
    # the sections' indices no longer hold once steps are inserted: one section from here
    return InsertionPlan(strategy=plan.strategy, steps=[*done, *redo, *rest],
                         cursor=plan.cursor, gasket_start=plan.gasket_start)


def misplaced_placements(plan: InsertionPlan, channel: ChannelPath, gasket: Polyline,
                         tolerance: float, span: float = 0.0) -> list[int]:
    """Indices of finished pick-places whose channel point the gasket no longer covers.

    A point placed twice counts once (its latest placement).
    """
    latest: dict[tuple[int | None, float], int] = {}
    for i, step in enumerate(plan.steps[: plan.cursor]):
        if isinstance(step, PickPlace):
            latest[(step.segment, round(step.channel_s, 6))] = i
    return sorted(i for (seg, s), i in latest.items()
                  if not covered(channel, gasket, channel.u(s, seg), tolerance, span))
