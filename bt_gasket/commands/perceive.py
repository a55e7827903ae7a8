"""`bt-gasket perceive IMAGE --camera camera.yaml`: the channel and gasket in one image.

Prints the estimates (or --json), writes an overlay to check them at a glance (--overlay), and
exits 1 with the reason when the channel or gasket cannot be perceived. `--twin KIND` looks at
a fresh twin scene instead of a file (and --save-image / --save-camera keep it).
"""

from __future__ import annotations

import argparse
import json
import math
import sys

from bt_gasket.commands import at_least


def __getattr__(name: str) -> object:
    if name == "KINDS":  # the channel registry lists them now (user files included)
        import warnings

        from bt_gasket.geometry.channel_registry import names

        warnings.warn("bt_gasket.commands.perceive.KINDS is deprecated; use "
                      "bt_gasket.geometry.channel_registry.names()", DeprecationWarning,
                      stacklevel=2)
        return names()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("perceive", help="perceive channel and gasket in an overhead image",
                       description="Estimate the channel (kind, pose, ordered centreline, "
                       "ends or corners and sides) and the gasket (ordered centreline, ends) "
                       "in world metres from one overhead RGB image.")
    p.add_argument("image", nargs="?", metavar="IMAGE", help="PNG/JPEG overhead image")
    p.add_argument("--camera", metavar="YAML", help="camera.yaml (from `bt-gasket calibrate` "
                   "or --save-camera); required with IMAGE")
    p.add_argument("--twin", metavar="NAME|FILE", help="render a twin scene of this channel "
                   "(a registered name or a channel file) instead of reading IMAGE")
    p.add_argument("--channel", action="append", metavar="NAME|FILE", default=[],
                   help="classify among these channels only (repeatable; a channel file is "
                   "registered on the way; default: every registered channel)")
    p.add_argument("--seed", type=at_least(0), default=0, help="twin scene seed (with --twin)")
    p.add_argument("--save-image", metavar="PNG", help="with --twin: also write the frame")
    p.add_argument("--save-camera", metavar="YAML", help="with --twin: also write its camera")
    p.add_argument("--what", choices=("both", "channel", "gasket"), default="both")
    p.add_argument("--method", choices=("hsv", "edges"), default="hsv",
                   help="channel segmentation (default hsv; edges is the paper's Canny path)")
    p.add_argument("--centreline", choices=("model", "skeleton"), default="model",
                   help="channel centreline from the fitted definition (default) or the "
                   "paper's template skeleton")
    p.add_argument("--segmentation", metavar="YAML", help="HSV thresholds (SegmentationParams "
                   "fields) for a cell whose colours or lighting differ from the twin's")
    p.add_argument("--tool-in-view", action="store_true", help="the gripper is in the image: "
                   "it gets a colour class of its own, and a refusal names it")
    p.add_argument("--plan", metavar="JSON", help="an InsertionPlan (JSON) whose waypoints "
                   "the overlay shows")
    p.add_argument("--overlay", metavar="PNG", help="write the overlay image here")
    p.add_argument("--json", action="store_true", help="print the estimates as JSON")
    p.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    from bt_gasket.backends.base import Frame
    from bt_gasket.errors import ConfigError
    from bt_gasket.perception import perceive_scene

    if args.twin:
        if args.image:
            raise ConfigError("give either IMAGE or --twin, not both")
        frame = _twin_frame(args)
    else:
        if not args.image:
            raise ConfigError("perceive needs IMAGE (with --camera) or --twin KIND")
        if not args.camera:
            raise ConfigError("perceive IMAGE needs --camera camera.yaml (bt-gasket calibrate "
                              "makes one)")
        if args.save_image or args.save_camera:
            raise ConfigError("--save-image and --save-camera keep a --twin scene; with IMAGE "
                              "there is nothing new to save")
        frame = Frame(image=_read_image(args.image), camera=_read_camera(args.camera))
        h, w = frame.image.shape[:2]
        if (w, h) != (frame.camera.width, frame.camera.height):
            raise ConfigError(f"{args.image} is {w}x{h} px but {args.camera} describes a "
                              f"{frame.camera.width}x{frame.camera.height} camera")
    if args.tool_in_view:
        frame.in_view = ("gripper",)
    plan = _read_plan(args.plan) if args.plan else None
    params = _read_segmentation(args.segmentation) if args.segmentation else None
    result = perceive_scene(frame, what=args.what, method=args.method,
                            centreline=args.centreline, params=params,
                            templates=_templates(args.channel))
    if args.overlay:
        from bt_gasket.perception.overlay import draw_overlay

        image = draw_overlay(frame, result.channel, result.gasket, plan, list(result.errors))
        _write_image(args.overlay, image)
    if args.json:
        doc = {
            "channel": None if result.channel is None
            else result.channel.estimate.model_dump(mode="json"),
            "gasket": None if result.gasket is None
            else result.gasket.estimate.model_dump(mode="json"),
            "errors": list(result.errors),
            "codes": [getattr(e, "code", "perception_failed") for e in
                      ([result.error] if result.error else [])],
            "camera_check": _camera_check(result),
        }
        print(json.dumps(doc))
    else:
        _print_summary(result)
    for reason in result.errors:
        print(f"bt-gasket: {reason}", file=sys.stderr)
    return 1 if result.errors else 0


