"""A small convolutional encoder (timm ResNet, random initialisation) in place of the ViT: the
CPU-scale study's departure from the paper (docs/study/cpu/README.md says why).

A ViT of a few million parameters trained from scratch learned less than this encoder in the
study's recipe trials; a ResNet's convolutions bring the locality a ViT must learn from data. The
rest of MonoGlass3D stays as it is: the encoder's last `num_outputs` feature levels (strides 8, 16,
32) are resampled bilinearly to the grid the fusion stages work on, H/g x W/g. With g = 14, the
ViT's patch grid, fusion, attention and heads see the shapes the ViT would give them; a finer grid
(g = 7: 16 x 12 cells at 112 x 84 instead of 8 x 6) keeps the edges a small image has.
"""

from __future__ import annotations

import timm
import torch
from torch import nn
from torch.nn import functional as F

GRID = 14
"""Default pixels per cell of the grid the fusion stages work on (the ViT's patch size)."""


class ConvBackbone(nn.Module):
    """timm `name` (features_only, `channels` per ResNet stage) returning its last `num_outputs`
    feature maps, shallow to deep, each (B, C_level, H/grid, W/grid); input as for DinoV2Backbone
    (ImageNet-normalised, H and W multiples of `grid`)."""

    def __init__(self, name: str, channels: tuple[int, ...], num_outputs: int = 3, grid: int = GRID):
        super().__init__()
        if grid < 1:
            raise ValueError(f"grid must be at least 1 pixel, got {grid}")
        levels = len(channels)
        if not 1 <= num_outputs <= levels - 1:
            raise ValueError(f"num_outputs must be in 1..{levels - 1} for {levels} stages, got {num_outputs}")
        # timm's feature levels: 0 is the stem, 1..levels the stages.
        indices = tuple(range(levels + 1 - num_outputs, levels + 1))
        self.cnn = timm.create_model(name, pretrained=False, features_only=True, out_indices=indices,
                                     channels=tuple(channels))
        self.num_outputs, self.grid = num_outputs, grid
        self.level_dims = tuple(self.cnn.feature_info.channels())

    @property
    def patch_size(self) -> int:
        return self.grid

    def forward(self, images: torch.Tensor) -> list[torch.Tensor]:
        grid = (images.shape[-2] // self.grid, images.shape[-1] // self.grid)
        return [F.interpolate(level, size=grid, mode="bilinear", align_corners=False)
                for level in self.cnn(images)]
