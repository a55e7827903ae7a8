"""The twin's groove is exactly the channel definition's, at every millimetre of every channel.

Rays are cast across the groove from its centreline (corners included) in the compiled scene,
so the test sees what the rope collides with, not what walls.py meant to build.
"""

from __future__ import annotations

import dataclasses
import math
from typing import TYPE_CHECKING

import numpy as np
import pytest

from bt_gasket.backends.mujoco.cameras import default_cameras
from bt_gasket.backends.mujoco.params import TwinParams
from bt_gasket.backends.mujoco.scene import build_mjcf
from bt_gasket.backends.mujoco.walls import groove_centreline
from bt_gasket.geometry.channels import ChannelDef, Pose2D, channel_def

if TYPE_CHECKING:
    import mujoco

pytestmark = pytest.mark.twin

POSE = Pose2D(0.03, 0.02, 0.3)  # yawed, so no wall is axis-aligned by luck
TOLERANCE = 1e-4  # +-0.1 mm
# A fan of rays either side of the normal: the distance to a wall is the shortest hit, which
# is the perpendicular one on a face and still finds a sharp island corner, a point.
FAN = np.radians(np.arange(-15.0, 15.01, 0.25))


def _scene(channel: ChannelDef) -> tuple[mujoco.MjModel, mujoco.MjData]:
    import mujoco  # after bt_gasket, which sets MUJOCO_GL=egl

    xml = build_mjcf(channel, POSE, TwinParams(), default_cameras(64, 48))
    model = mujoco.MjModel.from_xml_string(xml)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    return model, data


def _walk(channel: ChannelDef, step: float = 1e-3) -> tuple[np.ndarray, np.ndarray]:
    """Points every `step` along the groove's centreline and the left normal at each."""
    line = groove_centreline(channel, POSE)
    if channel.closed:
        line = np.vstack([line, line[:1]])
    seg = np.linalg.norm(np.diff(line, axis=0), axis=1)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    start = 0.0 if channel.closed else step / 2  # the open ends have no walls across them
    s = np.arange(start, cum[-1] - step / 2, step)
    k = np.minimum(np.searchsorted(cum, s, side="right") - 1, len(seg) - 1)
    t = (line[k + 1] - line[k]) / seg[k, None]
    points = line[k] + t * (s - cum[k])[:, None]
    return points, np.column_stack([-t[:, 1], t[:, 0]])


def _wall_distance(model: mujoco.MjModel, data: mujoco.MjData, point: np.ndarray,
                   normal: np.ndarray, z: float) -> float:
    import mujoco  # after bt_gasket, which sets MUJOCO_GL=egl

    c, s = np.cos(FAN), np.sin(FAN)
    dirs = np.column_stack([c * normal[0] - s * normal[1], s * normal[0] + c * normal[1],
                            np.zeros_like(FAN)])
    dist = np.zeros(len(FAN))
    geom = np.zeros(len(FAN), dtype=np.int32)
    mujoco.mj_multiRay(model, data, np.array([point[0], point[1], z]), dirs.ravel(), None, 1,
                       -1, geom, dist, None, len(FAN), 1.0)
    dist[dist < 0] = np.inf
    return float(dist.min())


def _measure(channel: ChannelDef) -> dict[str, np.ndarray]:
    import mujoco  # after bt_gasket, which sets MUJOCO_GL=egl

    model, data = _scene(channel)
    points, normals = _walk(channel)
    half = {1: [], -1: []}
    floor, rims = [], []
    top = channel.height + 0.01
    down = np.array([0.0, 0.0, -1.0])
    geom = np.zeros(1, dtype=np.int32)
    for p, n in zip(points, normals, strict=True):
        for side in (1, -1):
            for z in (channel.floor_z + 0.001, channel.height - 0.001):  # the whole depth
                half[side].append(_wall_distance(model, data, p, side * n, z))
            rim = p + side * n * (channel.inner_width / 2 + 0.002)
            if np.linalg.norm(points - rim, axis=1).min() < channel.inner_width / 2 + 0.0015:
                continue  # past a sharp island corner: over the next stretch of groove
            rims.append(top - mujoco.mj_ray(model, data, np.array([*rim, top]), down, None, 1,
                                            -1, geom))
        floor.append(top - mujoco.mj_ray(model, data, np.array([*p, top]), down, None, 1, -1,
                                         geom))
    return {"left": np.array(half[1]), "right": np.array(half[-1]), "floor": np.array(floor),
            "rim": np.array(rims), "n": np.array(len(points))}


CASES = {
    "straight": channel_def("straight"),
    "curved": channel_def("curved"),
    "trapezoid": channel_def("trapezoid"),
    "trapezoid, 3 mm fillets": dataclasses.replace(channel_def("trapezoid"), corner_radius=0.003),
}


@pytest.mark.parametrize("name", list(CASES))
def test_groove_keeps_its_width_and_depth_everywhere(name: str) -> None:
    channel = CASES[name]
    got = _measure(channel)
    half = channel.inner_width / 2
    length = float(got["n"]) * 1e-3
    assert length > 0.6  # the walk covered the whole centreline (26.5 in = 0.673 m)
    for side in ("left", "right"):
        err = got[side] - half
        worst = int(np.argmax(np.abs(err)))
        assert np.all(np.abs(err) <= TOLERANCE), (
            f"{name}: {side} half-width {got[side][worst] * 1000:.2f} mm at "
            f"{worst // 2} mm along, expected {half * 1000:.2f}")
    assert np.all(np.abs(channel.height - got["floor"] - channel.depth) <= TOLERANCE)
    assert np.all(np.abs(got["rim"] - channel.height) <= TOLERANCE)


def test_corner_fillets_from_the_definition_apply() -> None:
    sharp = channel_def("trapezoid")
    filleted = dataclasses.replace(sharp, corner_radius=0.005)
    half = sharp.inner_width / 2
    line = groove_centreline(filleted)
    corner = sharp.vertices[1]
    # The centreline rounds the corner at radius 5 + 6.35 mm: its nearest approach to the
    # definition's corner is r / cos(theta / 2) - r for the 106 degree turn there.
    t1 = sharp.vertices[1] - sharp.vertices[0]
    t2 = sharp.vertices[2] - sharp.vertices[1]
    turn = math.acos(float(t1 @ t2 / np.linalg.norm(t1) / np.linalg.norm(t2)))
    for radius, channel in ((half, sharp), (0.005 + half, filleted)):
        nearest = float(np.linalg.norm(groove_centreline(channel) - corner, axis=1).min())
        assert nearest == pytest.approx(radius / math.cos(turn / 2) - radius, abs=2e-4)
    # the walls follow it: the width test above passes on a filleted trapezoid too
    assert len(line) > len(sharp.vertices) + 8
