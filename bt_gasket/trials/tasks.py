"""What one trial is: its tree (and snapshot), channel, seed, settings and their fingerprint.

A trial is one tree on one channel from one seed: the backend draws the scene from the seed
(channel pose anywhere reachable with yaw within +-45 degrees, gasket dropped over the top or
bottom half) and the executive ticks the tree until it ends or the time limit (10 min of backend
time, as in the paper). A task is the picklable description a worker needs; its fingerprint
hashes everything the outcome depends on, so a resumed batch knows which records still hold.
"""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import yaml

from bt_gasket.errors import ConfigError
from bt_gasket.trials.records import write_atomic

PAPER_TIME_LIMIT = 600.0


@dataclass(frozen=True)
class TrialTask:
    """What a worker needs to run one trial (picklable, no open resources)."""

    tree_path: str
    tree: str
    channel: str
    seed: int
    time_limit: float = PAPER_TIME_LIMIT
    period: float = 0.02
    backend: str = "mujoco"
    backend_options: dict[str, Any] = field(default_factory=dict)
    fingerprint: str = ""
    save_images: bool = True
    tick_log: bool = False
    run_path: str = ""  # the snapshot of the tree files the worker loads (set by run_batch)
    code_version: str = ""  # the checkout the batch started from (recorded, not fingerprinted)

    @property
    def key(self) -> str:
        return trial_key(self.tree, self.channel, self.seed)


def trial_key(tree: str, channel: str, seed: int) -> str:
    return f"{tree}/{channel}/{seed}"


def tree_name(path: str | os.PathLike[str]) -> str:
    return Path(path).stem


def tree_files(path: Path) -> list[Path]:
    """The tree file and every file it includes, recursively (for the settings fingerprint),
    and the bt_gasket_trust.yaml beside it."""
    from bt_gasket.tree.trust import TRUST_FILE

    seen: list[Path] = []
    stack = [path.resolve()]
    while stack:
        current = stack.pop()
        if current in seen or not current.is_file():
            continue
        seen.append(current)
        try:
            doc = yaml.safe_load(current.read_text())
        except yaml.YAMLError:
            continue  # the loader reports it, located, when the batch validates its trees
        includes = doc.get("include", []) if isinstance(doc, dict) else []
        if isinstance(includes, str):
            includes = [includes]
        for inc in includes if isinstance(includes, list) else []:
            stack.append((current.parent / str(inc)).resolve())
    trust = path.resolve().parent / TRUST_FILE  # what the tree may import: part of the run
    return [*seen, trust] if trust.is_file() and seen else seen


def fingerprint(tree_path: Path, settings: dict[str, Any]) -> str:
    """A short hash of the tree files' text and the settings a trial's outcome depends on."""
    digest = hashlib.sha256()
    for path in tree_files(tree_path):
        digest.update(path.name.encode())
        digest.update(path.read_bytes())
    digest.update(json.dumps(settings, sort_keys=True, default=str).encode())
    return digest.hexdigest()[:16]


def make_tasks(
    trees: Sequence[str | os.PathLike[str]],
    channels: Sequence[str],
    seeds: Iterable[int],
    *,
    time_limit: float = PAPER_TIME_LIMIT,
    period: float = 0.02,
    backend: str = "mujoco",
    backend_options: dict[str, Any] | None = None,
    save_images: bool = True,
    tick_log: bool = False,
) -> list[TrialTask]:
    """Every (tree, channel, seed) trial, the same seeds (scenes) for every tree and channel."""
    options = dict(backend_options or {})
    seed_list = list(seeds)
    names = [tree_name(t) for t in trees]
    dupes = sorted({n for n in names if names.count(n) > 1})
    if dupes:
        raise ConfigError(f"two trees share the name {dupes[0]!r}; results are keyed by the "
                          "file's stem, so give them different names")
    settings = {"time_limit": time_limit, "period": period, "backend": backend,
                "backend_options": options}
    paths = [Path(tree).resolve() for tree in trees]
    prints = {path: fingerprint(path, settings) for path in paths}
    # Seed-major order: a batch cut short still has about as many trials in every cell.
    return [
        TrialTask(str(path), tree_name(path), channel, seed, time_limit, period, backend,
                  options, prints[path], save_images, tick_log)
        for seed in seed_list
        for path in paths
        for channel in channels
    ]


def code_version() -> str:
    """The git commit of this checkout (+dirty when files differ), or the package version."""
    import subprocess

    import bt_gasket

    root = Path(bt_gasket.__file__).resolve().parents[1]
    try:
        head = subprocess.run(["git", "-C", str(root), "rev-parse", "--short", "HEAD"],
                              capture_output=True, text=True, timeout=10, check=True)
        dirty = subprocess.run(["git", "-C", str(root), "status", "--porcelain", "--",
                                "bt_gasket", "skills", "trees"],
                               capture_output=True, text=True, timeout=10, check=True)
    except (OSError, subprocess.SubprocessError):
        return f"bt-gasket {getattr(bt_gasket, '__version__', '?')}"
    return head.stdout.strip() + ("+dirty" if dirty.stdout.strip() else "")


def snapshot_trees(tasks: Sequence[TrialTask], folder: Path) -> list[TrialTask]:
    """Copy each tree (with its includes) to folder/trees/FINGERPRINT/ and run that copy.

    A tree file edited while a batch runs then changes nothing in it, and the results folder
    keeps exactly what each record's fingerprint names.
    """
    copies: dict[str, str] = {}
    out = []
    for task in tasks:
        if task.tree_path not in copies:
            files = tree_files(Path(task.tree_path))
            base = Path(os.path.commonpath([f.parent for f in files]))
            target = folder / "trees" / task.fingerprint
            for f in files:
                write_atomic(target / f.relative_to(base), f.read_bytes())
            copies[task.tree_path] = str(target / Path(task.tree_path).relative_to(base))
        out.append(replace(task, run_path=copies[task.tree_path]))
    return out
