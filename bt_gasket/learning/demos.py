"""Recording demonstrations: a tree (Binary+) runs on the twin while an observer samples it.

The recorder is an executive observer: after each tick it takes a sample whenever another
1/rate s of backend time has passed, so demonstrations have a fixed control rate whatever the
tick period. Action t is the twin's set-point at sample t + 1 (where the tool is to be one
control period later), so a policy that servos to it reproduces the motion.

Noise injection as in DART (Laskey et al., CoRL 2017): the demonstrator's MoveTo targets are
offset at random with probability `noise.p`, so the tree's re-perception and recovery put
corrections into the data. The frames recorded while a perturbed motion runs are flagged
(`action_perturbed`): their labels carry the noise, and training leaves them out of the loss.
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import py_trees

from bt_gasket import blackboard as bb
from bt_gasket.backends.base import Motion, MotionHandle, MoveTo, Pose
from bt_gasket.learning import observation as obs
from bt_gasket.learning.dataset import DatasetWriter, Episode

TASK = "insert the rope gasket into the channel"
ATTEMPTS = "attempts.jsonl"  # every demonstration tried, kept or not: what resume reads


@dataclass(frozen=True)
class Noise:
    """DART-style perturbation of the demonstrator's MoveTo targets."""

    p: float = 0.2  # share of MoveTo motions perturbed
    xy: float = 0.004  # m, standard deviation in x and in y
    yaw: float = math.radians(4.0)  # rad


class NoisyBackend:
    """The backend, with some MoveTo targets offset (DART); everything else passes through."""

    def __init__(self, backend: Any, noise: Noise, rng: np.random.Generator) -> None:
        self._backend = backend
        self.noise = noise
        self.rng = rng
        self._perturbed: MotionHandle | None = None
        self.perturbed_motions = 0

    def __getattr__(self, name: str) -> Any:
        return getattr(self._backend, name)

    def start(self, motion: Motion) -> MotionHandle:
        n = self.noise
        noisy = False
        if isinstance(motion, MoveTo) and n.p > 0 and self.rng.random() < n.p:
            noisy = True
            p = motion.pose
            dx, dy = self.rng.normal(0.0, n.xy, 2)
            motion = MoveTo(Pose(p.x + dx, p.y + dy, p.z, p.yaw + self.rng.normal(0.0, n.yaw)),
                            motion.speed)
        handle: MotionHandle = self._backend.start(motion)  # the wrapped Backend's start
        self._perturbed = handle if noisy else None
        self.perturbed_motions += noisy
        return handle

    @property
    def perturbed_now(self) -> bool:
        h = self._perturbed
        return h is not None and h.poll()[0].name == "RUNNING"


class DemoRecorder:
    """An executive observer sampling observation and set-point at a fixed rate."""

    def __init__(self, backend: NoisyBackend | Any, rate: float = obs.RATE_HZ,
                 image_size: int = obs.IMAGE_SIZE) -> None:
        self.backend = backend
        self.period = 1.0 / rate
        self.image_size = image_size
        self.rows: list[dict[str, Any]] = []
        self.next_time = 0.0

    def start(self, root: Any, nodes: Sequence[Any]) -> None:
        self.rows = []
        self.next_time = 0.0

    def tick(self, frame: Any) -> None:
        if frame.halted or frame.time + 1e-9 < self.next_time:
            return
        self.next_time += self.period
        storage = py_trees.blackboard.Blackboard.storage
        b = self.backend
        self.rows.append({
            "image": obs.overhead_image(b, self.image_size),
            "state": obs.proprio(b),
            "env": obs.environment_state(storage.get(bb.CHANNEL), storage.get(bb.GASKET)),
            "setpoint": obs.commanded_action(b),
            "perturbed": bool(getattr(b, "perturbed_now", False)),
        })

    def end(self, result: Any) -> None:
        pass

    def episode(self) -> Episode:
        """The samples as an Episode: action t is the set-point of sample t + 1."""
        rows = self.rows
        env = np.stack([r["env"] for r in rows])
        seen = np.flatnonzero(np.abs(env).sum(axis=1) > 0)
        if len(seen):  # before the first look, the first estimate stands in
            env[: seen[0]] = env[seen[0]]
        setpoints = np.stack([r["setpoint"] for r in rows])
        action = np.concatenate([setpoints[1:], setpoints[-1:]])
        perturbed = np.array([r["perturbed"] for r in rows])
        return Episode(image=np.stack([r["image"] for r in rows]),
                       state=np.stack([r["state"] for r in rows]), environment_state=env,
                       action=action,
                       perturbed=perturbed | np.concatenate([perturbed[1:], perturbed[-1:]]))


