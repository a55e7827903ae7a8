"""The gasket kept in the camera's view: a rope running out of the image is brought back in.

The overhead image ends short of the workspace box on the robot's side, and a gasket lying
partly in that strip cannot be seen end to end (Binary+ straight seeds 409, 418 and 419 of the
eighth stop's table failed there). Scenes are built for it through the backend: a rope whose
near end lies past the image's edge beside the robot's base.
"""

from __future__ import annotations

import numpy as np
import pytest

from bt_gasket.backends.mujoco import MujocoBackend
from bt_gasket.backends.mujoco.params import TwinParams
from bt_gasket.geometry.camera_view import in_view, pulled_into_view
from bt_gasket.perception import perceive_scene
from bt_gasket.perception.errors import GasketOutOfView

pytestmark = pytest.mark.twin

ROPE = TwinParams().rope
CHANNEL_POSE = (-0.1, 0.2, 0.0)  # well clear of the rope below


def rope_out_of_view() -> np.ndarray:
    """A straight rope from past the image's near edge (y -0.45 m, right of the base, where
    the arm reaches) up and to the left into view: a sixth of it out of the image."""
    start, direction = np.array([0.45, -0.45]), np.array([-0.75, 0.66])
    direction /= np.linalg.norm(direction)
    return start + np.linspace(0, ROPE.length, ROPE.vertices)[:, None] * direction


def look_all(backend: MujocoBackend) -> str:
    """Run the shipped look_all subtree once; its status."""
    from bt_gasket.executive import run_tree
    from bt_gasket.tree import load_tree_string

    root = load_tree_string("version: 1\ninclude: [common.yaml]\nroot:\n  look_all: {}\n",
                            file="<test>", base="trees")
    return run_tree(root, backend, time_limit=120).status


def test_a_gasket_out_of_view_is_brought_in_and_seen_end_to_end() -> None:
    with MujocoBackend("straight", 0, arm="ur5", channel_pose=CHANNEL_POSE,
                       gasket_xy=rope_out_of_view()) as twin:
        before = twin.capture("overhead")
        camera = before.camera
        z = camera.table_z + ROPE.radius
        hidden = ~in_view(camera, twin.truth().vertices[:, :2], 0.0, z)
        # the scene is the one meant: a stretch of it lies out of the image, near the base end
        assert 0.1 < hidden.mean() < 0.35 and hidden[0]
        error = perceive_scene(before).error
        assert isinstance(error, GasketOutOfView) and "at its bottom edge" in str(error)
        assert look_all(twin) == "SUCCESS"
        after, truth = twin.capture("overhead"), twin.truth()
    # the whole rope now lies in the image, and a look sees it end to end
    assert in_view(camera, truth.vertices[:, :2], 0.0, z).all()
    result = perceive_scene(after)
    assert result.errors == ()
    ends = truth.vertices[[0, -1], :2]
    seen = result.gasket.estimate.endpoints
    gap = min(np.linalg.norm(seen - ends, axis=1).max(),
              np.linalg.norm(seen[::-1] - ends, axis=1).max())
    assert gap < 0.01


def test_a_lay_down_past_the_image_edge_is_pulled_back_into_view() -> None:
    with MujocoBackend("straight", 0, arm="none", channel_pose=CHANNEL_POSE) as twin:
        camera = twin.capture("overhead").camera
    start, target = np.array([0.2, -0.3]), np.array([0.2, -0.44])
    assert in_view(camera, start[None], 40.0).all() and not in_view(camera, target[None]).any()
    down = pulled_into_view(camera, start, target, 40.0)
    assert in_view(camera, down[None], 39.0).all()  # inside, by the margin
    further = down + np.array([0.0, -0.005])
    assert not in_view(camera, further[None], 40.0).any()  # and no further in
    assert abs(down[0] - 0.2) < 1e-9 and down[1] < start[1]  # along the way it was going
