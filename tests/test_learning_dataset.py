"""The demonstrations' LeRobot v3.0 dataset: written, read back by plain pyarrow and by our
reader, its schema, its aggregated stats, resuming; and `bt-gasket demos` on the twin."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

pa = pytest.importorskip("pyarrow")
import pyarrow.parquet as pq  # noqa: E402

from bt_gasket.cli import main  # noqa: E402
from bt_gasket.errors import ConfigError  # noqa: E402
from bt_gasket.geometry.workspace import HOME  # noqa: E402
from bt_gasket.learning.dataset import (  # noqa: E402
    ACTION_NAMES,
    ENV_NAMES,
    IMAGE_KEY,
    STATE_NAMES,
    DatasetWriter,
    Episode,
    iter_episodes,
    read_episodes,
    read_info,
    read_stats,
)

TREE = str(Path(__file__).resolve().parents[1] / "trees" / "binary_plus.yaml")


def synthetic_episode(rng: np.random.Generator, t: int, size: int = 16) -> Episode:
    return Episode(
        image=rng.integers(0, 256, (t, size, size, 3), dtype=np.uint8),
        state=rng.normal(size=(t, len(STATE_NAMES))).astype(np.float32),
        environment_state=rng.normal(size=(t, len(ENV_NAMES))).astype(np.float32),
        action=rng.normal(size=(t, len(ACTION_NAMES))).astype(np.float32),
        perturbed=rng.random(t) < 0.3,
    )


def test_round_trip_schema_and_stats(tmp_path: Path) -> None:
    rng = np.random.default_rng(0)
    episodes = [synthetic_episode(rng, t) for t in (7, 12)]
    writer = DatasetWriter(tmp_path, fps=10.0, image_size=16, task="insert")
    assert [writer.add(e, seed=s) for s, e in enumerate(episodes)] == [0, 1]

    info = read_info(tmp_path)
    assert info["codebase_version"] == "v3.0"
    assert (info["total_episodes"], info["total_frames"], info["fps"]) == (2, 19, 10.0)
    assert info["features"][IMAGE_KEY] == {"dtype": "image", "shape": [16, 16, 3],
                                           "names": ["height", "width", "channels"]}
    assert info["features"]["action"]["names"] == list(ACTION_NAMES)

    # Any parquet reader sees LeRobot's columns; the frames' global index runs on.
    second = tmp_path / info["data_path"].format(chunk_index=0, file_index=1)
    table = pq.read_table(second)
    for key in (*info["features"],):
        assert key in table.column_names
    assert table.schema.field(IMAGE_KEY).type == pa.struct([("bytes", pa.binary()),
                                                            ("path", pa.string())])
    assert table["index"].to_pylist() == list(range(7, 19))
    assert set(table["episode_index"].to_pylist()) == {1}
    rows = read_episodes(tmp_path)
    assert [(r["dataset_from_index"], r["dataset_to_index"], r["seed"]) for r in rows] == \
        [(0, 7, 0), (7, 19, 1)]
    assert pq.read_table(tmp_path / "meta" / "tasks.parquet").to_pylist() == \
        [{"task_index": 0, "task": "insert"}]

    back = list(iter_episodes(tmp_path))
    for original, read in zip(episodes, back, strict=True):
        np.testing.assert_array_equal(read.image, original.image)  # PNG is lossless
        np.testing.assert_allclose(read.action, original.action)
        np.testing.assert_array_equal(read.perturbed, original.perturbed)

    stats = read_stats(tmp_path)
    actions = np.concatenate([e.action for e in episodes]).astype(np.float64)
    np.testing.assert_allclose(stats["action"]["mean"], actions.mean(axis=0), atol=1e-6)
    np.testing.assert_allclose(stats["action"]["std"], actions.std(axis=0), atol=1e-6)
    np.testing.assert_allclose(stats["action"]["min"], actions.min(axis=0), atol=1e-6)
    pixels = np.concatenate([e.image for e in episodes]).astype(np.float64) / 255
    assert np.shape(stats[IMAGE_KEY]["mean"]) == (3, 1, 1)
    np.testing.assert_allclose(np.ravel(stats[IMAGE_KEY]["mean"]), pixels.mean(axis=(0, 1, 2)))
    assert stats["action"]["count"][0] == 19


def test_reopening_resumes_and_refuses_other_settings(tmp_path: Path) -> None:
    rng = np.random.default_rng(1)
    DatasetWriter(tmp_path, fps=10.0, image_size=16, task="t").add(synthetic_episode(rng, 5))
    again = DatasetWriter(tmp_path, fps=10.0, image_size=16, task="t")
    assert again.add(synthetic_episode(rng, 3)) == 1
    assert read_info(tmp_path)["total_frames"] == 8
    with pytest.raises(ConfigError, match="another --out"):
        DatasetWriter(tmp_path, fps=5.0, image_size=16, task="t")
    with pytest.raises(ConfigError, match="not a LeRobot dataset"):
        read_info(tmp_path / "nothing")


@pytest.mark.twin
def test_demos_command_records_the_demonstrator_at_ten_hz_and_resumes(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "demos"
    argv = ["demos", TREE, "-n", "1", "--time-limit", "3",
            "--min-insertion", "0", "--out", str(out), "--quiet"]
    assert main(argv) == 0
    info = read_info(out)
    assert info["total_episodes"] == 1
    assert 29 <= info["total_frames"] <= 32  # 3 s of backend time at 10 Hz
    (episode,) = iter_episodes(out)
    assert episode.image.shape[1:] == (96, 96, 3)
    # The tree starts at home: the first samples show the tool there, commanded to stay.
    np.testing.assert_allclose(episode.state[0, :3], HOME.position, atol=2e-3)
    np.testing.assert_allclose(episode.action[0, :3], HOME.position, atol=2e-3)
    assert np.abs(episode.environment_state).sum(axis=1).min() > 0  # the first look's estimate
    assert main(argv) == 0  # resumed: nothing more to record
    assert read_info(out)["total_episodes"] == 1
    attempts = [json.loads(line) for line in (out / "attempts.jsonl").read_text().splitlines()]
    assert [(a["seed"], a["kept"]) for a in attempts] == [(0, True)]

    strict = ["demos", TREE, "-n", "1", "--time-limit", "2",
              "--max-attempts", "1", "--out", str(tmp_path / "strict"), "--quiet"]
    assert main(strict) == 1  # 2 s cannot insert 75 %: the trial is dropped
    assert not (tmp_path / "strict" / "meta" / "info.json").exists()
    assert "0 demonstration(s) kept of 1 tried" in capsys.readouterr().out


@pytest.mark.parametrize("flags, message", [
    (["--min-insertion", "2"], "--min-insertion 2"),
    (["-n", "0"], "-n 0"),
    (["--image-size", "4"], "--image-size 4"),
])
def test_demos_refuses_bad_settings_in_one_line(flags: list[str], message: str,
                                                 capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["demos", TREE, *flags]) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1


def test_dart_noise_offsets_some_move_targets_and_flags_them_while_they_run() -> None:
    from bt_gasket.backends.base import Home, MoveTo, Pose
    from bt_gasket.backends.fake import FakeBackend
    from bt_gasket.learning.demos import Noise, NoisyBackend

    fake = FakeBackend(motion_time=0.5)
    noisy = NoisyBackend(fake, Noise(p=1.0, xy=0.004), np.random.default_rng(0))
    target = Pose(0.1, 0.0, 0.05, 0.0)
    noisy.start(MoveTo(target))
    sent = fake.started[-1].pose
    assert 0 < np.hypot(sent.x - target.x, sent.y - target.y) < 0.02 and sent.z == target.z
    assert noisy.perturbed_now
    fake.advance(0.6)
    assert not noisy.perturbed_now  # the perturbed motion is over
    noisy.start(Home())
    assert fake.started[-1] == Home() and not noisy.perturbed_now
    clean = NoisyBackend(fake, Noise(p=0.0), np.random.default_rng(0))
    clean.start(MoveTo(target))
    assert fake.started[-1].pose == target and clean.perturbed_motions == 0
