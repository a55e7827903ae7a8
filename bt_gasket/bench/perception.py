"""`bt-gasket bench perception`: accuracy and speed on twin renders against ground truth.

For each channel, -n random twin scenes (default 100; --quick 10), seeded from --seed, in the
paper's pose range (anywhere reachable, yaw within +-45 degrees; the twin draws them). Each is
perceived clean and under the issue's degradations: image noise (sigma 8), brightness +-25%,
a distractor object composited on the table, and the gripper in view (moved over the gasket
in the twin, then rendered); and, harder than the issue asks, a black box pressed against
the channel body, dark on dark. Then the conditions of a real camera: JPEG at quality 40;
photo-like (blur, noise, a warm white balance, vignetting, 80 % size with the camera model
scaled, JPEG 40); a low side light, a grey channel and a coloured one (blue, red or orange,
also through JPEG 40; all rendered by the twin); and the
overhead camera raised or lowered 10 cm, shifted 5 cm or tilted 1-3 degrees (rendered from
the moved camera, with four landmark discs on the table), perceived once with the stale
model (it must be refused) and once with the moved camera's own (it must not). With no
thresholds given, perception measures its colours on each frame. The default HSV path is
compared with the paper's Canny edge path, and the default model centreline with the
paper's template skeleton, on the clean set. A wrong answer is a returned channel of the
wrong kind or more than 3 mm or 1 degree off, or a returned gasket more than 3 mm off (mean)
or with an end more than 15 mm off.
`--channel NAME|FILE` (repeatable) benches those channels instead of the built-in three.
`shapes` reports the same figures, per condition and shape, on channels generated from random
definitions (open paths of mixed arcs, closed polygons of 3-6 filleted sides), registered
beside the built-ins so classification chooses among all of them; -n // 5 scenes each (at
least 1: -n 20 gives 24 shape scenes), not cached.

Renders are cached under results/perception_cache/ (keyed by the twin's source), so a rerun
costs perception only. Timing is wall and CPU time of one `perceive_scene` (channel and
gasket) on a 640x480 frame; on a shared machine CPU time is the steadier figure.
"""

from __future__ import annotations

import argparse
import hashlib
import math
import time
from collections import Counter
from collections.abc import Callable
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from bt_gasket.backends.base import CameraModel, Frame
from bt_gasket.geometry import CHANNEL_KINDS, GasketSpec, Pose2D, channel_def
from bt_gasket.perception import perceive_scene
from bt_gasket.perception.templates import fill_prism, template_of

CACHE = Path("results") / "perception_cache"
GOALS = {"classification": 1.0, "position_mm": 3.0, "yaw_deg": 1.0, "gasket_mean_mm": 3.0,
         "ms_per_frame": 30.0}
WRONG_GASKET_MM = 3.0  # a returned gasket whose mean error exceeds this is a wrong answer
WRONG_END_MM = 15.0
WRONG_CHANNEL_MM = 3.0  # a returned channel this far off (or turned this far) is wrong
WRONG_CHANNEL_DEG = 1.0
DISTRACTOR_COLOURS = ((18, 18, 20), (190, 35, 30), (35, 70, 190), (225, 200, 40))


