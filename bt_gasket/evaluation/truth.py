"""Scoring from ground truth: the paper's outcome measures of (gasket vertices, ChannelDef, Pose2D).

* alignment: the share of gasket length whose centreline lies over the channel in top view,
  within half the inner width of the channel centreline;
* insertion: the share that is aligned and inside the groove, its top no higher than the rim
  plus INSERTION_TOLERANCE;
* coverage (beyond the paper): the share of channel length that holds inserted gasket, since
  the task is to fill the whole channel and a gasket bunched in half of it is not done;
* the paper's four bins, 0-25, 25-50, 50-75 and 75-100 % (Table 1).

Shares of length are taken over points resampled evenly along the polyline, so a coarse or
uneven vertex spacing does not weight some stretches more than others.

A backend that knows the true state (the twin) MAY offer `truth()`, returning an object of the
`Truth` protocol; `score(backend.truth())` is then its Outcome. Skills never read it.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Annotated, Protocol, runtime_checkable

import numpy as np
from pydantic import AfterValidator

from bt_gasket.geometry.channels import ChannelDef, GasketSpec, Pose2D
from bt_gasket.geometry.paths import resample

__all__ = [
    "BINS",
    "INSERTION_TOLERANCE",
    "SAMPLES",
    "Outcome",
    "Truth",
    "aligned_mask",
    "alignment",
    "coverage",
    "inserted_mask",
    "insertion",
    "lateral_offsets",
    "outcome",
    "percent_bin",
    "score",
]

INSERTION_TOLERANCE = 0.001  # m above the rim that still counts as inside the groove
SAMPLES = 400
BINS = ("0-25", "25-50", "50-75", "75-100")


@dataclass(frozen=True)
class Outcome:
    """The measures of one final state, as fractions in [0, 1], and the paper's bins."""

    alignment: float
    insertion: float
    coverage: float
    alignment_bin: str
    insertion_bin: str

    def as_dict(self) -> dict[str, float | str]:
        return asdict(self)


def percent_bin(fraction: float) -> str:
    """The paper's bin of a fraction: [0, .25) -> "0-25", ..., [.75, 1] -> "75-100"."""
    return BINS[min(int(np.clip(fraction, 0.0, 1.0) * 4), 3)]


def bin_label(fraction: float | None) -> str | None:
    """The paper's quartile bin of a share: [0, .25), [.25, .5), [.5, .75), [.75, 1].

    The one place trials and tables bin a value (the paper's bins, percent_bin).
    """
    if fraction is None:
        return None
    if not math.isfinite(fraction):
        raise ValueError(f"cannot bin {fraction}")
    return percent_bin(fraction)


def _share(value: float | None) -> float | None:
    if value is not None and not (math.isfinite(value) and 0.0 <= value <= 1.0):
        raise ValueError(f"{value} is not a share in [0, 1]")
    return value


Share = Annotated[float | None, AfterValidator(_share)]


def lateral_offsets(points_xy: np.ndarray, channel: ChannelDef, pose: Pose2D) -> np.ndarray:
    """Distance in top view from each point to the channel centreline (N,)."""
    local = pose.inverse_apply(np.asarray(points_xy, dtype=float)[:, :2])
    line = channel.polyline()
    a, b = line[:-1], line[1:]
    ab = b - a
    rel = local[:, None, :] - a[None]
    t = np.clip(np.einsum("nmk,mk->nm", rel, ab) / np.einsum("mk,mk->m", ab, ab), 0.0, 1.0)
    closest = a[None] + t[..., None] * ab[None]
    return np.linalg.norm(local[:, None, :] - closest, axis=2).min(axis=1)


def aligned_mask(points: np.ndarray, channel: ChannelDef, pose: Pose2D) -> np.ndarray:
    return lateral_offsets(points, channel, pose) <= channel.inner_width / 2


def inserted_mask(points: np.ndarray, channel: ChannelDef, pose: Pose2D,
                  gasket_radius: float = GasketSpec().diameter / 2,
                  tolerance: float = INSERTION_TOLERANCE) -> np.ndarray:
    pts = np.asarray(points, dtype=float)
    top = pts[:, 2] + gasket_radius
    return aligned_mask(pts, channel, pose) & (top <= channel.height + tolerance)


def alignment(vertices: np.ndarray, channel: ChannelDef, pose: Pose2D) -> float:
    """Share of gasket length lying over the channel groove in top view."""
    pts = resample(vertices, SAMPLES)
    return float(np.mean(aligned_mask(pts, channel, pose)))


def insertion(vertices: np.ndarray, channel: ChannelDef, pose: Pose2D,
              gasket_radius: float = GasketSpec().diameter / 2,
              tolerance: float = INSERTION_TOLERANCE) -> float:
    """Share of gasket length that is aligned and no higher than the rim plus tolerance."""
    pts = resample(vertices, SAMPLES)
    return float(np.mean(inserted_mask(pts, channel, pose, gasket_radius, tolerance)))


def coverage(vertices: np.ndarray, channel: ChannelDef, pose: Pose2D,
             gasket_radius: float = GasketSpec().diameter / 2,
             tolerance: float = INSERTION_TOLERANCE) -> float:
    """Share of channel length with inserted gasket within one groove width of it."""
    pts = resample(vertices, SAMPLES)
    held = pts[inserted_mask(pts, channel, pose, gasket_radius, tolerance)][:, :2]
    if len(held) == 0:
        return 0.0
    line = resample(channel.vertices, SAMPLES, closed=channel.closed)
    line_world = pose.apply(line)
    d = np.linalg.norm(line_world[:, None, :] - held[None, :, :], axis=2).min(axis=1)
    return float(np.mean(d <= channel.inner_width))


def outcome(vertices: np.ndarray, channel: ChannelDef, pose: Pose2D,
            gasket_radius: float = GasketSpec().diameter / 2,
            tolerance: float = INSERTION_TOLERANCE) -> Outcome:
    """All three measures and the two bins of the paper's Table 1."""
    a = alignment(vertices, channel, pose)
    i = insertion(vertices, channel, pose, gasket_radius, tolerance)
    c = coverage(vertices, channel, pose, gasket_radius, tolerance)
    return Outcome(a, i, c, percent_bin(a), percent_bin(i))


@runtime_checkable
class Truth(Protocol):
    """What a backend's optional `truth()` returns: the true final state (read-only
    properties, so a frozen dataclass such as the twin's Truth conforms)."""

    @property
    def vertices(self) -> np.ndarray: ...  # (N,3) gasket vertices, world metres

    @property
    def channel(self) -> ChannelDef: ...

    @property
    def pose(self) -> Pose2D: ...

    @property
    def rope_radius(self) -> float: ...  # m


def score(truth: Truth) -> Outcome:
    """The Outcome of a true state (the paper's measures from ground truth)."""
    return outcome(truth.vertices, truth.channel, truth.pose, truth.rope_radius)


def judge(backend: object) -> dict[str, object]:
    """What a run reports of a backend: its own summary() and, where it knows the true state
    (the twin's optional truth()), the outcome scored from it. Backends never score
    themselves, so every caller (run, trials, benches) scores the same way here."""
    summary = getattr(backend, "summary", None)
    out: dict[str, object] = dict(summary()) if callable(summary) else {}
    truth = getattr(backend, "truth", None)
    if callable(truth):
        out.update(score(truth()).as_dict())
    return out
