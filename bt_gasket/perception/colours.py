"""Colour thresholds from the scene: the table is the dominant colour, the rest split by brightness.

Fixed thresholds hold for one camera under one light. A real image moves them: JPEG's chroma
subsampling bleeds the table's green into a thin white rope (its saturation rises from about 3
to 16-21), a warm white balance tints the rope, vignetting and side light darken a part of
the frame, and a grey channel body is brighter than the black one the defaults expect. So the
thresholds are measured on the frame itself:

- the table is the peak of the hue histogram of the saturated pixels (it fills most of an
  overhead view), and its thresholds are fractions of its own median saturation and brightness
  (both ratios survive vignetting and a change of exposure);
- every other pixel is split by brightness with Otsu's method (multi-level: three classes when
  the caller says the tool is in view, so the grey gripper gets a class of its own between the
  dark channel and the white rope);
- the rope's saturation limit is read from its own class (a high percentile, with a margin),
  kept well under the table's.

`bt-gasket calibrate-colours image.png -o camera.yaml` stores the result in camera.yaml; with
no thresholds given at all, perception measures them on every frame (a few milliseconds).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import cv2
import numpy as np
from pydantic import ValidationError
from skimage.filters import threshold_multiotsu

from bt_gasket.geometry.camera import Frame
from bt_gasket.perception.errors import BadImage
from bt_gasket.perception.segmentation import SegmentationParams, balance

__all__ = ["ColourReport", "frame_colours", "measure_colours", "scene_colours"]

TABLE_MIN_SATURATION = 45  # a pixel this saturated may vote for the table's hue
HUE_HALF_WIDTH = 30  # the table's hue band, each side of its peak (OpenCV's 0-180 hue)
MIN_CLASS_GAP_V = 40  # two brightness classes closer than this are one class
WHITE_TOLERANCE = 0.04  # rope channel means within 4 %: white enough, no gains
BODY_MIN_SHARE = 0.01  # a coloured body covers this share of the frame (a channel: 3-4 %)
BODY_HUE_HALF_WIDTH = 12  # a coloured body's hue band, each side of its peak
SUBSAMPLE = 2  # every second row and column: four times cheaper, the same histograms


@dataclass(frozen=True)
class ColourReport:
    """The measured thresholds and what they were read from (for calibrate-colours' summary)."""

    params: SegmentationParams
    table_hue: int
    table_s: int
    table_v: int
    table_share: float  # share of the frame that is table
    classes: tuple[int, ...]  # mean brightness of each non-table class, darkest first
    notes: tuple[str, ...] = ()


def scene_colours(image: np.ndarray, *, tool_in_view: bool = False,
                  base: SegmentationParams | None = None) -> SegmentationParams:
    """Thresholds measured on this RGB frame (see the module docstring)."""
    return measure_colours(image, tool_in_view=tool_in_view, base=base).params


def measure_colours(image: np.ndarray, *, tool_in_view: bool = False,
                    base: SegmentationParams | None = None) -> ColourReport:
    """The thresholds and the figures behind them; falls back to `base` where a class is absent.

    A frame with no rope (or no channel) has one class off the table, not two: its side of
    the split then keeps the base threshold rather than cutting the one class in half.
    """
    p = base or SegmentationParams()
    k = p.blur
    small = cv2.GaussianBlur(image, (k, k), 0) if k > 1 else image
    small = np.ascontiguousarray(small[::SUBSAMPLE, ::SUBSAMPLE])
    gains = (1.0, 1.0, 1.0)
    for _ in range(2):  # measure; if the rope is tinted, balance it and measure again
        found = _measure(balance(small, gains), p, tool_in_view)
        updates, table_hue, table_s, table_v, share, classes, notes, rope_rgb = found
        if rope_rgb is None or gains != (1.0, 1.0, 1.0):
            break
        measured = np.clip(float(rope_rgb.max()) / np.maximum(rope_rgb, 1.0), 0.5, 2.0)
        if float(np.max(np.abs(measured - 1.0))) < WHITE_TOLERANCE:
            break
        gains = (float(round(measured[0], 3)), float(round(measured[1], 3)),
                 float(round(measured[2], 3)))
    updates["white_balance"] = gains
    params = p.model_copy(update=updates)
    return ColourReport(params=params, table_hue=table_hue, table_s=table_s, table_v=table_v,
                        table_share=share, classes=classes, notes=tuple(notes))


def _measure(small: np.ndarray, p: SegmentationParams, tool_in_view: bool) -> tuple[
        dict[str, object], int, int, int, float, tuple[int, ...], list[str], np.ndarray | None]:
    """One pass over a smoothed, subsampled frame: thresholds and the rope's mean colour."""
    hsv = cv2.cvtColor(small, cv2.COLOR_RGB2HSV)
    h = hsv[..., 0].ravel().astype(np.int32)
    s = hsv[..., 1].ravel().astype(np.int32)
    v = hsv[..., 2].ravel().astype(np.int32)
    notes: list[str] = []
    rope_rgb = None
    classes: tuple[int, ...]
    saturated = s >= TABLE_MIN_SATURATION
    if np.count_nonzero(saturated) < 0.2 * len(s):
        raise ValueError("no dominant table colour: under 20% of the image is saturated "
                         "(the thresholds need a coloured table filling most of the view)")
    hist = np.bincount(h[saturated], minlength=180).astype(float)
    hist = np.convolve(np.concatenate([hist[-3:], hist, hist[:3]]), np.ones(7) / 7, "valid")
    peak = int(np.argmax(hist))
    dh = np.abs(((h - peak + 90) % 180) - 90)
    table = saturated & (dh <= HUE_HALF_WIDTH // 2)
    table_s = int(np.median(s[table]))
    table_v = int(np.median(v[table]))
    lo, hi = max(0, peak - HUE_HALF_WIDTH), min(180, peak + HUE_HALF_WIDTH)
    table_min_s, table_min_v = max(20, round(0.45 * table_s)), max(10, round(0.3 * table_v))
    updates: dict[str, object] = {"table_hue": (lo, hi), "table_min_s": table_min_s,
                                  "table_min_v": table_min_v}
    is_table = (h >= lo) & (h <= hi) & (s >= table_min_s) & (v >= table_min_v)
    body = _coloured_body(h, s, v, is_table, peak, p)
    if body is not None:
        band, body_min_s, is_body = body
        updates["channel_hue"], updates["channel_min_s"] = band, body_min_s
        notes.append(f"a coloured channel body: hue {band[0]}-{band[1]}, S >= {body_min_s}")
        rope_updates, rope_rgb = _rope_beside_body(small, s, v, ~is_table & ~is_body,
                                                   table_s, table_min_s, p)
        updates.update(rope_updates)
        classes = ()
        return (updates, peak, table_s, table_v, float(np.mean(is_table)), classes, notes,
                rope_rgb)
    rest_v = v[~is_table]
    rest_s = s[~is_table]
    classes = ()
    if len(rest_v) >= 50 and int(rest_v.max()) - int(rest_v.min()) >= MIN_CLASS_GAP_V:
        cuts = _cuts(rest_v, tool_in_view)
        if cuts:
            bounds = [-1, *cuts, 256]
            means = [float(rest_v[(rest_v > a) & (rest_v <= b)].mean())
                     if np.any((rest_v > a) & (rest_v <= b)) else float("nan")
                     for a, b in itertools.pairwise(bounds)]
            classes = tuple(round(m) for m in means if m == m)
            if len(classes) == len(means) and min(np.diff(means)) >= MIN_CLASS_GAP_V:
                rope = (rest_v > cuts[-1]) & (rest_s < 0.6 * table_s)
                gasket_min_v = cuts[-1] + 1
                if np.count_nonzero(rope) >= 20:
                    # its brighter half: the edge pixels are tinted by the table they blend with
                    core = rope & (rest_v >= np.median(rest_v[rope]))
                    rope_rgb = small.reshape(-1, 3)[~is_table][core].astype(float).mean(axis=0)
                    # the rope's shaded flank reaches about half its core's brightness (the
                    # defaults: 110 against 250); darker is table blended in
                    gasket_min_v = max(gasket_min_v, round(0.45 * np.median(rest_v[core])))
                    limit = int(np.percentile(rest_s[core], 97)) + 5
                    updates["gasket_max_s"] = int(np.clip(limit, p.gasket_max_s,
                                                          0.6 * table_min_s))
                updates["gasket_min_v"] = gasket_min_v
                updates["channel_max_v"] = min(cuts[0], gasket_min_v - 1)
            else:
                notes.append("one class off the table (no rope or no channel in view?): "
                             "kept the base brightness thresholds")
    else:
        notes.append("almost nothing off the table: kept the base brightness thresholds")
    return (updates, peak, table_s, table_v, float(np.mean(is_table)), classes, notes,
            rope_rgb)


def _coloured_body(h: np.ndarray, s: np.ndarray, v: np.ndarray, is_table: np.ndarray,
                   table_hue: int, p: SegmentationParams,
                   ) -> tuple[tuple[int, int], int, np.ndarray] | None:
    """A coloured channel body: the peak hue of the saturated pixels off the table, when they
    cover a channel body's share of the frame and outnumber the dark pixels (a red box beside
    a black channel is the smaller). Its band is +-BODY_HUE_HALF_WIDTH, wrapping through red.
    """
    off = ~is_table & (s >= TABLE_MIN_SATURATION)
    if np.count_nonzero(off) < BODY_MIN_SHARE * len(s):
        return None
    hist = np.bincount(h[off], minlength=180).astype(float)
    hist = np.convolve(np.concatenate([hist[-3:], hist, hist[:3]]), np.ones(7) / 7, "valid")
    peak = int(np.argmax(hist))
    if abs(((peak - table_hue + 90) % 180) - 90) <= HUE_HALF_WIDTH:
        return None  # the table's own darker or paler tail, not a body of another colour
    is_body = off & (np.abs(((h - peak + 90) % 180) - 90) <= BODY_HUE_HALF_WIDTH)
    dark = ~is_table & ~is_body & (v <= p.channel_max_v)
    if np.count_nonzero(is_body) < max(BODY_MIN_SHARE * len(s), float(np.count_nonzero(dark))):
        return None
    band = ((peak - BODY_HUE_HALF_WIDTH) % 180, (peak + BODY_HUE_HALF_WIDTH) % 180)
    min_s = max(TABLE_MIN_SATURATION, round(0.45 * float(np.median(s[is_body]))))
    return (int(band[0]), int(band[1])), int(min_s), is_body


def _rope_beside_body(small: np.ndarray, s: np.ndarray, v: np.ndarray, off: np.ndarray,
                      table_s: int, table_min_s: int, p: SegmentationParams,
                      ) -> tuple[dict[str, object], np.ndarray | None]:
    """The rope's thresholds when the body is told by its hue: the rope is the brightest
    unsaturated thing left off the table (no brightness split is needed between the two)."""
    pool = off & (s < 0.6 * table_s)
    if np.count_nonzero(pool) < 20:
        return {}, None
    rope = pool & (v >= 0.5 * np.percentile(v[pool], 99))
    core = rope & (v >= np.median(v[rope]))
    rope_rgb = small.reshape(-1, 3)[core].astype(float).mean(axis=0)
    gasket_min_v = round(0.45 * float(np.median(v[core])))
    limit = int(np.percentile(s[core], 97)) + 5
    return {"gasket_min_v": gasket_min_v,
            "gasket_max_s": int(np.clip(limit, p.gasket_max_s, 0.6 * table_min_s)),
            "channel_max_v": min(p.channel_max_v, gasket_min_v - 1)}, rope_rgb


def _cuts(values: np.ndarray, tool_in_view: bool) -> list[int]:
    """Otsu brightness cuts of the pixels off the table: dark | (grey |) white.

    A grey class of its own (the tool, a grey object) is taken when the caller says the tool
    is in view, or when the histogram has a real valley between it and the white class: a
    rope's shaded flank fades into its lit one without a valley, a grey object does not.
    """
    try:
        three = [int(c) for c in threshold_multiotsu(values, classes=3)]
    except ValueError:
        three = []
    if len(three) == 2 and (tool_in_view or _valley(values, *three)):
        dark = np.count_nonzero(values <= three[0])
        grey = np.count_nonzero((values > three[0]) & (values <= three[1]))
        # a grey class larger than the dark one is the channel body itself (a grey channel),
        # unless the caller said the tool is in view
        if tool_in_view or dark >= 0.5 * grey:
            return three
    try:
        return [int(c) for c in threshold_multiotsu(values, classes=2)]
    except ValueError:
        return []


def _valley(values: np.ndarray, low: int, high: int) -> bool:
    """Whether the histogram dips deeply at `high`, between the classes it separates."""
    hist = np.convolve(np.bincount(values, minlength=256).astype(float), np.ones(9) / 9, "same")
    middle, top = hist[low + 1:high + 1], hist[high + 1:]
    if not len(middle) or not len(top) or high - low < MIN_CLASS_GAP_V:
        return False
    dip = float(hist[max(high - 4, low + 1):high + 5].min())
    return dip < 0.2 * min(float(middle.max()), float(top.max()))


def frame_colours(frame: Frame, image: np.ndarray) -> SegmentationParams:
    """The camera's stored thresholds, else those measured on the frame (BadImage if none)."""
    if frame.camera.colours is not None:
        try:
            return SegmentationParams.model_validate(frame.camera.colours)
        except ValidationError as exc:
            first = exc.errors()[0]
            raise BadImage(f"the camera's colours: {'.'.join(map(str, first['loc']))}: "
                           f"{first['msg']}") from None
    try:
        return scene_colours(image, tool_in_view=bool(frame.in_view))
    except ValueError as exc:
        raise BadImage(str(exc)) from None