def run(args: argparse.Namespace) -> dict[str, Any]:
    n = args.n or (10 if args.quick else 100)
    scenes, skipped = _scenes(n, int(args.seed), _channels(args))
    rng = np.random.default_rng(int(args.seed) + 7)
    conditions: dict[str, Callable[[Scene], Frame]] = {
        "clean": lambda s: s.frame,
        "noise_sigma8": lambda s: _with_image(s.frame, _noise(s.frame.image, 8.0, rng)),
        "brightness_+25%": lambda s: _with_image(s.frame, _scale(s.frame.image, 1.25)),
        "brightness_-25%": lambda s: _with_image(s.frame, _scale(s.frame.image, 0.75)),
        "distractor": lambda s: _distractor(s, rng),
        "dark_object_touching": lambda s: _touching(s, rng),
        "gripper_in_view": lambda s: s.gripper_frame,
        "jpeg40": lambda s: _with_image(s.frame, jpeg(s.frame.image, 40)),
        "photo_like": lambda s: photo_like(s.frame, rng),
        "side_light": lambda s: s.variant("side"),
        "grey_channel": lambda s: s.variant("grey"),
        "coloured_channel": lambda s: s.variant("coloured"),
        "coloured_channel_jpeg40": lambda s: _with_image(s.frame, jpeg(s.images["coloured"], 40)),
        "camera_raised_stale_model": lambda s: s.moved("raised", False),
        "camera_shifted_stale_model": lambda s: s.moved("shifted", False),
        "camera_tilted_stale_model": lambda s: s.moved("tilted", False),
        "camera_raised_matching_model": lambda s: s.moved("raised", True),
        "camera_shifted_matching_model": lambda s: s.moved("shifted", True),
        "camera_tilted_matching_model": lambda s: s.moved("tilted", True),
    }
    figures: dict[str, Any] = {
        "scenes_per_channel": n,
        "twin_seeds_skipped_diverged": skipped,
        "image": "640x480",
        "goals": GOALS,
    }
    hsv: dict[str, Any] = {}
    timings: list[tuple[float, float]] = []
    for name, make in conditions.items():
        hsv[name] = _evaluate(scenes, make, timings if name == "clean" else None)
    figures["hsv"] = hsv
    figures["edges"] = {"clean": _evaluate(scenes, conditions["clean"], None, method="edges")}
    figures["skeleton_centreline"] = {
        "clean": _evaluate(scenes, conditions["clean"], None, centreline="skeleton")}
    figures["shapes"] = _shapes(max(1, n // 5), int(args.seed), conditions)
    wall = np.array([t[0] for t in timings])
    cpu = np.array([t[1] for t in timings])
    figures["ms_per_frame"] = {
        "wall_mean": _r(wall.mean()), "wall_p95": _r(np.percentile(wall, 95)),
        "cpu_mean": _r(cpu.mean()), "cpu_p95": _r(np.percentile(cpu, 95)),
    }
    return figures


# --- scenes ---------------------------------------------------------------------------------


class Scene:
    """A twin render with its truth, and a second render with the gripper over the gasket."""

    def __init__(self, kind: str, seed: int, data: dict[str, np.ndarray]) -> None:
        self.kind = kind
        self.seed = seed
        camera = CameraModel(K=data["K"], width=int(data["image"].shape[1]),
                             height=int(data["image"].shape[0]),
                             cam_to_world=data["cam_to_world"])
        self.frame = Frame(image=data["image"], camera=camera)
        # the twin moved its tool over the rope: the capturer knows it is in view
        self.gripper_frame = Frame(image=data["gripper_image"], camera=camera,
                                   in_view=("gripper",))
        self.vertices = data["vertices"][:, :2]
        self.gripper_vertices = data["gripper_vertices"][:, :2]
        self.pose = Pose2D(*(float(v) for v in data["pose"]))
        self.images = {k[:-6]: v for k, v in data.items() if k.endswith("_image")}
        self.moved_poses = {k[:-13]: v for k, v in data.items()
                            if k.endswith("_cam_to_world") and k != "cam_to_world"}

    def variant(self, name: str) -> Frame:
        """A twin variant of this scene (side, grey) with the scene's camera model."""
        return Frame(image=self.images[name], camera=self.frame.camera)

    def moved(self, name: str, matching: bool) -> Frame:
        """A moved camera's image (raised, shifted, tilted), the table's landmarks in it, with
        the stale model (as calibrated before the move) or the moved camera's own."""
        stale = self.frame.camera
        true = CameraModel(K=stale.K, width=stale.width, height=stale.height,
                           cam_to_world=self.moved_poses[name], landmarks=LANDMARKS)
        camera = true if matching else CameraModel(
            K=stale.K, width=stale.width, height=stale.height, cam_to_world=stale.cam_to_world,
            landmarks=LANDMARKS)
        return Frame(image=draw_landmarks(self.images[name], true), camera=camera)


# four 20 mm discs near the corners of the view, where no channel or rope is placed here
LANDMARKS = np.array([[-0.40, 0.27, 0.02], [0.40, 0.27, 0.02], [0.40, -0.27, 0.02],
                      [-0.40, -0.27, 0.02]])
LANDMARK_RGB = (40, 70, 200)


def draw_landmarks(image: np.ndarray, camera: CameraModel) -> np.ndarray:
    """The camera's landmarks drawn flat on the table where the image shows table."""
    out = image.copy()
    marks = np.zeros(image.shape[:2], np.uint8)
    for x, y, d in np.asarray(camera.landmarks, float):
        t = np.linspace(0, 2 * math.pi, 48, endpoint=False)
        ring = np.column_stack([x + d / 2 * np.cos(t), y + d / 2 * np.sin(t)])
        fill_prism(marks, [ring], camera, camera.table_z, 1, bottom=camera.table_z)
    g = image.astype(int)
    table = (g[..., 1] > g[..., 0] + 20) & (g[..., 1] > g[..., 2] + 20)
    out[(marks > 0) & table] = LANDMARK_RGB
    return out


def _twin_signature() -> str:
    """A hash of the twin's source: renders are reused only while the twin is unchanged."""
    root = Path(__file__).resolve().parent.parent
    digest = hashlib.sha1()
    for path in sorted((root / "backends" / "mujoco").glob("*.py")):
        digest.update(path.read_bytes())
    digest.update((root / "geometry" / "channels.py").read_bytes())
    return digest.hexdigest()[:12]


def _channels(args: argparse.Namespace) -> list[str]:
    from bt_gasket.errors import ConfigError
    from bt_gasket.geometry.channel_registry import get

    try:
        return [get(c).kind for c in getattr(args, "channel", None) or []] or list(CHANNEL_KINDS)
    except ValueError as exc:
        raise ConfigError(f"--channel: {exc}") from None


SHAPES = (("gen_open_a", False, 0), ("gen_open_b", False, 0), ("gen_tri", True, 3),
          ("gen_quad", True, 4), ("gen_penta", True, 5), ("gen_hexa", True, 6))


def _shapes(n: int, seed: int,
            conditions: dict[str, Callable[[Scene], Frame]] | None = None) -> dict[str, Any]:
    """The figures per condition and generated shape (definitions drawn from the seed)."""
    from bt_gasket.geometry import channel_registry
    from bt_gasket.geometry.channel_files import random_channel

    rng = np.random.default_rng(seed + 18)
    names = []
    for name, closed, sides in SHAPES:
        if name not in channel_registry.names():
            channel_registry.register(random_channel(rng, name, closed, sides))
        names.append(name)
    try:
        scenes, _ = _scenes(n, seed, names, cache=False)
        return {name: _evaluate(scenes, make, None)
                for name, make in (conditions or {"clean": lambda s: s.frame}).items()}
    finally:
        for name in names:
            channel_registry.unregister(name)


def _scenes(n: int, seed: int, channels: list[str] | tuple[str, ...] = CHANNEL_KINDS,
            cache: bool = True) -> tuple[list[Scene], int]:
    from bt_gasket.errors import SimulationDivergedError

    folder = CACHE / _twin_signature()
    folder.mkdir(parents=True, exist_ok=True)
    out: list[Scene] = []
    skipped = 0
    for k, kind in enumerate(channels):
        keep = cache and kind in CHANNEL_KINDS  # a user file may change under the same name
        s = seed + 100_000 * k
        got = 0
        while got < n:
            path = folder / f"{kind}_{s}_v{RENDER_VERSION}.npz"
            if keep and path.exists():
                data = dict(np.load(path))
            else:
                try:
                    data = _render(kind, s)
                except SimulationDivergedError:
                    skipped += 1
                    s += 1
                    continue
                if keep:
                    np.savez_compressed(path, allow_pickle=False, **data)
            out.append(Scene(kind, s, data))
            got += 1
            s += 1
    return out, skipped


RENDER_VERSION = 3  # bump when _render returns more images (old cache files lack them)
SIDE_LIGHT_DIR = (0.85, 0.25, -0.45)  # a low sun from +x: one flank of the rope in shade
GREY_CHANNEL_RGBA = (0.40, 0.40, 0.41, 1.0)  # renders at V about 120 (the defaults expect < 95)
# a coloured body, one per scene: blue, red, orange (hue 113, 1, 14 rendered; S 220-230). A
# body of the table's own hue (green on green) cannot be told by colour and is not drawn.
COLOURED_CHANNEL_RGBA = ((0.10, 0.25, 0.75, 1.0), (0.70, 0.10, 0.08, 1.0),
                         (0.85, 0.45, 0.08, 1.0))


def _render(kind: str, seed: int) -> dict[str, np.ndarray]:
    from bt_gasket.backends.base import MoveTo, Pose, Status
    from bt_gasket.backends.mujoco import MujocoBackend

    with MujocoBackend(kind, seed) as twin:
        frame, truth = twin.capture("overhead"), twin.truth()
        rng = np.random.default_rng(seed)
        extra = _variants(twin, rng)
        v = truth.vertices[int(rng.integers(len(truth.vertices) // 4,
                                            3 * len(truth.vertices) // 4))]
        handle = twin.start(MoveTo(Pose(float(v[0]), float(v[1]), 0.04,
                                        float(rng.uniform(-math.pi, math.pi))), speed=0.5))
        for _ in range(2000):
            twin.advance(0.02)
            if handle.poll()[0] != Status.RUNNING:
                break
        gripper = twin.capture("overhead")
        after = twin.truth()
    return {
        "image": frame.image, "K": frame.camera.K, "cam_to_world": frame.camera.cam_to_world,
        "vertices": truth.vertices, "pose": np.array([truth.pose.x, truth.pose.y, truth.pose.yaw]),
        "gripper_image": gripper.image, "gripper_vertices": after.vertices, **extra,
    }


def _variants(twin: Any, rng: np.random.Generator) -> dict[str, np.ndarray]:
    """The same scene under a side light, with a grey channel, and from moved cameras.

    Each changes the twin's model in place (light direction, material colour, camera pose)
    and puts it back after rendering; the moved camera's own model comes with its image.
    """
    import mujoco

    model = twin.physics.model
    out: dict[str, np.ndarray] = {}
    sun = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_LIGHT, "sun")
    saved = (model.light_dir[sun].copy(), model.light_diffuse[sun].copy(),
             model.vis.headlight.diffuse.copy())
    model.light_dir[sun] = np.asarray(SIDE_LIGHT_DIR) / np.linalg.norm(SIDE_LIGHT_DIR)
    model.light_diffuse[sun] = (0.75, 0.75, 0.75)
    model.vis.headlight.diffuse[:] = (0.08, 0.08, 0.08)
    out["side_image"] = twin.capture("overhead").image
    model.light_dir[sun], model.light_diffuse[sun], model.vis.headlight.diffuse[:] = saved
    mat = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_MATERIAL, "channel")
    rgba = model.mat_rgba[mat].copy()
    model.mat_rgba[mat] = GREY_CHANNEL_RGBA
    out["grey_image"] = twin.capture("overhead").image
    model.mat_rgba[mat] = COLOURED_CHANNEL_RGBA[int(rng.integers(len(COLOURED_CHANNEL_RGBA)))]
    out["coloured_image"] = twin.capture("overhead").image
    model.mat_rgba[mat] = rgba
    cam = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, "overhead")
    pos, quat = model.cam_pos[cam].copy(), model.cam_quat[cam].copy()
    heading = float(rng.uniform(-math.pi, math.pi))
    tilt = math.radians(float(rng.uniform(1.0, 3.0)))
    moves = {
        "raised": (pos + np.array([0.0, 0.0, 0.10 if rng.random() < 0.5 else -0.10]), quat),
        "shifted": (pos + 0.05 * np.array([math.cos(heading), math.sin(heading), 0.0]), quat),
        "tilted": (pos, _tilted(quat, heading, tilt)),
    }
    for name, (p, q) in moves.items():
        model.cam_pos[cam], model.cam_quat[cam] = p, q
        moved = twin.capture("overhead")
        out[f"{name}_image"] = moved.image
        out[f"{name}_cam_to_world"] = moved.camera.cam_to_world
    model.cam_pos[cam], model.cam_quat[cam] = pos, quat
    return out


def _tilted(quat: np.ndarray, heading: float, angle: float) -> np.ndarray:
    """The camera quaternion turned by `angle` about the horizontal axis at `heading`."""
    import mujoco

    axis = np.array([math.cos(heading), math.sin(heading), 0.0])
    turn = np.zeros(4)
    mujoco.mju_axisAngle2Quat(turn, axis, angle)
    out = np.zeros(4)
    mujoco.mju_mulQuat(out, turn, np.asarray(quat, float))
    return out


# --- degradations ---------------------------------------------------------------------------


def _with_image(frame: Frame, image: np.ndarray) -> Frame:
    return Frame(image=image, camera=frame.camera)


def jpeg(image: np.ndarray, quality: int) -> np.ndarray:
    """The image after a JPEG round trip at this quality (4:2:0 chroma, as cameras send)."""
    ok, data = cv2.imencode(".jpg", cv2.cvtColor(image, cv2.COLOR_RGB2BGR),
                            [cv2.IMWRITE_JPEG_QUALITY, int(quality)])
    decoded = cv2.imdecode(data, cv2.IMREAD_COLOR)
    assert ok and decoded is not None
    return np.asarray(cv2.cvtColor(decoded, cv2.COLOR_BGR2RGB), np.uint8)


WARM_GAINS = (1.12, 1.0, 0.80)  # R, G, B: a tungsten-ish white balance
VIGNETTE_CORNER = 0.65  # brightness at the image corners, relative to the centre


def photo_like(frame: Frame, rng: np.random.Generator, scale: float = 0.8) -> Frame:
    """A render made to look like a photo: blur, noise, warm white balance, vignetting,
    resized to 80 % (the camera model scaled with it), then JPEG at quality 40."""
    img = cv2.GaussianBlur(frame.image, (0, 0), 1.0).astype(np.float32)
    img += np.asarray(rng.normal(0.0, 4.0, img.shape), np.float32)
    img *= np.asarray(WARM_GAINS, np.float32)
    h, w = img.shape[:2]
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)
    r2 = ((xx - w / 2) ** 2 + (yy - h / 2) ** 2) / ((w / 2) ** 2 + (h / 2) ** 2)
    img *= (1.0 - (1.0 - VIGNETTE_CORNER) * r2)[..., None]
    img8 = np.clip(img, 0, 255).astype(np.uint8)
    nw, nh = round(w * scale), round(h * scale)
    small = cv2.resize(img8, (nw, nh), interpolation=cv2.INTER_AREA)
    cam = frame.camera
    K = np.asarray(cam.K, float).copy()
    K[0, 0] *= nw / w
    K[1, 1] *= nh / h
    K[0, 2] = (K[0, 2] + 0.5) * nw / w - 0.5  # pixel centres at i + 0.5 scale about 0
    K[1, 2] = (K[1, 2] + 0.5) * nh / h - 0.5
    camera = CameraModel(K=K, width=nw, height=nh, cam_to_world=cam.cam_to_world)
    return Frame(image=jpeg(small, 40), camera=camera)


def _noise(image: np.ndarray, sigma: float, rng: np.random.Generator) -> np.ndarray:
    return np.clip(image + rng.normal(0.0, sigma, image.shape), 0, 255).astype(np.uint8)


def _scale(image: np.ndarray, factor: float) -> np.ndarray:
    return np.clip(image.astype(np.float32) * factor, 0, 255).astype(np.uint8)


def _distractor(scene: Scene, rng: np.random.Generator) -> Frame:
    """A box 10-16 x 5-8 cm, 3 cm tall, in a random colour, on free table 2 cm or more away."""
    camera = scene.frame.camera
    image = scene.frame.image.copy()
    ch = channel_def(scene.kind)
    clearance_px = max(1, round(0.02 / camera.metres_per_pixel))
    taken = np.zeros(image.shape[:2], np.uint8)
    fill_prism(taken, ch.outline(scene.pose), camera, camera.table_z + ch.height, 1,
               bottom=camera.table_z)
    rope = camera.world_to_pixel(np.column_stack([scene.vertices,
                                                  np.full(len(scene.vertices), 0.0065)]))
    cv2.polylines(taken, [np.rint(rope).astype(np.int32)], False, 1, 10)
    taken = np.asarray(cv2.dilate(taken, np.ones((2 * clearance_px + 1,) * 2, np.uint8)),
                       np.uint8)
    for _ in range(200):
        half = np.array([rng.uniform(0.05, 0.08), rng.uniform(0.025, 0.04)])
        centre = np.array([rng.uniform(-0.42, 0.42), rng.uniform(-0.3, 0.3)])
        corners = Pose2D(float(centre[0]), float(centre[1]), rng.uniform(-math.pi, math.pi)).apply(
            np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]]) * half)
        box = np.zeros_like(taken)
        fill_prism(box, [corners], camera, camera.table_z + 0.03, 1, bottom=camera.table_z)
        edge = np.concatenate([box[:5].ravel(), box[-5:].ravel(), box[:, :5].ravel(),
                               box[:, -5:].ravel()])
        if not (box & taken).any() and not edge.any():
            colour = DISTRACTOR_COLOURS[int(rng.integers(len(DISTRACTOR_COLOURS)))]
            fill_prism(image, [corners], camera, camera.table_z + 0.03, colour,
                       bottom=camera.table_z, antialias=True)
            break
    return _with_image(scene.frame, image)


