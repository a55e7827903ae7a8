"""Training the Diffusion Policy on CPU: windows from the dataset, AdamW, EMA, checkpoints.

Windows as Chi et al. sample them: for each frame t, observations t - To + 1 .. t and actions
t - To + 1 .. t - To + H, indices clamped at the episode's ends (the first frame and the last
action repeat). Frames whose action carried DART noise are left out of the loss. AdamW
(lr 1e-4, betas 0.95 / 0.999, weight decay 1e-6) with a linear warm-up and cosine decay;
EMA weights with decay min(1 - (1 + step)^-0.75, 0.9999), which are the ones evaluated and
saved. A checkpoint every `checkpoint_every` steps holds everything a resumed run needs
(weights, EMA, optimiser, schedule, random states, loss history), so rerunning the command
continues where it stopped and reaches the same weights as an uninterrupted run.
"""

from __future__ import annotations

import copy
import json
import math
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch

from bt_gasket.errors import ConfigError
from bt_gasket.learning.dataset import (
    IMAGE_KEY,
    aggregate_stats,
    iter_episodes,
    read_episodes,
    read_info,
    read_stats,
)
from bt_gasket.learning.policy import DiffusionPolicy, PolicyConfig, save_policy

CHECKPOINT = "checkpoint.pt"


@dataclass
class TrainConfig:
    obs: str = "image"
    steps: int = 6000
    batch_size: int = 64
    lr: float = 1e-4
    warmup: int = 500
    down_dims: tuple[int, ...] = (32, 64, 128)
    encoder_widths: tuple[int, ...] = (16, 32, 64)
    val_fraction: float = 0.1
    val_batches: int = 4
    eval_every: int = 200
    checkpoint_every: int = 200
    seed: int = 0
    threads: int | None = None

    def identity(self) -> dict[str, Any]:
        """What must match for a checkpoint to be resumed (steps may grow)."""
        d = asdict(self)
        for key in ("steps", "eval_every", "checkpoint_every", "threads"):
            d.pop(key)
        d["down_dims"] = list(d["down_dims"])
        d["encoder_widths"] = list(d["encoder_widths"])
        return d


class Windows:
    """Every (episode, frame) as the index of one training window, over arrays in memory."""

    def __init__(self, episodes: list[Any], config: PolicyConfig, use_images: bool) -> None:
        self.episodes = episodes
        self.to = config.n_obs_steps
        self.h = config.horizon
        self.use_images = use_images
        self.index = np.array([(e, t) for e, ep in enumerate(episodes) for t in range(len(ep))],
                              dtype=np.int64).reshape(-1, 2)

    def __len__(self) -> int:
        return len(self.index)

    def batch(self, rows: np.ndarray) -> dict[str, torch.Tensor]:
        obs_i, act_i = [], []
        for e, t in self.index[rows]:
            n = len(self.episodes[e])
            obs_i.append((e, np.clip(np.arange(t - self.to + 1, t + 1), 0, n - 1)))
            act_i.append((e, np.clip(np.arange(t - self.to + 1, t - self.to + 1 + self.h),
                                     0, n - 1)))
        eps = self.episodes
        out = {
            "state": np.stack([eps[e].state[i] for e, i in obs_i]),
            "env": np.stack([eps[e].environment_state[i] for e, i in obs_i]),
            "action": np.stack([eps[e].action[i] for e, i in act_i]),
            "mask": np.stack([~eps[e].perturbed[i] for e, i in act_i]).astype(np.float32),
        }
        if self.use_images:
            out["image"] = np.stack([eps[e].image[i] for e, i in obs_i])
        return {k: torch.as_tensor(v) for k, v in out.items()}


def split(n: int, fraction: float) -> tuple[list[int], list[int]]:
    """Training and validation episodes: the last share held out (none with one episode)."""
    held = 0 if n < 2 or fraction <= 0 else max(1, round(n * fraction))
    return list(range(n - held)), list(range(n - held, n))


