"""The diffusion schedule: DDPM noising for training, DDPM and DDIM denoising steps.

Written from the equations (Ho et al., 2020; Song et al., 2021) with the squared-cosine betas
of Nichol and Dhariwal (2021) and the settings Chi et al. (2023) used with diffusers'
schedulers: epsilon prediction, x0 clipped to [-1, 1], DDPM's "fixed_small" variance, DDIM
with eta 0 and alpha_bar of the step before t = 0 set to one. It needs only torch, so a
trained policy runs without diffusers; tests check every step against diffusers' outputs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch


def cosine_betas(steps: int, max_beta: float = 0.999) -> torch.Tensor:
    """beta_k = min(1 - abar((k+1)/T) / abar(k/T), max_beta) with
    abar(t) = cos^2((t + 0.008) / 1.008 * pi / 2)."""
    def abar(t: float) -> float:
        return math.cos((t + 0.008) / 1.008 * math.pi / 2) ** 2

    return torch.tensor([min(1 - abar((k + 1) / steps) / abar(k / steps), max_beta)
                         for k in range(steps)], dtype=torch.float32)


@dataclass
class Schedule:
    """K training steps; inference over `inference_steps` evenly spaced ones (DDIM)."""

    steps: int = 100
    clip: float = 1.0

    def __post_init__(self) -> None:
        self.betas = cosine_betas(self.steps)
        self.alphas = 1.0 - self.betas
        self.alphas_cumprod = torch.cumprod(self.alphas, dim=0)

    def add_noise(self, x0: torch.Tensor, noise: torch.Tensor, k: torch.Tensor) -> torch.Tensor:
        """x_k = sqrt(abar_k) x0 + sqrt(1 - abar_k) eps, k one step index per batch row."""
        abar = self.alphas_cumprod.to(x0.device)[k].reshape(-1, *([1] * (x0.dim() - 1)))
        return abar.sqrt() * x0 + (1 - abar).sqrt() * noise

    def timesteps(self, inference_steps: int) -> list[int]:
        """[90, 80, ..., 0] for 10 of 100 steps, as diffusers' 'leading' spacing gives."""
        ratio = self.steps // inference_steps
        return [i * ratio for i in reversed(range(inference_steps))]

    def _x0(self, eps: torch.Tensor, x: torch.Tensor, abar: torch.Tensor) -> torch.Tensor:
        x0 = (x - (1 - abar).sqrt() * eps) / abar.sqrt()
        return x0.clamp(-self.clip, self.clip)

    def ddim_step(self, eps: torch.Tensor, k: int, x: torch.Tensor,
                  inference_steps: int) -> torch.Tensor:
        """One deterministic DDIM step (eta 0) from step k to k - T / inference_steps."""
        prev = k - self.steps // inference_steps
        abar = self.alphas_cumprod[k]
        abar_prev = self.alphas_cumprod[prev] if prev >= 0 else torch.tensor(1.0)
        x0 = self._x0(eps, x, abar)  # the direction term keeps the model's own eps
        return abar_prev.sqrt() * x0 + (1 - abar_prev).sqrt() * eps

    def ddpm_step(self, eps: torch.Tensor, k: int, x: torch.Tensor,
                  generator: torch.Generator | None = None) -> torch.Tensor:
        """One ancestral DDPM step from k to k - 1 (no noise at k = 0)."""
        abar = self.alphas_cumprod[k]
        abar_prev = self.alphas_cumprod[k - 1] if k > 0 else torch.tensor(1.0)
        beta = 1 - abar / abar_prev
        x0 = self._x0(eps, x, abar)
        mean = (abar_prev.sqrt() * beta / (1 - abar)) * x0 + \
            ((1 - beta).sqrt() * (1 - abar_prev) / (1 - abar)) * x
        if k == 0:
            return mean
        var = (beta * (1 - abar_prev) / (1 - abar)).clamp(min=1e-20)
        noise = torch.randn(x.shape, generator=generator, dtype=x.dtype)
        return mean + var.sqrt() * noise
