"""Demonstrations on disk in the LeRobot dataset format v3.0, written and read with pyarrow.

Layout (LeRobot's v3.0 conventions, so the data loads in that ecosystem):

    meta/info.json                          codebase_version, fps, features, paths, totals
    meta/stats.json                         per feature: min, max, mean, std, count
    meta/tasks.parquet                      task_index -> task (one task here)
    meta/episodes/chunk-000/file-000.parquet  one row per episode (length, index range,
                                            data file, per-episode stats, seed, outcome)
    data/chunk-CCC/file-FFF.parquet         the frames; one file per episode here, so an
                                            interrupted recording loses at most one episode

Images are stored in the frames' parquet as LeRobot's `image` feature: a struct of PNG bytes
and a path, so no video codec is needed. Image stats are per channel in [0, 1], shaped
(3, 1, 1), as LeRobot computes them.
"""

from __future__ import annotations

import json
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from bt_gasket.errors import ConfigError

CODEBASE_VERSION = "v3.0"
CHUNKS_SIZE = 1000
DATA_PATH = "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet"
EPISODES_PATH = "meta/episodes/chunk-000/file-000.parquet"
IMAGE_KEY = "observation.image"
STATE_NAMES = ("x", "y", "z", "yaw", "jaw_width", "wrist_force")
ACTION_NAMES = ("x", "y", "z", "yaw", "jaw")
KEYPOINTS = 8  # gasket centreline points in the low-dimensional observation
ENV_NAMES = (*(f"gasket_{a}{i}" for i in range(KEYPOINTS) for a in "xy"),
             "channel_x", "channel_y", "channel_cos_yaw", "channel_sin_yaw")
INDEX_KEYS = ("timestamp", "frame_index", "episode_index", "index", "task_index")


def _pa() -> Any:
    """pyarrow, or a ConfigError saying how to install it."""
    try:
        import pyarrow
        import pyarrow.compute
        import pyarrow.parquet
    except ImportError:
        raise ConfigError("the demonstrations need pyarrow: pip install -e '.[learn]'") from None
    return pyarrow


def default_features(image_size: int) -> dict[str, dict[str, Any]]:
    """The features of a gasket demonstration, as meta/info.json declares them."""
    return {
        IMAGE_KEY: {"dtype": "image", "shape": [image_size, image_size, 3],
                    "names": ["height", "width", "channels"]},
        "observation.state": {"dtype": "float32", "shape": [len(STATE_NAMES)],
                              "names": list(STATE_NAMES)},
        "observation.environment_state": {"dtype": "float32", "shape": [len(ENV_NAMES)],
                                          "names": list(ENV_NAMES)},
        "action": {"dtype": "float32", "shape": [len(ACTION_NAMES)],
                   "names": list(ACTION_NAMES)},
        # DART: True where the demonstrator's command carried injected noise
        "action_perturbed": {"dtype": "bool", "shape": [1], "names": None},
        "timestamp": {"dtype": "float32", "shape": [1], "names": None},
        "frame_index": {"dtype": "int64", "shape": [1], "names": None},
        "episode_index": {"dtype": "int64", "shape": [1], "names": None},
        "index": {"dtype": "int64", "shape": [1], "names": None},
        "task_index": {"dtype": "int64", "shape": [1], "names": None},
    }


def _stats(values: np.ndarray, image: bool) -> dict[str, list[Any]]:
    """min, max, mean, std, count of one episode's feature (images per channel in [0, 1])."""
    if image:
        v = values.astype(np.float64) / 255.0
        axes: tuple[int, ...] = (0, 1, 2)
        shape: tuple[int, ...] = (3, 1, 1)
    else:
        v = values.astype(np.float64).reshape(len(values), -1)
        axes = (0,)
        shape = (v.shape[1],)
    return {"min": v.min(axis=axes).reshape(shape).tolist(),
            "max": v.max(axis=axes).reshape(shape).tolist(),
            "mean": v.mean(axis=axes).reshape(shape).tolist(),
            "std": v.std(axis=axes).reshape(shape).tolist(),
            "count": [len(values)]}


