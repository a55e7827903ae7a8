"""The Diffusion Policy: observation encoding, normalisation, the training loss and inference.

Settings follow Chi et al. (2023) as the paper used them: observation history 2, prediction
horizon 16, 8 actions executed per inference, K = 100 diffusion steps in training and DDIM
with 10 at inference; observations and actions are scaled to [-1, 1] from the dataset's min
and max ('limits' normalisation), images to [0, 1]. A saved policy (policy.pt) holds its
config, the dataset stats and the EMA weights; `TrainedPolicy` is the `policies.Policy` the
skill and the env run.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn

from bt_gasket.errors import ConfigError
from bt_gasket.learning.dataset import ACTION_NAMES, ENV_NAMES, IMAGE_KEY, STATE_NAMES
from bt_gasket.learning.model import ConditionalUnet1D, ImageEncoder
from bt_gasket.learning.schedule import Schedule

STATE_KEY = "observation.state"
ENV_KEY = "observation.environment_state"


@dataclass
class PolicyConfig:
    obs: str = "image"  # image: encoder(image) + state; lowdim: state + environment_state
    n_obs_steps: int = 2
    horizon: int = 16
    n_action_steps: int = 8
    down_dims: tuple[int, ...] = (32, 64, 128)
    encoder_widths: tuple[int, ...] = (16, 32, 64)
    encoder_pool: bool = True
    image_features: int = 64
    diffusion_steps: int = 100
    inference_steps: int = 10
    image_size: int = 96

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> PolicyConfig:
        d = dict(data)
        for key in ("down_dims", "encoder_widths"):
            d[key] = tuple(d[key])
        d.setdefault("encoder_pool", False)  # saved before the pool was an option
        return cls(**d)


class Normalizer(nn.Module):
    """Per dimension x -> scale * x + offset onto [-1, 1] over the data's [min, max]."""

    scale: torch.Tensor  # buffers, registered in __init__
    offset: torch.Tensor

    def __init__(self, low: Sequence[float], high: Sequence[float]) -> None:
        super().__init__()
        lo = torch.as_tensor(np.asarray(low, np.float32))
        hi = torch.as_tensor(np.asarray(high, np.float32))
        span = hi - lo
        flat = span < 1e-4
        scale = torch.where(flat, torch.ones_like(span), 2.0 / span.clamp(min=1e-4))
        offset = torch.where(flat, -lo, -1.0 - scale * lo)
        self.register_buffer("scale", scale)
        self.register_buffer("offset", offset)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return x * self.scale + self.offset

    def inverse(self, y: torch.Tensor) -> torch.Tensor:
        return (y - self.offset) / self.scale