def lr_factor(step: int, warmup: int, total: int) -> float:
    if step < warmup:
        return (step + 1) / warmup
    progress = (step - warmup) / max(1, total - warmup)
    return 0.5 * (1.0 + math.cos(math.pi * min(progress, 1.0)))


def ema_update(ema: torch.nn.Module, model: torch.nn.Module, step: int) -> None:
    decay = min(max(1.0 - (1.0 + step) ** -0.75, 0.0), 0.9999)
    with torch.no_grad():
        for e, p in zip(ema.parameters(), model.parameters(), strict=True):
            e.mul_(decay).add_(p.detach(), alpha=1.0 - decay)


def validation_loss(model: DiffusionPolicy, windows: Windows, batch_size: int,
                    batches: int, seed: int) -> float | None:
    """Mean noise-prediction MSE on held-out windows, with fixed noise (comparable runs)."""
    if len(windows) == 0:
        return None
    rng = np.random.default_rng(seed)
    gen = torch.Generator().manual_seed(seed)
    model.eval()
    with torch.no_grad():
        losses = [float(model.loss(windows.batch(rng.integers(0, len(windows), batch_size)),
                                   gen)) for _ in range(batches)]
    return float(np.mean(losses))


def plot_losses(path: Path, log: list[dict[str, Any]]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 3.5))
    ax.plot([r["step"] for r in log], [r["train_loss"] for r in log], label="train (mean)")
    val = [r for r in log if r["val_loss"] is not None]
    if val:
        ax.plot([r["step"] for r in val], [r["val_loss"] for r in val], "o-", label="validation")
    ax.set_xlabel("step")
    ax.set_ylabel("noise MSE")
    ax.set_yscale("log")
    ax.legend()
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def train(demos: str | Path | Sequence[str | Path], out: str | Path, config: TrainConfig,
          progress: bool = True, stop_after: int | None = None) -> dict[str, Any]:
    """Train (or resume) and write policy.pt, loss.png, train_log.jsonl and the checkpoint.

    demos: one dataset folder or several recorded alike (e.g. by parallel `bt-gasket demos`
    runs over disjoint seeds); their stats are pooled and their episodes joined in order.

    stop_after: checkpoint and return after this many steps of this call, so a long run can
    be split across sessions (the same command then resumes it).
    """
    start_wall = time.perf_counter()
    if config.threads:
        torch.set_num_threads(config.threads)
    roots = [Path(demos)] if isinstance(demos, (str, Path)) else [Path(d) for d in demos]
    if not roots:
        raise ConfigError("no dataset given")
    infos = [read_info(r) for r in roots]
    sizes = {int(i["features"][IMAGE_KEY]["shape"][0]) for i in infos}
    rates = {float(i["fps"]) for i in infos}
    if len(sizes) > 1 or len(rates) > 1:
        raise ConfigError(f"the datasets differ in image size {sorted(sizes)} or rate "
                          f"{sorted(rates)} Hz: train on datasets recorded alike")
    stats = aggregate_stats([read_stats(r) for r in roots])
    use_images = config.obs == "image"
    episodes = [ep for r in roots for ep in iter_episodes(r, images=use_images)]
    if not episodes:
        raise ConfigError(f"{', '.join(map(str, roots))}: no episodes in the dataset")
    manifest = [{"path": str(r), "episodes": len(rows), "frames": int(i["total_frames"]),
                 "seeds": [row.get("seed") for row in rows]}
                for r, i, rows in ((r, i, read_episodes(r)) for r, i in zip(roots, infos,
                                                                            strict=True))]
    pconfig = PolicyConfig(obs=config.obs, down_dims=config.down_dims,
                           encoder_widths=config.encoder_widths, image_size=sizes.pop())
    train_eps, val_eps = split(len(episodes), config.val_fraction)
    windows = Windows([episodes[i] for i in train_eps], pconfig, use_images)
    val_windows = Windows([episodes[i] for i in val_eps], pconfig, use_images)

    torch.manual_seed(config.seed)
    model = DiffusionPolicy(pconfig, stats)
    ema = copy.deepcopy(model)
    opt = torch.optim.AdamW(model.parameters(), lr=config.lr, betas=(0.95, 0.999),
                            weight_decay=1e-6)
    warmup = min(config.warmup, max(1, config.steps // 10))
    sched = torch.optim.lr_scheduler.LambdaLR(
        opt, lambda s: lr_factor(s, warmup, config.steps))
    rng = np.random.default_rng(config.seed)
    gen = torch.Generator().manual_seed(config.seed)
    step, log = 0, []
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    ckpt_path = out / CHECKPOINT
    if ckpt_path.exists():
        ckpt = torch.load(ckpt_path, map_location="cpu", weights_only=False)
        if ckpt["identity"] != config.identity():
            raise ConfigError(f"{ckpt_path} was trained with other settings; use another -o "
                              "or the same settings (only --steps may change)")
        model.load_state_dict(ckpt["model"])
        ema.load_state_dict(ckpt["ema"])
        opt.load_state_dict(ckpt["opt"])
        sched.load_state_dict(ckpt["sched"])
        rng.bit_generator.state = ckpt["rng"]
        gen.set_state(ckpt["gen"])
        step, log = int(ckpt["step"]), list(ckpt["log"])

    def checkpoint() -> None:
        tmp = ckpt_path.with_suffix(".tmp")
        torch.save({"identity": config.identity(), "model": model.state_dict(),
                    "ema": ema.state_dict(), "opt": opt.state_dict(),
                    "sched": sched.state_dict(), "rng": rng.bit_generator.state,
                    "gen": gen.get_state(), "step": step, "log": log}, tmp)
        tmp.replace(ckpt_path)

    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeRemainingColumn,
    )

    bar = Progress(TextColumn("[bold]train"), BarColumn(), MofNCompleteColumn(),
                   TextColumn("{task.fields[note]}"), TimeRemainingColumn(),
                   disable=not progress)
    recent: list[float] = []
    with bar:
        task = bar.add_task("train", total=config.steps, completed=step, note="")
        end = config.steps if stop_after is None else min(config.steps, step + stop_after)
        while step < end:
            model.train()
            batch = windows.batch(rng.integers(0, len(windows), config.batch_size))
            loss = model.loss(batch, gen)
            opt.zero_grad()
            loss.backward()
            opt.step()
            sched.step()
            ema_update(ema, model, step)
            step += 1
            recent.append(loss.item())
            bar.update(task, advance=1, note=f"loss {np.mean(recent[-50:]):.4f}")
            if step % config.eval_every == 0 or step == config.steps:
                val = validation_loss(ema, val_windows, config.batch_size, config.val_batches,
                                      config.seed)
                log.append({"step": step, "train_loss": float(np.mean(recent)),
                            "val_loss": val, "lr": float(sched.get_last_lr()[0])})
                recent = []
            if step % config.checkpoint_every == 0 or step == end:
                checkpoint()
    with (out / "train_log.jsonl").open("w") as f:
        for row in log:
            f.write(json.dumps(row) + "\n")
    if log:
        plot_losses(out / "loss.png", log)
    save_policy(out / "policy.pt", ema, dataset=[m["path"] for m in manifest],
                episodes=len(episodes), frames=sum(m["frames"] for m in manifest),
                manifest=manifest, train=asdict(config), steps=step)
    last = log[-1] if log else {"train_loss": float("nan"), "val_loss": None}
    return {"step": step, "train_loss": last["train_loss"], "val_loss": last["val_loss"],
            "policy": str(out / "policy.pt"), "wall_time": time.perf_counter() - start_wall,
            "parameters": sum(p.numel() for p in model.parameters())}