def _camera_check(result: object) -> dict[str, object]:
    """The self-check's residuals: the channel against its definition, and the landmarks."""
    from dataclasses import asdict

    from bt_gasket.perception import SceneResult

    assert isinstance(result, SceneResult)
    fit = None if result.channel is None or result.channel.fit is None else result.channel.fit
    return {
        "channel": None if fit is None else {**asdict(fit), "ok": fit.ok},
        "landmarks": [{**asdict(r), "ok": r.ok} for r in result.landmarks],
    }


def _print_summary(result: object) -> None:
    from bt_gasket.perception import SceneResult

    assert isinstance(result, SceneResult)
    if result.channel is not None and result.channel.fit is not None:
        print(f"camera check: the channel measures {result.channel.fit.summary()}")
    for mark in result.landmarks:
        print(f"camera check: {mark.summary()}")
    if result.channel is not None:
        e = result.channel.estimate
        print(f"channel: {e.kind} at x={e.pose.x * 1000:.1f} mm y={e.pose.y * 1000:.1f} mm "
              f"yaw={math.degrees(e.pose.yaw):.2f} deg, overlap {e.score:.3f}, "
              f"{len(e.centreline)} centreline points, length {e.length * 1000:.1f} mm")
        marks = e.corners if e.closed else e.endpoints
        label = "corners" if e.closed else "ends"
        if marks is not None:
            pts = ", ".join(f"({p[0] * 1000:.1f}, {p[1] * 1000:.1f})" for p in marks)
            print(f"  {label} (mm): {pts}")
    if result.gasket is not None:
        g = result.gasket.estimate
        ends = ", ".join(f"({p[0] * 1000:.1f}, {p[1] * 1000:.1f})" for p in g.endpoints)
        print(f"gasket: length {g.length * 1000:.1f} mm, {len(g.centreline)} points, "
              f"ends (mm): {ends}")


# 50 megapixels: five times a 4K frame. Decoding is refused above it, before any pixel is
# decoded: a 1 MB PNG can claim 20000x20000 pixels (1.2 GB as RGB, and more to decode).
MAX_IMAGE_PIXELS = 50_000_000
MAX_IMAGE_BYTES = 256 << 20
_PNG = b"\x89PNG\r\n\x1a\n"
# JPEG start-of-frame markers (baseline, progressive, lossless, ...): not DHT, JPG or DAC.
_JPEG_SOF = {0xC0, 0xC1, 0xC2, 0xC3, 0xC5, 0xC6, 0xC7, 0xC9, 0xCA, 0xCB, 0xCD, 0xCE, 0xCF}


def image_size(data: bytes) -> tuple[int, int] | None:
    """(width, height) from a PNG's IHDR or a JPEG's start-of-frame header; None when the
    bytes are neither, or the header is cut short."""
    import struct

    if data.startswith(_PNG):
        if len(data) < 24 or data[12:16] != b"IHDR":
            return None
        w, h = struct.unpack(">II", data[16:24])
        return int(w), int(h)
    if not data.startswith(b"\xff\xd8"):
        return None
    i = 2
    while i + 4 <= len(data):
        if data[i] != 0xFF:
            return None
        marker = data[i + 1]
        if marker == 0xFF:  # fill byte
            i += 1
            continue
        if marker == 0x01 or 0xD0 <= marker <= 0xD8:  # markers without a length
            i += 2
            continue
        if marker == 0xD9 or marker == 0xDA:  # end of image, or scan data before any frame
            return None
        (length,) = struct.unpack(">H", data[i + 2:i + 4])
        if marker in _JPEG_SOF:
            if i + 9 > len(data) or length < 7:
                return None
            h, w = struct.unpack(">HH", data[i + 5:i + 9])
            return int(w), int(h)
        i += 2 + length
    return None