def _touching(scene: Scene, rng: np.random.Generator) -> Frame:
    """A black box 10 x 6 x 3 cm pressed against the channel body (2 mm over its edge).

    The hardest distractor for a colour pipeline: dark on dark, so the part of the body it
    covers cannot be told from the box.
    """
    camera = scene.frame.camera
    ch = channel_def(scene.kind)
    u = float(rng.uniform(0.1, 0.9))
    p, t = ch.point_at(u, scene.pose), ch.tangent_at(u, scene.pose)
    normal = np.array([-t[1], t[0]]) * (1 if rng.random() < 0.5 else -1)
    half = np.array([0.05, 0.03])
    centre = p + normal * (ch.body_width / 2 + half[1] - 0.002)
    corners = Pose2D(float(centre[0]), float(centre[1]), math.atan2(t[1], t[0])).apply(
        np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]]) * half)
    image = scene.frame.image.copy()
    fill_prism(image, [corners], camera, camera.table_z + 0.03, DISTRACTOR_COLOURS[0],
               bottom=camera.table_z, antialias=True)
    return _with_image(scene.frame, image)


# --- scoring --------------------------------------------------------------------------------


def _distance_to(points: np.ndarray, line: np.ndarray) -> np.ndarray:
    a, b = line[:-1], line[1:]
    ab = b - a
    t = np.einsum("pkj,kj->pk", points[:, None] - a[None], ab) / np.maximum(
        np.einsum("kj,kj->k", ab, ab), 1e-18)
    nearest = a[None] + np.clip(t, 0.0, 1.0)[..., None] * ab[None]
    return np.linalg.norm(points[:, None] - nearest, axis=2).min(axis=1)


