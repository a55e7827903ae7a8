"""Pixel classes of an overhead image: green table, white gasket, dark channel, anything else.

Two ways to the channel mask, both from the authors' code: HSV colour thresholds (what their
final code ran) and the paper's edge path (grey threshold, Canny, dilate, filled contours).
`bt-gasket bench perception` measures both; HSV is the default because it measured better.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import cv2
import numpy as np
from pydantic import BaseModel, ConfigDict, field_validator

from bt_gasket.geometry.camera import CameraModel
from bt_gasket.perception.errors import BadImage

Method = Literal["hsv", "edges"]


class SegmentationParams(BaseModel):
    """Thresholds in OpenCV's HSV (H 0-180, S and V 0-255); defaults suit the twin and the cell."""

    model_config = ConfigDict(extra="forbid")

    blur: int = 5  # Gaussian kernel, as the paper
    table_hue: tuple[int, int] = (35, 95)  # authors: 35-113 with S >= 95, V >= 92
    table_min_s: int = 70
    table_min_v: int = 40
    gasket_max_s: int = 16  # white: nearly unsaturated (rope S <= 7; the grey gripper has 22)
    gasket_min_v: int = 110
    channel_max_v: int = 95  # black body: dark whatever its (unreliable) hue
    # a coloured (saturated) body: its hue band (lo > hi wraps through red at 0/180) and its
    # minimum saturation; None: the body is dark or grey, told by brightness alone
    channel_hue: tuple[int, int] | None = None
    channel_min_s: int = 45
    # R, G, B gains applied before the thresholds: a warm camera's white rope made white again
    # (measured on the rope by calibrate-colours; 1, 1, 1 leaves the image as it is)
    white_balance: tuple[float, float, float] = (1.0, 1.0, 1.0)
    # edge path (the paper's): grey threshold, Canny hysteresis pair, dilation
    edge_gray_max: int = 70
    canny: tuple[int, int] = (100, 255)
    edge_dilate: int = 3

    @field_validator("white_balance")
    @classmethod
    def _gains(cls, value: tuple[float, float, float]) -> tuple[float, float, float]:
        if not all(0.25 <= g <= 4.0 for g in value):
            raise ValueError(f"white_balance gains must lie in 0.25-4, got {value}")
        return value

    @field_validator("channel_hue")
    @classmethod
    def _hue(cls, value: tuple[int, int] | None) -> tuple[int, int] | None:
        if value is not None and not all(0 <= h <= 180 for h in value):
            raise ValueError(f"channel_hue must lie in OpenCV's 0-180, got {value}")
        return value

    @field_validator("blur")
    @classmethod
    def _odd(cls, value: int) -> int:
        if value < 1 or value % 2 == 0:
            raise ValueError(f"blur must be an odd kernel size >= 1, got {value}")
        return value


@dataclass
class Segmentation:
    """Boolean masks of one image; `other` is neither table, gasket nor channel (occluders)."""

    table: np.ndarray
    gasket: np.ndarray
    channel: np.ndarray
    other: np.ndarray

    @property
    def known(self) -> np.ndarray:
        """Pixels that are surely channel or surely not: the table and the channel."""
        return self.table | self.channel


def check_image(image: object, camera: CameraModel | None = None) -> np.ndarray:
    """The image as HxWx3 uint8 of the camera's size, or a BadImage error saying what it is."""
    arr = np.asarray(image)
    if arr.ndim != 3 or arr.shape[2] != 3 or arr.dtype != np.uint8:
        raise BadImage(f"expected an RGB uint8 image HxWx3, got {arr.dtype} {arr.shape}")
    if arr.shape[0] < 32 or arr.shape[1] < 32:
        raise BadImage(f"image {arr.shape[1]}x{arr.shape[0]} px is too small to perceive")
    if camera is not None and (arr.shape[1], arr.shape[0]) != (camera.width, camera.height):
        raise BadImage(f"image is {arr.shape[1]}x{arr.shape[0]} px but its camera model is "
                       f"{camera.width}x{camera.height}")
    return arr


def smooth(image: np.ndarray, params: SegmentationParams | None = None) -> np.ndarray:
    """Gaussian smoothing (5x5 in the paper) against sensor noise."""
    k = (params or SegmentationParams()).blur
    return cv2.GaussianBlur(image, (k, k), 0) if k > 1 else image


def segment(image: np.ndarray, method: Method = "hsv",
            params: SegmentationParams | None = None) -> Segmentation:
    """Classify every pixel of a smoothed RGB image."""
    p = params or SegmentationParams()
    image = balance(image, p.white_balance)
    hsv = cv2.cvtColor(image, cv2.COLOR_RGB2HSV)
    h, s, v = hsv[..., 0], hsv[..., 1], hsv[..., 2]
    table = (h >= p.table_hue[0]) & (h <= p.table_hue[1]) & (s >= p.table_min_s) & (
        v >= p.table_min_v)
    gasket = (s <= p.gasket_max_s) & (v >= p.gasket_min_v) & ~table
    if method == "hsv":
        channel = ((v <= p.channel_max_v) | coloured(h, s, p)) & ~table & ~gasket
    elif method == "edges":
        channel = edge_mask(image, p) & ~gasket
    else:
        raise ValueError(f"unknown segmentation method {method!r}; expected 'hsv' or 'edges'")
    other = ~(table | gasket | channel)
    return Segmentation(table=table, gasket=gasket, channel=channel, other=other)


def coloured(h: np.ndarray, s: np.ndarray, p: SegmentationParams) -> np.ndarray:
    """Pixels of a coloured channel body's hue and saturation (none when it has no hue)."""
    if p.channel_hue is None:
        return np.zeros(h.shape, bool)
    lo, hi = p.channel_hue
    band = (h >= lo) & (h <= hi) if lo <= hi else (h >= lo) | (h <= hi)
    return band & (s >= p.channel_min_s)


def balance(image: np.ndarray, gains: tuple[float, float, float]) -> np.ndarray:
    """The RGB image with each channel scaled by its gain (unchanged for unit gains)."""
    if all(g == 1.0 for g in gains):
        return image
    out = image.astype(np.float32) * np.asarray(gains, np.float32)
    return np.clip(out, 0, 255).astype(np.uint8)


def edge_mask(image: np.ndarray, params: SegmentationParams | None = None) -> np.ndarray:
    """The paper's path: grey threshold (inverted), Canny, dilation, filled external contours."""
    p = params or SegmentationParams()
    gray = cv2.cvtColor(image, cv2.COLOR_RGB2GRAY)
    _, dark = cv2.threshold(gray, p.edge_gray_max, 255, cv2.THRESH_BINARY_INV)
    edges = cv2.Canny(dark, p.canny[0], p.canny[1])
    if p.edge_dilate > 1:
        edges = cv2.dilate(edges, np.ones((p.edge_dilate, p.edge_dilate), np.uint8))
    contours, _ = cv2.findContours(edges, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    filled = np.zeros_like(gray)
    cv2.drawContours(filled, contours, -1, 255, thickness=cv2.FILLED)
    # the dilated edge band spreads outward by half its width; take it back
    if p.edge_dilate > 1:
        filled = cv2.erode(filled, np.ones((p.edge_dilate, p.edge_dilate), np.uint8))
    return filled > 0
