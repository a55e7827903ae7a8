"""`bt-gasket calibrate-colours IMAGE -o camera.yaml`: colour thresholds measured on a frame.

The table is the dominant colour; the pixels off it are split by brightness into the dark
channel and the white rope (and the grey tool with --tool-in-view), and a tinted rope sets
the white balance (perception/colours.py). With --camera (or an existing -o camera.yaml) the
thresholds are written into that camera's file as `colours`, which perception then uses;
with neither, -o gets the thresholds alone, for `perceive --segmentation`.
"""

from __future__ import annotations

import argparse
import json


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("calibrate-colours", help="measure colour thresholds on an image",
                       description="Measure the table, channel and gasket colour thresholds "
                       "on one overhead image of the cell (channel and gasket in view) and "
                       "write them into camera.yaml.")
    p.add_argument("image", metavar="IMAGE", help="PNG/JPEG overhead image")
    p.add_argument("--camera", metavar="YAML", help="the camera.yaml to add the thresholds to "
                   "(default: -o itself when it exists)")
    p.add_argument("-o", "--output", required=True, metavar="YAML", help="file to write")
    p.add_argument("--tool-in-view", action="store_true",
                   help="the gripper is in the image (it gets a colour class of its own)")
    p.add_argument("--json", action="store_true", help="print the thresholds as JSON")
    p.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    from pathlib import Path

    import yaml

    from bt_gasket.commands.perceive import _read_image
    from bt_gasket.errors import ConfigError
    from bt_gasket.perception.calibration import load_camera, save_camera
    from bt_gasket.perception.colours import measure_colours
    from bt_gasket.perception.segmentation import segment, smooth

    image = _read_image(args.image)
    source = args.camera or (args.output if Path(args.output).is_file() else None)
    camera = load_camera(source) if source else None
    h, w = image.shape[:2]
    if camera is not None and (w, h) != (camera.width, camera.height):
        raise ConfigError(f"{args.image} is {w}x{h} px but {source} describes a "
                          f"{camera.width}x{camera.height} camera")
    try:
        report = measure_colours(image, tool_in_view=args.tool_in_view)
    except ValueError as exc:
        raise ConfigError(f"{args.image}: {exc}") from None
    params = report.params
    seg = segment(smooth(image, params), "hsv", params)
    thresholds = params.model_dump(mode="json")
    try:
        if camera is not None:
            camera.colours = thresholds
            save_camera(camera, args.output)
        else:
            Path(args.output).write_text(yaml.safe_dump(thresholds, sort_keys=False))
    except OSError as exc:
        raise ConfigError(f"{args.output}: cannot write ({exc.strerror})") from None
    figures = {
        "thresholds": thresholds,
        "table_hue": report.table_hue, "table_s": report.table_s, "table_v": report.table_v,
        "brightness_classes": list(report.classes),
        "share": {"table": round(float(seg.table.mean()), 4),
                  "channel": round(float(seg.channel.mean()), 4),
                  "gasket": round(float(seg.gasket.mean()), 4),
                  "other": round(float(seg.other.mean()), 4)},
        "notes": list(report.notes),
        "output": args.output,
        "into_camera": camera is not None,
    }
    if args.json:
        print(json.dumps(figures))
    else:
        share = figures["share"]
        print(f"table hue {report.table_hue}, S {report.table_s}, V {report.table_v}; "
              f"brightness classes {list(report.classes)}; white balance "
              f"{tuple(params.white_balance)}")
        print(f"pixels: table {share['table']:.1%}, channel {share['channel']:.1%}, gasket "
              f"{share['gasket']:.2%}, other {share['other']:.2%}")
        for note in report.notes:
            print(f"note: {note}")
        what = "into the camera file" if camera is not None else "(thresholds only, for " \
            "perceive --segmentation)"
        print(f"wrote {args.output} {what}")
    return 0
