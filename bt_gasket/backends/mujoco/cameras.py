"""The cell's cameras: where they hang, their pinhole models, and headless rendering.

Overhead: 97.1 cm above the workspace centre, looking straight down, image up = world +y
(the paper's). Front: level with the table on the far side, looking back at the robot, for
evaluation images. CameraModel follows base.py: OpenCV axes (x right, y down, z forward).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from bt_gasket.backends.base import CameraModel, Frame
from bt_gasket.geometry.visibility import box_corners, in_image

OVERHEAD_HEIGHT = 0.971


@dataclass(frozen=True)
class CameraSpec:
    name: str
    pos: tuple[float, float, float]
    forward: tuple[float, float, float]  # viewing direction, world
    up: tuple[float, float, float]  # roughly image-up, world
    fovy_deg: float
    width: int = 640
    height: int = 480

    def xyaxes(self) -> tuple[np.ndarray, np.ndarray]:
        """MuJoCo camera x (image right) and y (image up) axes in world coordinates."""
        f = np.asarray(self.forward, float)
        f /= np.linalg.norm(f)
        up = np.asarray(self.up, float)
        x = np.cross(f, up)
        x /= np.linalg.norm(x)
        y = np.cross(x, f)
        return x, y


def default_cameras(width: int = 640, height: int = 480) -> tuple[CameraSpec, ...]:
    """Overhead (sees the 1.0 x 0.7 m reachable rectangle at 4:3), front, record."""
    return (
        CameraSpec("overhead", (0.0, 0.0, OVERHEAD_HEIGHT), (0, 0, -1), (0, 1, 0), 43.0,
                   width, height),
        CameraSpec("front", (0.0, 0.95, 0.07), (0, -1, -0.09), (0, 0, 1), 36.0, width, height),
        # An oblique view for videos (--record): the whole cell and the gripper from the side.
        CameraSpec("record", (0.45, 0.75, 0.85), (-0.45, -0.75, -0.85), (0, 0, 1), 45.0, 640, 480),
    )


def camera_model(model: mujoco.MjModel, data: mujoco.MjData, name: str, width: int,
                 height: int) -> CameraModel:
    """The pinhole model of a MuJoCo camera, in the OpenCV convention of base.py."""
    cam_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, name)
    fovy = math.radians(float(model.cam_fovy[cam_id]))
    f = (height / 2) / math.tan(fovy / 2)
    # MuJoCo maps the viewport edges to +-tan(fovy/2); pixel centres sit at i + 0.5, which is
    # i in OpenCV's convention, hence the half-pixel shift of the principal point.
    K = np.array([[f, 0.0, width / 2 - 0.5], [0.0, f, height / 2 - 0.5], [0.0, 0.0, 1.0]])
    rot_mj = data.cam_xmat[cam_id].reshape(3, 3)
    cam_to_world = np.eye(4)
    cam_to_world[:3, :3] = rot_mj @ np.diag([1.0, -1.0, -1.0])
    cam_to_world[:3, 3] = data.cam_xpos[cam_id]
    return CameraModel(K=K, width=width, height=height, cam_to_world=cam_to_world)


TOOL_BODY = "hand"  # the gripper: the hand and every body under it (the pads)


def in_view(model: mujoco.MjModel, data: mujoco.MjData, camera: CameraModel) -> tuple[str, ...]:
    """("gripper",) when a geom of the tool (its posed bounding box) projects into this
    camera's image, else (). The arm (--arm) is not listed: from home its base shows at the
    overhead image's edge, and a grey class for it there would only split the scene's."""
    tool = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, TOOL_BODY)
    for g in np.flatnonzero(np.isin(model.geom_bodyid, _subtree(model, tool))):
        rotation = data.geom_xmat[g].reshape(3, 3)
        centre = data.geom_xpos[g] + rotation @ model.geom_aabb[g, :3]
        if in_image(camera, box_corners(centre, rotation, model.geom_aabb[g, 3:])):
            return ("gripper",)
    return ()


def _subtree(model: mujoco.MjModel, root: int) -> list[int]:
    """The body and every body under it (MuJoCo lists parents before children)."""
    if root < 0:
        return []
    out = [root]
    for b in range(root + 1, model.nbody):
        if model.body_parentid[b] in out:
            out.append(b)
    return out


class Cameras:
    """Renders named cameras headless (EGL by default), reusing one renderer per size."""

    def __init__(self, model: mujoco.MjModel, specs: tuple[CameraSpec, ...]) -> None:
        self._model = model
        self._specs = {s.name: s for s in specs}
        self._renderers: dict[tuple[int, int], mujoco.Renderer] = {}

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(self._specs)

    def spec(self, name: str) -> CameraSpec:
        if name not in self._specs:
            raise ValueError(f"unknown camera {name!r}; expected one of {sorted(self._specs)}")
        return self._specs[name]

    def capture(self, data: mujoco.MjData, name: str) -> Frame:
        spec = self.spec(name)
        renderer = self._renderer(spec.width, spec.height)
        renderer.update_scene(data, camera=name)
        image = renderer.render().copy()
        model = camera_model(self._model, data, name, spec.width, spec.height)
        return Frame(image=image, camera=model, stamp=float(data.time), name=name,
                     in_view=in_view(self._model, data, model))

    def _renderer(self, width: int, height: int) -> mujoco.Renderer:
        key = (width, height)
        if key not in self._renderers:
            self._renderers[key] = mujoco.Renderer(self._model, height=height, width=width)
        return self._renderers[key]

    def close(self) -> None:
        for renderer in self._renderers.values():
            renderer.close()
        self._renderers.clear()
