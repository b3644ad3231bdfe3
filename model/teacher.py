"""Geometry teachers for the training-only future branch: images -> pooled (grid x grid) x D feature grids.

The paper's teacher is VGGT-Omega. `load_teacher(path)` loads a real one from a local path:

- a directory holding a VGGT-family checkpoint, read through the `vggt` package (`VGGT.from_pretrained`);
  the targets are its aggregator's last-layer patch tokens (frame and global attention concatenated: 2 x
  1024 = 2048 dims, the paper's target width), each image processed on its own, average-pooled to the grid;
- a `torch.export` program file (`torch.export.save`, with a dynamic batch dimension) of any module with
  this interface, for a teacher we have no adapter for.

`RandomConvTeacher` is **not** that teacher: it is a small frozen random convolutional network, used by the
tests and the demo so the branch trains end to end without the real weights. Its features carry only what
random convolutions keep of the pictures. Nothing here was run against real VGGT weights (none are on this
machine); the VGGT adapter is tested against a stand-in with the same interface.
"""

from __future__ import annotations

import zipfile
from pathlib import Path

import torch
import torch.nn.functional as F
from torch import nn

from .config import ModelConfig


class GeometryTeacher(nn.Module):
    """Interface: forward((N, 3, H, W) uint8) -> (N, grid * grid, D) float, frozen, no gradients. Always in
    eval mode: `model.train()` must not switch a teacher's dropout or checkpointing on."""

    grid: int
    dim: int

    def train(self, mode: bool = True):
        return super().train(False)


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


class VGGTTeacher(GeometryTeacher):
    """A VGGT-family model's aggregator, frozen. Images are resized to `size` (a multiple of its patch, 14),
    scaled to [0, 1] (the aggregator normalises them itself) and passed one per sequence."""

    def __init__(self, vggt: nn.Module, cfg: ModelConfig, size: int = 518, patch: int = 14):
        super().__init__()
        if size % patch:
            raise ValueError(f"VGGT input size {size} is not a multiple of its patch {patch}")
        self.aggregator = vggt.aggregator.eval().requires_grad_(False)
        self.grid, self.dim, self.size, self.patch = cfg.teacher_grid, cfg.teacher_dim, size, patch

    @torch.no_grad()
    def forward(self, images: torch.Tensor) -> torch.Tensor:
        n = images.shape[0]
        x = images.float() / 255.0
        if x.shape[-2:] != (self.size, self.size):
            x = F.interpolate(x, size=(self.size, self.size), mode="bilinear", align_corners=False)
        tokens, start = self.aggregator(x[:, None])  # (N, S=1, 3, H, W) -> per layer (N, 1, P, 2C)
        last = tokens[-1][:, 0, start:]  # drop the camera and register tokens
        side = self.size // self.patch
        if last.shape[1] != side * side or last.shape[2] != self.dim:
            raise ValueError(
                f"VGGT teacher gave {tuple(last.shape[1:])} patch tokens, expected ({side * side}, {self.dim})"
            )
        grid = last.transpose(1, 2).reshape(n, self.dim, side, side)
        return F.adaptive_avg_pool2d(grid, self.grid).flatten(2).transpose(1, 2)


class ExportedTeacher(GeometryTeacher):
    def __init__(self, module: nn.Module, cfg: ModelConfig):
        super().__init__()
        self.module = module  # an exported program's module: no train/eval modes, frozen as exported
        self.grid, self.dim = cfg.teacher_grid, cfg.teacher_dim

    def train(self, mode: bool = True):
        self.training = mode  # an exported module refuses train(); it has no modes to switch
        return self

    @torch.no_grad()
    def forward(self, images: torch.Tensor) -> torch.Tensor:
        return self.module(images)


def load_teacher(path: str | Path, cfg: ModelConfig, probe_size: int | None = None) -> GeometryTeacher:
    """A frozen teacher from `path` (see the module docstring); its output shape is checked on a probe image
    so a wrong teacher fails before training starts."""
    path = Path(path)
    if path.is_file():
        if not zipfile.is_zipfile(path):  # checked first: torch logs a traceback of its own otherwise
            raise ValueError(f"{path}: not a torch.export teacher program (not a .pt2 archive)")
        try:
            teacher: GeometryTeacher = ExportedTeacher(torch.export.load(str(path)).module(), cfg)
        except Exception as e:
            raise ValueError(
                f"{path}: not a torch.export teacher program ({type(e).__name__}: {e})"
            ) from None
    elif path.is_dir():
        try:
            from vggt.models.vggt import VGGT
        except ImportError:
            raise ValueError(
                f"{path}: a VGGT teacher directory needs the `vggt` package (github.com/facebookresearch/vggt)"
            ) from None
        teacher = VGGTTeacher(VGGT.from_pretrained(str(path)), cfg)
    else:
        raise FileNotFoundError(f"{path}: no such teacher (a VGGT checkpoint directory or a .pt2 program)")
    teacher.requires_grad_(False)
    size = probe_size or cfg.image_size
    out = teacher(torch.zeros(1, 3, size, size, dtype=torch.uint8))
    want = (1, cfg.teacher_grid**2, cfg.teacher_dim)
    if tuple(out.shape) != want:
        raise ValueError(f"{path}: teacher output {tuple(out.shape)} for one image, the config needs {want}")
    return teacher
