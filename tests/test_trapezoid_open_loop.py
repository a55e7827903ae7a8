"""The paper's open-loop Binary+ on the trapezoid, through the tree loader on the default twin:
its first five steps (the long side's middle, quartiles and corners, each picked, placed and
pressed) leave the rope lying along the long side.

The corner points of a side are laid along that side (each side a straight channel, as the
paper treats it); laid along the corner's bisector, the jaws turned about 55 degrees at the
long side's first corner and dragged its laid stretch off the channel (alignment 0.00 after
the fourth step at seed 0). About 45 s of twin time.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from bt_gasket.backends import create_backend
from bt_gasket.cli import build_parser
from bt_gasket.evaluation.truth import aligned_mask
from bt_gasket.executive import run_tree
from bt_gasket.perception.channel import channel_estimate
from bt_gasket.planning import make_plan
from bt_gasket.tree import load_tree_string

pytestmark = pytest.mark.twin
TREES = Path(__file__).resolve().parent.parent / "trees"
LONG_SIDE_STEPS = 5  # P0:1/2, P0:1/4, P0:3/4, P0:0, P0:1 (the authors' hybrid order)

TREE = f"""version: 1
include: [open_loop.yaml]
root:
  sequence:
    name: the long side, open loop
    children:
      - look_all: {{}}
      - plan: {{strategy: binary_plus}}
      - repeat:
          name: its steps
          num_success: {LONG_SIDE_STEPS}
          child:
            sequence:
              name: next step
              children:
                - failure_is_success: {{child: {{do_step_open_loop: {{}}}}}}
                - next_step: {{}}
"""


def test_binary_plus_open_loop_lays_the_long_side_along_the_channel() -> None:
    args = build_parser().parse_args(["run", "binary_plus_open_loop", "--channel",
                                      "trapezoid", "--seed", "0"])
    twin = create_backend(args)
    try:
        result = run_tree(load_tree_string(TREE, file="<test>", base=TREES), twin,
                          time_limit=120.0)
        truth = twin.truth()
    finally:
        twin.close()
    assert result.status == "SUCCESS", result
    ch = truth.channel
    plan = make_plan("binary_plus", channel_estimate(ch, truth.pose, 1.0))
    first = plan.steps[:LONG_SIDE_STEPS]
    assert [(st.op, st.segment) for st in first] == [("pick_place", 0)] * LONG_SIDE_STEPS
    assert sorted(st.channel_s for st in first) == [0.0, 0.25, 0.5, 0.75, 1.0]
    # the long side (corner 0 to corner 1) without 10 % at each end, every 5 mm or so
    c0, c1 = ch.corner_fractions()[:2]
    long_side = ch.point_at(np.linspace(c0 + 0.1 * (c1 - c0), c1 - 0.1 * (c1 - c0), 41),
                            truth.pose)
    rope = truth.vertices
    over = rope[aligned_mask(rope, ch, truth.pose)][:, :2]
    assert len(over) > 0, "no rope over the groove at all"
    gap = np.linalg.norm(long_side[:, None, :] - over[None, :, :], axis=2).min(axis=1)
    covered = float(np.mean(gap <= ch.inner_width / 2))
    assert covered >= 0.75, f"rope over the groove along {covered:.0%} of the long side"