@dataclass(frozen=True)
class DemoSettings:
    tree: str
    channel: str = "straight"
    pose: str = "fixed"  # fixed: the paper's one 0-degree pose; random: yaw within +-45 deg
    min_insertion: float = 0.75
    rate: float = obs.RATE_HZ
    image_size: int = obs.IMAGE_SIZE
    time_limit: float = 600.0
    period: float = 0.02
    noise: Noise = Noise()


def fixed_pose() -> tuple[float, float, float]:
    """The fixed pose of the paper's protocol: centred in the reachable area, yaw 0."""
    from bt_gasket.geometry.workspace import REACHABLE

    cx, cy = REACHABLE.centre
    return (float(cx), float(cy), 0.0)


def record_one(settings: DemoSettings, seed: int) -> tuple[Episode | None, dict[str, Any]]:
    """Run the demonstrator once; its episode and what to log about it."""
    from bt_gasket.backends import MujocoConfig, make_backend
    from bt_gasket.backends.mujoco.backend import MujocoBackend
    from bt_gasket.evaluation.truth import score
    from bt_gasket.executive import run_tree
    from bt_gasket.tree import load_tree

    pose = fixed_pose() if settings.pose == "fixed" else None
    twin = make_backend(MujocoConfig(channel=settings.channel, seed=seed, channel_pose=pose))
    assert isinstance(twin, MujocoBackend)  # a MujocoConfig builds the twin, with its truth
    try:
        noisy = NoisyBackend(twin, settings.noise, np.random.default_rng([seed, 15]))
        recorder = DemoRecorder(noisy, settings.rate, settings.image_size)
        result = run_tree(load_tree(settings.tree), noisy, period=settings.period,
                          time_limit=settings.time_limit, view=recorder)
        outcome = score(twin.truth())
        info = {"seed": seed, "status": result.status, "insertion": outcome.insertion,
                "alignment": outcome.alignment, "frames": len(recorder.rows),
                "backend_time": result.backend_time, "wall_time": result.wall_time,
                "perturbed_motions": noisy.perturbed_motions,
                "channel_pose": list(dataclasses.astuple(twin.channel_pose))}
        return (recorder.episode() if len(recorder.rows) > 1 else None), info
    finally:
        twin.close()


def record(settings: DemoSettings, out: str | Path, n: int, first_seed: int = 0,
           max_attempts: int | None = None,
           listener: Callable[[str, dict[str, Any]], None] | None = None) -> dict[str, int]:
    """Record until n episodes are kept; rerunning resumes (seeds already tried are skipped)."""
    root = Path(out)
    writer = DatasetWriter(root, fps=settings.rate, image_size=settings.image_size, task=TASK)
    log = root / ATTEMPTS
    tried: dict[int, dict[str, Any]] = {}
    if log.exists():
        for line in log.read_text().splitlines():
            if line.strip():
                rec = json.loads(line)
                tried[int(rec["seed"])] = rec
    kept = len(writer.episodes)
    limit = max_attempts if max_attempts is not None else 4 * n
    seed = first_seed
    attempts = sum(1 for s in tried if s >= first_seed)
    notify = listener or (lambda event, payload: None)
    notify("plan", {"kept": kept, "wanted": n, "tried": attempts})
    while kept < n and attempts < limit:
        if seed in tried:
            seed += 1
            continue
        episode, info = record_one(settings, seed)
        info["kept"] = episode is not None and info["insertion"] >= settings.min_insertion
        if episode is not None and info["kept"]:
            writer.add(episode, seed=seed, insertion=float(info["insertion"]),
                       status=str(info["status"]))
            kept += 1
        root.mkdir(parents=True, exist_ok=True)
        with log.open("a") as f:
            f.write(json.dumps(info) + "\n")
        attempts += 1
        seed += 1
        notify("episode", info)
    return {"kept": kept, "attempts": attempts, "frames": writer.total_frames}