def _evaluate(scenes: list[Scene], make: Callable[[Scene], Frame],
              timings: list[tuple[float, float]] | None, **options: Any) -> dict[str, Any]:
    rows: dict[str, list[dict[str, Any]]] = {s.kind: [] for s in scenes}
    for scene in scenes:
        frame = make(scene)
        t0, c0 = time.perf_counter(), time.process_time()
        result = perceive_scene(frame, **options)
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        if timings is not None:
            timings.append((wall * 1000, cpu * 1000))
        rows[scene.kind].append(_score(scene, frame, result))
    out = {kind: _summarise(r) for kind, r in rows.items()}
    out["all"] = _summarise([r for rs in rows.values() for r in rs])
    return out


def _score(scene: Scene, frame: Frame, result: Any) -> dict[str, Any]:
    row: dict[str, Any] = {"codes": [getattr(e, "code", "?") for e in
                                     ([result.error] if result.error else [])]}
    truth_ch = channel_def(scene.kind)
    if result.channel is not None:
        est = result.channel.estimate
        row["kind_ok"] = est.kind == scene.kind
        row["position_mm"], row["yaw_deg"] = math.inf, math.inf
        if row["kind_ok"]:
            row["position_mm"], row["yaw_deg"] = pose_error(template_of(scene.kind),
                                                            est.pose, scene.pose)
            line = truth_ch.sample(800, scene.pose)
            if truth_ch.closed:
                line = np.vstack([line, line[:1]])
            d = 1000 * _distance_to(est.centreline, line)
            row["centreline_mean_mm"], row["centreline_max_mm"] = float(d.mean()), float(d.max())
        # a returned channel of the wrong kind, or off the goals, is a wrong answer
        row["channel_wrong"] = not row["kind_ok"] or row["position_mm"] > WRONG_CHANNEL_MM \
            or row["yaw_deg"] > WRONG_CHANNEL_DEG
    vertices = scene.gripper_vertices if frame is scene.gripper_frame else scene.vertices
    if result.gasket is not None:
        g = result.gasket.estimate
        d = 1000 * _distance_to(g.centreline, vertices)
        ends = vertices[[0, -1]]
        end = 1000 * min(np.linalg.norm(g.endpoints - ends, axis=1).mean(),
                         np.linalg.norm(g.endpoints - ends[::-1], axis=1).mean())
        row["gasket_mean_mm"], row["gasket_max_mm"], row["endpoint_mm"] = (
            float(d.mean()), float(d.max()), float(end))
        row["gasket_wrong"] = bool(d.mean() > WRONG_GASKET_MM or end > WRONG_END_MM)
        row["gasket_length_ratio"] = g.length / (truth_ch.gasket_length or GasketSpec().length)
    return row


