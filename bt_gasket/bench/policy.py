"""`bt-gasket bench policy`: the Diffusion Policy's inference and training-step costs on CPU.

Inference is one `TrainedPolicy.predict` (DDIM, 10 steps, batch 1) on one torch thread, the
goal being under 100 ms a call; it is timed for the shipped configuration and, in the same
run, for the one shipped before (U-Net 64-128-256, encoder 32-64-128 without the stem pool,
the FiLM recomputed at every denoising step, under no_grad), so both share the machine's
load. A training step is the loss, backward and AdamW step at batch 64 on random windows.
Figures are CPU time (`time.process_time`) medians: on a shared machine wall time mostly
measures the other jobs. Untrained weights under a fixed seed: cost does not depend on them.
"""

from __future__ import annotations

import argparse
import functools
import time
from collections.abc import Callable
from typing import Any

import numpy as np

GOAL_MS = 100.0


def run(args: argparse.Namespace) -> dict[str, Any]:
    try:
        import torch
    except ImportError:
        from bt_gasket.errors import ConfigError

        raise ConfigError("bench policy needs the learn extra: pip install -e '.[learn]'"
                          ) from None
    from bt_gasket.learning.policy import DiffusionPolicy, PolicyConfig, TrainedPolicy

    torch.set_num_threads(1)
    calls = args.n or (5 if args.quick else 30)
    steps = max(2, calls // 5)
    figures: dict[str, Any] = {"threads": 1, "goal_ms_per_call": GOAL_MS}
    for obs in ("image", "lowdim"):
        torch.manual_seed(args.seed)
        shipped = DiffusionPolicy(PolicyConfig(obs=obs), _stats())
        before = DiffusionPolicy(PolicyConfig(obs=obs, down_dims=(64, 128, 256),
                                              encoder_widths=(32, 64, 128),
                                              encoder_pool=False), _stats())
        history = _history(args.seed)
        now, old = _interleaved(TrainedPolicy(shipped, seed=args.seed).predict,
                                functools.partial(_per_step_sample, before), history, calls)
        figures[obs] = {
            "parameters_m": round(_params(shipped), 2),
            "ms_per_call": round(now, 1),
            "before_parameters_m": round(_params(before), 2),
            "before_ms_per_call": round(old, 1),
            "train_step_s_batch64": round(_train_step(shipped, steps), 3),
        }
    return figures


def _interleaved(a: Callable[[Any], object], b: Callable[[Any], object],
                 history: list[dict[str, np.ndarray]], n: int) -> tuple[float, float]:
    """Median ms of a(history) and b(history), alternated so a change in load hits both."""
    for f in (a, b, a, b):  # warm-up
        f(history)
    ta: list[float] = []
    tb: list[float] = []
    for _ in range(n):
        for f, out in ((a, ta), (b, tb)):
            t = time.process_time()
            f(history)
            out.append((time.process_time() - t) * 1000.0)
    return float(np.median(ta)), float(np.median(tb))


def _per_step_sample(model: Any, history: list[dict[str, np.ndarray]]) -> Any:
    """DDIM as first shipped: the whole U-Net, FiLM included, at each of the 10 steps."""
    import torch

    with torch.no_grad():
        batch = {k: torch.as_tensor(np.stack([h[k] for h in history]))[None]
                 for k in history[0]}
        cond = model.condition(batch)
        steps = model.config.inference_steps
        x = torch.randn((1, model.config.horizon, 5))
        for k in model.schedule.timesteps(steps):
            x = model.schedule.ddim_step(model.unet(x, torch.tensor([k]), cond), k, x, steps)
        return model.norm_action.inverse(x)


def _train_step(model: Any, steps: int, b: int = 64) -> float:
    """Median CPU seconds of loss, backward and AdamW step on one random batch of b windows."""
    import torch

    rng = np.random.default_rng(0)
    cfg = model.config
    to, size = cfg.n_obs_steps, cfg.image_size

    def tensor(a: np.ndarray) -> torch.Tensor:
        return torch.as_tensor(a.astype(np.float32) if a.dtype == np.float64 else a)

    batch = {"state": tensor(rng.normal(size=(b, to, 6))),
             "env": tensor(rng.normal(size=(b, to, 20))),
             "action": tensor(rng.uniform(-0.5, 0.5, (b, cfg.horizon, 5))),
             "image": tensor(rng.integers(0, 255, (b, to, size, size, 3), dtype=np.uint8))}
    model.train()
    opt = torch.optim.AdamW(model.parameters(), lr=1e-4)
    times = []
    for i in range(steps + 1):
        t = time.process_time()
        loss = model.loss(batch)
        opt.zero_grad()
        loss.backward()
        opt.step()
        if i:  # the first step allocates
            times.append(time.process_time() - t)
    model.eval()
    return float(np.median(times))


def _params(model: Any) -> float:
    return float(sum(p.numel() for p in model.parameters())) / 1e6


def _stats() -> dict[str, dict[str, list[float]]]:
    from bt_gasket.learning.dataset import ACTION_NAMES, ENV_NAMES, STATE_NAMES

    def span(n: int) -> dict[str, list[float]]:
        return {"min": [-1.0] * n, "max": [1.0] * n}

    return {"observation.state": span(len(STATE_NAMES)),
            "observation.environment_state": span(len(ENV_NAMES)),
            "action": span(len(ACTION_NAMES))}


def _history(seed: int) -> list[dict[str, np.ndarray]]:
    rng = np.random.default_rng(seed)
    return [{"image": rng.integers(0, 255, (96, 96, 3), dtype=np.uint8),
             "state": rng.normal(size=6).astype(np.float32),
             "env": rng.normal(size=20).astype(np.float32)} for _ in range(2)]