def aggregate_stats(per_episode: Sequence[Mapping[str, Mapping[str, Any]]]
                    ) -> dict[str, dict[str, list[Any]]]:
    """Whole-dataset stats from per-episode ones: pooled mean and variance, as LeRobot does."""
    out: dict[str, dict[str, list[Any]]] = {}
    if not per_episode:
        return out
    for key in per_episode[0]:
        parts = [ep[key] for ep in per_episode]
        n = np.array([p["count"][0] for p in parts], dtype=np.float64)
        means = np.array([p["mean"] for p in parts])
        var = np.array([p["std"] for p in parts]) ** 2
        w = (n / n.sum()).reshape((-1,) + (1,) * (means.ndim - 1))
        mean = (w * means).sum(axis=0)
        pooled = (w * (var + (means - mean) ** 2)).sum(axis=0)
        out[key] = {"min": np.min([p["min"] for p in parts], axis=0).tolist(),
                    "max": np.max([p["max"] for p in parts], axis=0).tolist(),
                    "mean": mean.tolist(), "std": np.sqrt(pooled).tolist(),
                    "count": [int(n.sum())]}
    return out


def encode_png(image: np.ndarray) -> bytes:
    ok, buf = cv2.imencode(".png", cv2.cvtColor(image, cv2.COLOR_RGB2BGR))
    if not ok:  # pragma: no cover - OpenCV encodes any uint8 RGB array
        raise ValueError("PNG encoding failed")
    return buf.tobytes()


def decode_png(data: bytes) -> np.ndarray:
    image = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_COLOR)
    if image is None:  # OpenCV returns None for bytes that are no image
        raise ValueError("PNG decoding failed")
    return cv2.cvtColor(image, cv2.COLOR_BGR2RGB)


@dataclass
class Episode:
    """One demonstration's frames, as arrays with one row per frame."""

    image: np.ndarray  # (T, H, W, 3) uint8
    state: np.ndarray  # (T, 6)
    environment_state: np.ndarray  # (T, 20)
    action: np.ndarray  # (T, 5)
    perturbed: np.ndarray  # (T,) bool

    def __len__(self) -> int:
        return len(self.action)

    def columns(self) -> dict[str, np.ndarray]:
        return {IMAGE_KEY: self.image, "observation.state": self.state,
                "observation.environment_state": self.environment_state,
                "action": self.action, "action_perturbed": self.perturbed}