def pose_error(template: Any, estimate: Any, truth: Pose2D) -> tuple[float, float]:
    """Position (mm) and yaw (deg) error of an estimated channel pose.

    A shape that a half turn about its footprint's centre maps onto itself (a straight bar, a
    rounded rectangle) is the same channel at the truth's pose and at its half turn, since the
    body, groove and rim are offsets of the same centreline; the estimate is compared with
    the nearer of the two. A merely nearly symmetric shape (the S-bend) is not: turned half
    round, its ends are 3.3 mm off, so it is compared with the truth alone.
    """
    poses = [truth, template.half_turned(truth)] if template.half_turn_symmetric else [truth]
    errors = [(1000 * math.hypot(estimate.x - p.x, estimate.y - p.y),
               math.degrees(abs(math.remainder(estimate.yaw - p.yaw, 2 * math.pi))))
              for p in poses]
    return min(errors)


def _r(x: float) -> float:
    return round(float(x), 3)


def _summarise(rows: list[dict[str, Any]]) -> dict[str, Any]:
    n = len(rows)

    def values(key: str) -> np.ndarray:
        return np.array([r[key] for r in rows if key in r and math.isfinite(r[key])],
                        dtype=float)

    out: dict[str, Any] = {"scenes": n}
    out["classification_accuracy"] = _r(sum(bool(r.get("kind_ok")) for r in rows) / max(n, 1))
    out["channel_found"] = _r(sum("kind_ok" in r for r in rows) / max(n, 1))
    out["channel_wrong_kind"] = sum(r.get("kind_ok") is False for r in rows)
    out["channel_wrong_answers"] = sum(bool(r.get("channel_wrong")) for r in rows)
    for key, unit in (("position", "mm"), ("yaw", "deg")):
        v = values(f"{key}_{unit}")
        if len(v):
            out[f"{key}_error_{unit}_mean"] = _r(v.mean())
            out[f"{key}_error_{unit}_max"] = _r(v.max())
    v, w = values("centreline_mean_mm"), values("centreline_max_mm")
    if len(v):
        out["centreline_error_mm_mean"], out["centreline_error_mm_max"] = _r(v.mean()), _r(w.max())
    g = values("gasket_mean_mm")
    out["gasket_found"] = _r(len(g) / max(n, 1))
    if len(g):
        out["gasket_error_mm_mean"] = _r(g.mean())
        out["gasket_error_mm_max"] = _r(values("gasket_max_mm").max())
        e = values("endpoint_mm")
        out["endpoint_error_mm_mean"], out["endpoint_error_mm_max"] = _r(e.mean()), _r(e.max())
    out["gasket_wrong_answers"] = sum(bool(r.get("gasket_wrong")) for r in rows)
    codes = Counter(c for r in rows for c in r["codes"])
    if codes:
        out["refusals"] = dict(sorted(codes.items()))
    return out
