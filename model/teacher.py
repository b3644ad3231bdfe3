"""Geometry teachers for the training-only future branch: images -> pooled (grid x grid) x D feature grids.

The paper's teacher is a VGGT-family model (VGGT-Omega), loaded from a local path by whoever has it.
`RandomConvTeacher` is **not** that teacher: it is a small frozen random convolutional network, used by the
tests and the demo so the branch trains end to end without the real weights. Its features carry only what
random convolutions keep of the pictures.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

from .config import ModelConfig


class GeometryTeacher(nn.Module):
    """Interface: forward((N, 3, H, W) uint8) -> (N, grid * grid, D) float, frozen, no gradients."""

    grid: int
    dim: int


class RandomConvTeacher(GeometryTeacher):
    def __init__(self, cfg: ModelConfig, seed: int = 1234):
        super().__init__()
        self.grid, self.dim = cfg.teacher_grid, cfg.teacher_dim
        g = torch.Generator().manual_seed(seed)
        self.w1 = nn.Parameter(torch.randn(32, 3, 5, 5, generator=g) * 0.1, requires_grad=False)
        self.w2 = nn.Parameter(torch.randn(self.dim, 32, 3, 3, generator=g) * 0.1, requires_grad=False)

    @torch.no_grad()
    def forward(self, images: torch.Tensor) -> torch.Tensor:
        x = images.float() / 127.5 - 1.0
        x = F.relu(F.conv2d(x, self.w1, stride=2, padding=2))
        x = F.conv2d(x, self.w2, padding=1)
        x = F.adaptive_avg_pool2d(x, self.grid)  # (N, D, g, g)
        return x.flatten(2).transpose(1, 2)