class DatasetWriter:
    """Appends episodes to a LeRobot v3.0 dataset folder; reopening it resumes where it was."""

    def __init__(self, root: str | Path, *, fps: float, image_size: int, task: str,
                 robot_type: str = "bt_gasket_twin") -> None:
        self.root = Path(root)
        self.fps = fps
        self.image_size = image_size
        self.task = task
        self.robot_type = robot_type
        self.features = default_features(image_size)
        self.episodes: list[dict[str, Any]] = []
        info = self.root / "meta" / "info.json"
        if info.exists():
            old = json.loads(info.read_text())
            shape = old["features"][IMAGE_KEY]["shape"]
            if old["fps"] != fps or shape[0] != image_size:
                raise ConfigError(f"{self.root} holds demonstrations at {old['fps']} Hz and "
                                  f"{shape[0]} px, not {fps} Hz and {image_size} px: use "
                                  "another --out or the same settings")
            self.episodes = read_episodes(self.root)

    @property
    def total_frames(self) -> int:
        return sum(int(e["length"]) for e in self.episodes)

    def add(self, episode: Episode, **extra: Any) -> int:
        """Write one episode's frames, then the metadata; returns its episode index."""
        pa = _pa()
        if len(episode) == 0:
            raise ValueError("an episode needs at least one frame")
        index = len(self.episodes)
        start = self.total_frames
        t = len(episode)
        chunk, file = divmod(index, CHUNKS_SIZE)
        rel = DATA_PATH.format(chunk_index=chunk, file_index=file)
        path = self.root / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        image_type = pa.struct([("bytes", pa.binary()), ("path", pa.string())])
        images = [{"bytes": encode_png(img), "path": f"frame-{start + i:09d}.png"}
                  for i, img in enumerate(episode.image)]

        def vectors(a: np.ndarray) -> Any:
            return pa.array(list(np.asarray(a, np.float32)), type=pa.list_(pa.float32()))

        table = pa.table({
            IMAGE_KEY: pa.array(images, type=image_type),
            "observation.state": vectors(episode.state),
            "observation.environment_state": vectors(episode.environment_state),
            "action": vectors(episode.action),
            "action_perturbed": pa.array(np.asarray(episode.perturbed, bool)),
            "timestamp": pa.array(np.arange(t, dtype=np.float32) / np.float32(self.fps)),
            "frame_index": pa.array(np.arange(t, dtype=np.int64)),
            "episode_index": pa.array(np.full(t, index, dtype=np.int64)),
            "index": pa.array(np.arange(start, start + t, dtype=np.int64)),
            "task_index": pa.array(np.zeros(t, dtype=np.int64)),
        })
        tmp = path.with_suffix(".parquet.tmp")
        pa.parquet.write_table(table, tmp)
        tmp.replace(path)
        stats = {k: _stats(v, k == IMAGE_KEY) for k, v in episode.columns().items()}
        row: dict[str, Any] = {
            "episode_index": index, "tasks": [self.task], "length": t,
            "data/chunk_index": chunk, "data/file_index": file,
            "dataset_from_index": start, "dataset_to_index": start + t,
            "stats": json.dumps(stats), **extra,
        }
        self.episodes.append(row)
        self._write_meta()
        return index

    def _write_meta(self) -> None:
        pa = _pa()
        meta = self.root / "meta"
        (meta / "episodes" / "chunk-000").mkdir(parents=True, exist_ok=True)
        pa.parquet.write_table(pa.Table.from_pylist(self.episodes), self.root / EPISODES_PATH)
        pa.parquet.write_table(pa.table({"task_index": [0], "task": [self.task]}),
                               meta / "tasks.parquet")
        per_episode = [json.loads(e["stats"]) for e in self.episodes]
        (meta / "stats.json").write_text(json.dumps(aggregate_stats(per_episode), indent=2))
        n = len(self.episodes)
        info = {
            "codebase_version": CODEBASE_VERSION, "robot_type": self.robot_type,
            "total_episodes": n, "total_frames": self.total_frames, "total_tasks": 1,
            "chunks_size": CHUNKS_SIZE, "data_files_size_in_mb": 100,
            "video_files_size_in_mb": 500, "fps": self.fps, "splits": {"train": f"0:{n}"},
            "data_path": DATA_PATH, "video_path": None, "features": self.features,
        }
        tmp = meta / "info.json.tmp"
        tmp.write_text(json.dumps(info, indent=2))
        tmp.replace(meta / "info.json")


def read_info(root: str | Path) -> dict[str, Any]:
    path = Path(root) / "meta" / "info.json"
    if not path.is_file():
        raise ConfigError(f"{root}: not a LeRobot dataset (no meta/info.json)")
    info: dict[str, Any] = json.loads(path.read_text())
    if info.get("codebase_version") != CODEBASE_VERSION:
        raise ConfigError(f"{root}: dataset version {info.get('codebase_version')!r}, "
                          f"expected {CODEBASE_VERSION}")
    return info


def read_episodes(root: str | Path) -> list[dict[str, Any]]:
    path = Path(root) / EPISODES_PATH
    if not path.is_file():
        return []
    return list(_pa().parquet.read_table(path).to_pylist())


def read_stats(root: str | Path) -> dict[str, dict[str, np.ndarray]]:
    raw = json.loads((Path(root) / "meta" / "stats.json").read_text())
    return {k: {s: np.asarray(v) for s, v in d.items()} for k, d in raw.items()}


def iter_episodes(root: str | Path, images: bool = True) -> Iterator[Episode]:
    """Each episode's frames back as arrays (images decoded unless images=False)."""
    pa = _pa()
    info = read_info(root)
    for row in read_episodes(root):
        rel = info["data_path"].format(chunk_index=row["data/chunk_index"],
                                       file_index=row["data/file_index"])
        table = pa.parquet.read_table(Path(root) / rel)
        table = table.filter(pa.compute.equal(table["episode_index"], row["episode_index"]))

        def column(name: str, t: Any = table) -> np.ndarray:
            return np.array(t[name].to_pylist(), dtype=np.float32)

        n = table.num_rows
        size = info["features"][IMAGE_KEY]["shape"]
        image = (np.stack([decode_png(d["bytes"]) for d in table[IMAGE_KEY].to_pylist()])
                 if images else np.zeros((n, *size), np.uint8))
        yield Episode(image=image, state=column("observation.state"),
                      environment_state=column("observation.environment_state"),
                      action=column("action"),
                      perturbed=np.asarray(table["action_perturbed"].to_pylist(), bool))
