"""The final check sees a gasket lying on the rim (issue 16): twin scenes built for it.

A gasket seated along most of a straight channel with one stretch left lying on the mouth
looks fully inserted from above; check_assembled, loaded through the tree loader and ticked on
the twin, must fail naming that stretch (and plan_reseat must plan a press and a slide over
it), while a fully seated gasket passes. Judged against the twin's ground truth.
"""

from __future__ import annotations

import numpy as np
import py_trees
import pytest
from py_trees.common import Status

from bt_gasket import blackboard as bb
from bt_gasket.backends.mujoco import MujocoBackend
from bt_gasket.backends.mujoco.params import TwinParams
from bt_gasket.backends.mujoco.rope import lay_along_groove
from bt_gasket.evaluation.truth import judge
from bt_gasket.evaluation.vision import score_frames
from bt_gasket.geometry import Pose2D, channel_def
from bt_gasket.geometry.workspace import HOME
from bt_gasket.tree import load_tree_string

pytestmark = pytest.mark.twin

KIND = "straight"
FAR = Pose2D(-0.08, -0.27, 0.02)  # where straight seed 306 drew it: far from the front camera
NEAR = Pose2D(-0.02, 0.14, 0.02)  # where seed 300 drew it: a seated rope's top reads higher
PROUD = (0.55, 0.80)  # the stretch (channel fractions) left lying on the mouth


@pytest.fixture(autouse=True)
def clean_blackboard():
    py_trees.blackboard.Blackboard.storage.clear()
    yield
    py_trees.blackboard.Blackboard.storage.clear()


def tick(body: str, backend: MujocoBackend) -> py_trees.behaviour.Behaviour:
    """Load a tree and tick it on the backend to its end, keeping the blackboard (run_tree
    would clear the /channel perceived before the gasket went in)."""
    root = load_tree_string(f"version: 1\nroot:\n{body}", file="<test>")
    for node in root.iterate():
        node.setup(backend=backend)
    for _ in range(50):
        root.tick_once()
        if root.status != Status.RUNNING:
            return root
    raise AssertionError("still RUNNING")


def perceive_channel_first(pose: Pose2D) -> None:
    """The channel as the trees see it: perceived at the start, the gasket still dropped."""
    with MujocoBackend(KIND, 0, channel_pose=pose) as before:
        root = tick("  perceive: {what: channel}\n", before)
    assert root.status == Status.SUCCESS


def twin_with(pose: Pose2D, proud: tuple[float, float] | None) -> MujocoBackend:
    """The rope laid along the groove and seated, except `proud` (from_s, to_s), left
    resting on the mouth with a short ramp down to the seated rope at each end."""
    ch, rope = channel_def(KIND), TwinParams().rope
    xy = lay_along_groove(ch, pose, rope.vertices, rope.length)
    seated, mouth = ch.floor_z + rope.radius, ch.height + rope.radius
    s = np.linspace(0.0, 1.0, rope.vertices)
    z = np.full(rope.vertices, seated)
    if proud is not None:
        ramp = 0.03
        up = np.clip(np.minimum(s - proud[0], proud[1] - s) / ramp + 1.0, 0.0, 1.0)
        z = seated + (mouth - seated) * up
    twin = MujocoBackend(KIND, 0, channel_pose=pose, gasket_xy=xy, gasket_z=seated,
                         settle=False)
    twin.physics.place(np.column_stack([xy, z]), HOME, TwinParams().gripper.open_width / 2)
    twin.physics.settle()
    return twin


CHECK = ("  sequence:\n    children:\n      - perceive: {what: gasket}\n"
         "      - check_assembled: {}\n")


@pytest.mark.parametrize("pose", [FAR, NEAR], ids=["far", "near"])
def test_a_stretch_lying_on_the_rim_fails_the_check_naming_it(pose: Pose2D) -> None:
    perceive_channel_first(pose)
    with twin_with(pose, PROUD) as twin:
        truth = judge(twin)
        root = tick(CHECK, twin)
        failure = py_trees.blackboard.Blackboard.storage.get(bb.LAST_FAILURE)
        score = score_frames(twin.capture("overhead"), twin.capture("front"), KIND,
                             py_trees.blackboard.Blackboard.get(bb.CHANNEL))
        plan_root = tick("  plan_reseat: {}\n", twin)
        plan = py_trees.blackboard.Blackboard.get(bb.PLAN)
    # the scene is what it claims: all along the channel, a quarter of it not inserted
    assert truth["alignment"] > 0.95 and 0.6 < truth["insertion"] < 0.85, truth
    assert root.status == Status.FAILURE and failure.code == "not_assembled", failure
    assert "proud of the rim" in failure.reason, failure.reason
    a, b = (float(x) for x in failure.reason.split("at s=")[1].split(" ")[0].split("-"))
    assert abs(a - PROUD[0]) < 0.06 and abs(b - PROUD[1]) < 0.06, failure.reason
    # the camera-only estimate tracks the truth, and the re-press covers the stretch
    assert score.insertion == pytest.approx(truth["insertion"], abs=0.1)
    assert plan_root.status == Status.SUCCESS and plan.strategy == "reseat"
    press, slide = plan.steps
    assert press.op == "press" and PROUD[0] < press.channel_s < PROUD[1]
    assert slide.op == "slide" and slide.from_s < PROUD[0] and slide.to_s > PROUD[1]


@pytest.mark.parametrize("pose", [FAR, NEAR], ids=["far", "near"])
def test_a_fully_seated_gasket_passes_the_check_from_the_front_too(pose: Pose2D) -> None:
    perceive_channel_first(pose)
    with twin_with(pose, None) as twin:
        truth = judge(twin)
        root = tick(CHECK, twin)
        plan_root = tick("  plan_reseat: {}\n", twin)
    assert truth["insertion"] > 0.95, truth
    assert root.status == Status.SUCCESS, root.feedback_message
    assert "from above only" not in root.feedback_message
    assert plan_root.status == Status.FAILURE  # nothing to re-press
    assert py_trees.blackboard.Blackboard.storage.get(bb.PLAN) is None
