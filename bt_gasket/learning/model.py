"""The networks of the CNN Diffusion Policy (Chi et al., RSS 2023), sized for 2 CPU cores.

* `ImageEncoder`: a small ResNet-style CNN with GroupNorm (batch statistics break with EMA
  and small batches, as Chi et al. note) ending in a spatial softmax (Levine et al., 2016):
  each feature map becomes the expected image position of its activation.
* `ConditionalUnet1D`: the temporal U-Net over the action sequence, every residual block
  conditioned by FiLM (a per-channel scale and bias) on the diffusion step embedding and the
  flattened observation features of the last n_obs_steps.

No pretrained weights: everything starts from torch's default initialisation under a seed.
"""

from __future__ import annotations

import itertools
import math

import torch
from torch import nn


class SpatialSoftmax(nn.Module):
    """(B, C, H, W) -> (B, 2C): the softmax-weighted mean x and y of each channel in [-1, 1]."""

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        b, c, h, w = x.shape
        weights = torch.softmax(x.reshape(b, c, h * w), dim=-1)
        ys = torch.linspace(-1.0, 1.0, h, device=x.device)
        xs = torch.linspace(-1.0, 1.0, w, device=x.device)
        gy, gx = torch.meshgrid(ys, xs, indexing="ij")
        ex = (weights * gx.reshape(1, 1, -1)).sum(-1)
        ey = (weights * gy.reshape(1, 1, -1)).sum(-1)
        return torch.cat([ex, ey], dim=-1)


class ResBlock2d(nn.Module):
    def __init__(self, cin: int, cout: int, stride: int, groups: int = 8) -> None:
        super().__init__()
        self.body = nn.Sequential(
            nn.Conv2d(cin, cout, 3, stride, 1), nn.GroupNorm(groups, cout), nn.ReLU(),
            nn.Conv2d(cout, cout, 3, 1, 1), nn.GroupNorm(groups, cout))
        self.skip = nn.Conv2d(cin, cout, 1, stride) if (cin != cout or stride != 1) else \
            nn.Identity()

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return torch.relu(self.body(x) + self.skip(x))


class ImageEncoder(nn.Module):
    """RGB in [0, 1] (B, 3, H, W) -> a feature vector (B, out_dim).

    As ResNet's (and so Chi et al.'s ResNet-18) stem: a strided conv, then a stride-2 max-pool
    (`pool`), then the residual stages; the pool cuts a training step about 3-fold at 96 px
    and keeps a thin rope's maximum response."""

    def __init__(self, widths: tuple[int, ...] = (32, 64, 128), out_dim: int = 64,
                 pool: bool = True) -> None:
        super().__init__()
        layers: list[nn.Module] = [nn.Conv2d(3, widths[0], 5, 2, 2),
                                   nn.GroupNorm(8, widths[0]), nn.ReLU()]
        if pool:  # ResNet's stem max-pool: the blocks run at a quarter of the resolution
            layers.append(nn.MaxPool2d(3, 2, 1))
        cin = widths[0]
        for i, w in enumerate(widths):
            layers.append(ResBlock2d(cin, w, 1 if i == 0 else 2))
            cin = w
        self.conv = nn.Sequential(*layers)
        self.keypoints = SpatialSoftmax()
        self.out = nn.Linear(2 * cin, out_dim)

    def forward(self, image: torch.Tensor) -> torch.Tensor:
        features: torch.Tensor = self.out(self.keypoints(self.conv(image)))
        return features


class SinusoidalEmbedding(nn.Module):
    def __init__(self, dim: int) -> None:
        super().__init__()
        self.dim = dim

    def forward(self, k: torch.Tensor) -> torch.Tensor:
        half = self.dim // 2
        freq = torch.exp(-math.log(10000) * torch.arange(half, device=k.device) / (half - 1))
        arg = k.float()[:, None] * freq[None]
        return torch.cat([arg.sin(), arg.cos()], dim=-1)