def _templates(channels: list[str]):  # -> list[Template] | None
    """The templates of the --channel names or files; None: every registered channel."""
    if not channels:
        return None
    from bt_gasket.errors import ConfigError
    from bt_gasket.geometry.channel_registry import get
    from bt_gasket.perception.templates import template_of

    try:
        return [template_of(get(c).kind) for c in channels]
    except ValueError as exc:
        raise ConfigError(f"--channel: {exc}") from None


def _read_image(path: str):  # -> np.ndarray
    from pathlib import Path

    import cv2
    import numpy as np

    from bt_gasket.errors import ConfigError

    p = Path(path)
    if not p.is_file():
        raise ConfigError(f"{p}: no such image file")
    if p.stat().st_size > MAX_IMAGE_BYTES:
        raise ConfigError(f"{p}: {p.stat().st_size >> 20} MB is too large for an overhead "
                          f"image (at most {MAX_IMAGE_BYTES >> 20} MB)")
    data = p.read_bytes()
    size = image_size(data)
    if size is None:
        raise ConfigError(f"{path}: not a PNG or JPEG image (or its header is cut short)")
    w, h = size
    if w == 0 or h == 0 or w * h > MAX_IMAGE_PIXELS:
        raise ConfigError(f"{path}: its header claims {w}x{h} pixels; an overhead image has "
                          f"1 to {MAX_IMAGE_PIXELS // 1_000_000} million")
    try:
        bgr = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_COLOR)
    except cv2.error:
        bgr = None
    if bgr is None or bgr.shape[:2] not in ((h, w), (w, h)):  # (w, h): EXIF-rotated
        raise ConfigError(f"{path}: cannot decode the image (truncated or corrupt PNG/JPEG)")
    return cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)


def _write_image(path: str, rgb) -> None:  # rgb: np.ndarray
    import cv2

    from bt_gasket.errors import ConfigError

    try:
        ok = cv2.imwrite(path, cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
    except cv2.error:
        ok = False
    if not ok:
        raise ConfigError(f"{path}: cannot write the image (folder missing, or not .png/.jpg)")


def _read_camera(path: str):  # -> CameraModel
    from bt_gasket.perception.calibration import load_camera

    return load_camera(path)


def _read_plan(path: str):  # -> InsertionPlan
    from pathlib import Path

    from pydantic import ValidationError

    from bt_gasket.blackboard import InsertionPlan
    from bt_gasket.errors import ConfigError

    p = Path(path)
    if not p.is_file():
        raise ConfigError(f"{p}: no such plan file")
    try:
        return InsertionPlan.model_validate_json(p.read_bytes())
    except ValidationError as exc:
        first = exc.errors()[0]
        where = ".".join(str(x) for x in first["loc"])
        raise ConfigError(f"{p}: not an InsertionPlan: {where}: {first['msg']}") from None


def _read_segmentation(path: str):  # -> SegmentationParams
    from pathlib import Path

    import yaml
    from pydantic import ValidationError

    from bt_gasket.errors import ConfigError
    from bt_gasket.perception.segmentation import SegmentationParams

    p = Path(path)
    if not p.is_file():
        raise ConfigError(f"{p}: no such segmentation file")
    try:
        return SegmentationParams.model_validate(
            yaml.safe_load(p.read_text(encoding="utf-8")) or {})
    except yaml.YAMLError:
        raise ConfigError(f"{p}: not valid YAML") from None
    except UnicodeDecodeError:
        raise ConfigError(f"{p}: not a text file (thresholds are YAML)") from None
    except ValidationError as exc:
        first = exc.errors()[0]
        where = ".".join(str(x) for x in first["loc"])
        raise ConfigError(f"{p}: {where}: {first['msg']} (fields: "
                          f"{', '.join(SegmentationParams.model_fields)})") from None


def _twin_frame(args: argparse.Namespace):  # -> Frame
    from bt_gasket.backends.mujoco.backend import MujocoBackend
    from bt_gasket.errors import ConfigError
    from bt_gasket.geometry.channel_registry import get
    from bt_gasket.perception.calibration import save_camera

    try:
        name = get(args.twin).kind
    except ValueError as exc:
        raise ConfigError(f"--twin: {exc}") from None
    with MujocoBackend(channel=name, seed=args.seed) as twin:
        frame = twin.capture("overhead")
    if args.save_image:
        _write_image(args.save_image, frame.image)
    if args.save_camera:
        save_camera(frame.camera, args.save_camera)
    return frame
