"""Read a trial's truth trace: where insertion peaked, and which skill lost the most of it.

The paper's failure stories are of this form ("the slide caught the raised portion and dragged
the gasket out", "rounding a corner unseated the long side"), so a batch's records can be
checked against them without replaying a single trial.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

__all__ = ["Drop", "Story", "story"]


@dataclass(frozen=True)
class Drop:
    """Insertion lost by one skill (from the entry before it to its own)."""

    skill: str
    t: float
    before: float
    after: float

    @property
    def lost(self) -> float:
        return self.before - self.after


@dataclass(frozen=True)
class Story:
    """One trial's course: its peak, its end and its worst step."""

    key: str
    peak: float
    peak_t: float
    peak_skill: str
    last: float
    worst: Drop | None  # the largest loss, None when insertion never fell

    def line(self) -> str:
        text = (f"{self.key}: peak {self.peak:.2f} after {self.peak_skill} at "
                f"{self.peak_t:.0f} s, last {self.last:.2f}")
        if self.worst is not None and self.worst.lost > 0:
            w = self.worst
            text += (f"; worst step {w.skill} at {w.t:.0f} s ({w.before:.2f} -> "
                     f"{w.after:.2f})")
        return text


def story(key: str, steps: Sequence[dict[str, Any]]) -> Story:
    """The Story of a trial's `truth_steps` (at least the start entry)."""
    if not steps:
        raise ValueError(f"{key}: the record has no truth steps")
    peak = max(steps, key=lambda e: e["insertion"])
    drops = [Drop(b["skill"], b["t"], a["insertion"], b["insertion"])
             for a, b in itertools.pairwise(steps)]
    worst = max(drops, key=lambda d: d.lost, default=None)
    if worst is not None and worst.lost <= 0:
        worst = None
    return Story(key, peak["insertion"], peak["t"], peak["skill"], steps[-1]["insertion"],
                 worst)