class ConvBlock1d(nn.Module):
    def __init__(self, cin: int, cout: int, kernel: int, groups: int) -> None:
        super().__init__()
        self.block = nn.Sequential(nn.Conv1d(cin, cout, kernel, padding=kernel // 2),
                                   nn.GroupNorm(groups, cout), nn.Mish())

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        y: torch.Tensor = self.block(x)
        return y


Film = tuple[torch.Tensor, torch.Tensor]


class FiLMResBlock1d(nn.Module):
    """Two conv blocks; the condition scales and shifts every channel between them (FiLM)."""

    def __init__(self, cin: int, cout: int, cond_dim: int, kernel: int, groups: int) -> None:
        super().__init__()
        self.first = ConvBlock1d(cin, cout, kernel, groups)
        self.second = ConvBlock1d(cout, cout, kernel, groups)
        self.film = nn.Sequential(nn.Mish(), nn.Linear(cond_dim, 2 * cout))
        self.skip = nn.Conv1d(cin, cout, 1) if cin != cout else nn.Identity()
        self.cout = cout

    def modulation(self, cond: torch.Tensor) -> Film:
        """The FiLM scale and bias, each (B, cout, 1), for a condition (B, cond_dim)."""
        scale, bias = self.film(cond).unsqueeze(-1).chunk(2, dim=1)
        return scale, bias

    def forward(self, x: torch.Tensor, film: Film) -> torch.Tensor:
        scale, bias = film
        h = scale * self.first(x) + bias
        y: torch.Tensor = self.second(h) + self.skip(x)
        return y


class ConditionalUnet1D(nn.Module):
    """eps_theta(x_k, k, obs): (B, T, action_dim) -> (B, T, action_dim)."""

    def __init__(self, action_dim: int, cond_dim: int,
                 down_dims: tuple[int, ...] = (64, 128, 256), step_dim: int = 128,
                 kernel: int = 5, groups: int = 8) -> None:
        super().__init__()
        self.step_embed = nn.Sequential(SinusoidalEmbedding(step_dim),
                                        nn.Linear(step_dim, 4 * step_dim), nn.Mish(),
                                        nn.Linear(4 * step_dim, step_dim))
        cdim = step_dim + cond_dim
        dims = [action_dim, *down_dims]
        self.down = nn.ModuleList()
        for i, (a, b) in enumerate(itertools.pairwise(dims)):
            last = i == len(down_dims) - 1
            self.down.append(nn.ModuleList([
                FiLMResBlock1d(a, b, cdim, kernel, groups),
                FiLMResBlock1d(b, b, cdim, kernel, groups),
                nn.Identity() if last else nn.Conv1d(b, b, 3, 2, 1)]))
        mid = down_dims[-1]
        self.mid = nn.ModuleList([FiLMResBlock1d(mid, mid, cdim, kernel, groups),
                                  FiLMResBlock1d(mid, mid, cdim, kernel, groups)])
        self.up = nn.ModuleList()
        rev = list(reversed(down_dims))
        for a, b in itertools.pairwise(rev):  # every level but the deepest halved T
            self.up.append(nn.ModuleList([
                FiLMResBlock1d(2 * a, b, cdim, kernel, groups),
                FiLMResBlock1d(b, b, cdim, kernel, groups),
                nn.ConvTranspose1d(b, b, 4, 2, 1)]))
        self.final = nn.Sequential(ConvBlock1d(down_dims[0], down_dims[0], kernel, groups),
                                   nn.Conv1d(down_dims[0], action_dim, 1))

    def blocks(self) -> list[FiLMResBlock1d]:
        """Every FiLM block in the order forward runs them."""
        out: list[FiLMResBlock1d] = []
        for level in [*self.down, self.mid, *self.up]:
            assert isinstance(level, nn.ModuleList)  # __init__ made each level one
            out.extend(b for b in level if isinstance(b, FiLMResBlock1d))
        return out

    def films(self, k: torch.Tensor, cond: torch.Tensor) -> list[Film]:
        """Every block's FiLM (scale, bias) for steps k (B,) and observations cond (B, D).

        They depend on the step and the observation only, not on x: DDIM sampling computes
        them for all its steps in one batch, once per call, instead of once per step."""
        c = torch.cat([self.step_embed(k), cond], dim=-1)
        return [block.modulation(c) for block in self.blocks()]

    def forward(self, x: torch.Tensor, k: torch.Tensor, cond: torch.Tensor) -> torch.Tensor:
        return self.denoise(x, self.films(k, cond))

    def denoise(self, x: torch.Tensor, films: list[Film]) -> torch.Tensor:
        """eps for x (B, T, action_dim) under the blocks' FiLM from `films`."""
        film = iter(films)
        h = x.transpose(1, 2)
        skips = []
        for level in self.down:
            assert isinstance(level, nn.ModuleList)  # __init__ made each level one
            first, second, down = level
            h = second(first(h, next(film)), next(film))
            skips.append(h)
            h = down(h)
        for block in self.mid:
            h = block(h, next(film))
        for level in self.up:
            assert isinstance(level, nn.ModuleList)  # __init__ made each level one
            first, second, up = level
            h = torch.cat([h, skips.pop()], dim=1)
            h = up(second(first(h, next(film)), next(film)))
        eps: torch.Tensor = self.final(h).transpose(1, 2)
        return eps
