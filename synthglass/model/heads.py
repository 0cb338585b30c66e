"""Building blocks shared by the fusion stages and the final heads: conv blocks, the plane
activation and the transpose-convolution upsampling head."""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F
from torch import nn


class ConvNormAct(nn.Sequential):
    """k x k convolution (same padding, no bias), GroupNorm, ReLU.

    GroupNorm rather than BatchNorm: the paper trains at 630 x 504 with a few images per GPU, where
    batch statistics are noisy; GroupNorm does not depend on the batch.
    """

    def __init__(self, in_channels: int, out_channels: int, kernel_size: int = 3, groups: int = 32):
        super().__init__(
            nn.Conv2d(in_channels, out_channels, kernel_size, padding=kernel_size // 2, bias=False),
            nn.GroupNorm(math.gcd(groups, out_channels), out_channels),
            nn.ReLU(inplace=True),
        )


def plane_activation(raw: torch.Tensor, offset_scale: float) -> torch.Tensor:
    """Raw head output (B, 3, h, w) -> (theta1, theta2, d): angles tanh x pi/2, d linear x scale.

    d stays unbounded (a bounded activation would cap the depth; glass reaches 17.76 m in the
    paper's data); the scale (paper: 5) only sets its initial range.
    """
    angles = torch.tanh(raw[:, :2]) * (math.pi / 2)
    return torch.cat([angles, raw[:, 2:] * offset_scale], dim=1)


class UpsamplingHead(nn.Module):
    """Feature map (B, C, h, w) at 1/14 -> prediction (B, out_channels, H, W) at the input size.

    Three stride-2 transpose convolutions (kernel 4, each followed by GroupNorm and ReLU) bring the
    map to 8h x 8w, a 3 x 3 convolution predicts `out_channels` there, and a bilinear resize of
    that prediction (x 1.75) lands on exactly H x W = 14h x 14w: x14 is not a power of two, and
    doing the last step on the few predicted channels keeps full-resolution work negligible.
    """

    def __init__(self, in_channels: int, out_channels: int, widths: tuple[int, ...], groups: int = 32):
        super().__init__()
        layers: list[nn.Module] = []
        channels = in_channels
        for width in widths:
            layers += [
                nn.ConvTranspose2d(channels, width, kernel_size=4, stride=2, padding=1, bias=False),
                nn.GroupNorm(math.gcd(groups, width), width),
                nn.ReLU(inplace=True),
            ]
            channels = width
        self.upsample = nn.Sequential(*layers)
        self.predict = nn.Conv2d(channels, out_channels, kernel_size=3, padding=1)

    def forward(self, features: torch.Tensor, size: tuple[int, int]) -> torch.Tensor:
        prediction = self.predict(self.upsample(features))
        if tuple(prediction.shape[-2:]) != tuple(size):
            prediction = F.interpolate(prediction, size=size, mode="bilinear", align_corners=False)
        return prediction