class DiffusionPolicy(nn.Module):
    """eps-prediction over action chunks, conditioned on the last n_obs_steps observations."""

    def __init__(self, config: PolicyConfig, stats: Mapping[str, Mapping[str, Any]]) -> None:
        super().__init__()
        self.config = config
        self.stats = {k: {s: np.asarray(v).tolist() for s, v in d.items()
                          if s in ("min", "max")} for k, d in stats.items() if k != IMAGE_KEY}
        self.norm_state = Normalizer(stats[STATE_KEY]["min"], stats[STATE_KEY]["max"])
        self.norm_action = Normalizer(stats["action"]["min"], stats["action"]["max"])
        per_step = len(STATE_NAMES)
        if config.obs == "image":
            self.encoder: nn.Module | None = ImageEncoder(config.encoder_widths,
                                                          config.image_features,
                                                          config.encoder_pool)
            self.norm_env: Normalizer | None = None
            per_step += config.image_features
        elif config.obs == "lowdim":
            self.encoder = None
            self.norm_env = Normalizer(stats[ENV_KEY]["min"], stats[ENV_KEY]["max"])
            per_step += len(ENV_NAMES)
        else:
            raise ConfigError(f"unknown observation kind {config.obs!r}: image or lowdim")
        self.unet = ConditionalUnet1D(len(ACTION_NAMES), per_step * config.n_obs_steps,
                                      config.down_dims)
        self.schedule = Schedule(config.diffusion_steps)

    def condition(self, batch: Mapping[str, torch.Tensor]) -> torch.Tensor:
        """(B, To, ...) observations -> (B, To * per-step features)."""
        state = self.norm_state(batch["state"])
        b, to = state.shape[:2]
        parts = [state]
        if self.encoder is not None:
            image = batch["image"]  # (B, To, H, W, 3) uint8
            x = image.reshape(b * to, *image.shape[2:]).permute(0, 3, 1, 2).float() / 255.0
            parts.append(self.encoder(x).reshape(b, to, -1))
        else:
            assert self.norm_env is not None
            parts.append(self.norm_env(batch["env"]))
        return torch.cat(parts, dim=-1).reshape(b, -1)

    def loss(self, batch: Mapping[str, torch.Tensor],
             generator: torch.Generator | None = None) -> torch.Tensor:
        """MSE between the true and predicted noise, over the action steps the mask keeps."""
        x0 = self.norm_action(batch["action"])
        b = x0.shape[0]
        noise = torch.randn(x0.shape, generator=generator)
        k = torch.randint(0, self.schedule.steps, (b,), generator=generator)
        pred = self.unet(self.schedule.add_noise(x0, noise, k), k, self.condition(batch))
        err: torch.Tensor = ((pred - noise) ** 2).mean(dim=-1)
        mask = batch.get("mask")
        if mask is None:
            return err.mean()
        return (err * mask).sum() / mask.sum().clamp(min=1.0)

    @torch.inference_mode()
    def sample(self, batch: Mapping[str, torch.Tensor],
               generator: torch.Generator | None = None) -> torch.Tensor:
        """DDIM from noise: (B, horizon, action_dim) actions in world units.

        The observations are encoded once per call, and every block's FiLM for all the DDIM
        steps is computed in one batch: only the U-Net's convolutions run once per step."""
        cond = self.condition(batch)
        b = cond.shape[0]
        steps = self.config.inference_steps
        ks = self.schedule.timesteps(steps)
        table = self.unet.films(torch.tensor(ks).repeat_interleave(b),
                                cond.repeat(len(ks), 1))
        x = torch.randn((b, self.config.horizon, len(ACTION_NAMES)), generator=generator)
        for i, k in enumerate(ks):
            films = [(s[i * b:(i + 1) * b], o[i * b:(i + 1) * b]) for s, o in table]
            x = self.schedule.ddim_step(self.unet.denoise(x, films), k, x, steps)
        return self.norm_action.inverse(x)


@dataclass
class TrainedPolicy:
    """A saved DiffusionPolicy with its EMA weights, ready for inference on CPU."""

    model: DiffusionPolicy
    seed: int = 0
    generator: torch.Generator = field(default_factory=torch.Generator)

    def __post_init__(self) -> None:
        self.model.eval()
        self.generator.manual_seed(self.seed)

    @property
    def n_obs_steps(self) -> int:
        return self.model.config.n_obs_steps

    @property
    def n_action_steps(self) -> int:
        return self.model.config.n_action_steps

    @property
    def obs(self) -> str:
        return self.model.config.obs

    def predict(self, history: Sequence[Mapping[str, np.ndarray]]) -> np.ndarray:
        batch = {key: torch.as_tensor(np.stack([h[key] for h in history]))[None]
                 for key in history[0]}
        actions: np.ndarray = self.model.sample(batch, self.generator)[0].numpy()
        return actions


def save_policy(path: str | Path, model: DiffusionPolicy, **extra: Any) -> None:
    torch.save({"config": asdict(model.config), "stats": model.stats,
                "state_dict": model.state_dict(), **extra}, path)


def load_model(path: str | Path) -> DiffusionPolicy:
    file = Path(path)
    if file.is_dir():
        file = file / "policy.pt"
    if not file.is_file():
        raise ConfigError(f"{path}: no trained policy (policy.pt) there; train one with "
                          "bt-gasket train-policy")
    data = torch.load(file, map_location="cpu", weights_only=False)
    model = DiffusionPolicy(PolicyConfig.from_dict(data["config"]), data["stats"])
    model.load_state_dict(data["state_dict"])
    return model
