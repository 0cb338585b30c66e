"""Adaptive fusion with centerness (paper section "Adaptive Feature Fusion with Centerness").

One `AdaptiveFusion` stage per encoder level: it reduces the encoder tokens to `channels`,
concatenates the previous stage's predictions (the cascade), refines with convolutions, predicts
centerness first, gates the segmentation and plane features by (1 - C) (eq. 7, `eq:fusion`) and
predicts segmentation and plane parameters at H/14 x W/14.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch
from torch import nn

from synthglass.model.heads import ConvNormAct, plane_activation


@dataclass
class StageOutput:
    """What one fusion stage predicts, all at the encoder grid h x w = H/14 x W/14.

    centerness_logits: (B, 1, h, w) logits of C, or None without adaptive fusion.
    seg_logits: (B, 1, h, w) glass logits.
    plane: (B, 3, h, w) (theta1 [rad], theta2 [rad], d [m]), or None in the segmentation-only model.
    seg_features, plane_features: (B, channels, h, w) gated features F_s, F_p (plane: or None).
    """

    centerness_logits: torch.Tensor | None
    seg_logits: torch.Tensor
    plane: torch.Tensor | None
    seg_features: torch.Tensor
    plane_features: torch.Tensor | None

    def cascade_input(self, offset_scale: float) -> torch.Tensor:
        """The predictions handed to the next stage, (B, k, h, w), each scaled to about [-1, 1]:
        sigmoid(C), sigmoid(s), theta1 / (pi/2), theta2 / (pi/2), d / offset_scale."""
        parts = []
        if self.centerness_logits is not None:
            parts.append(torch.sigmoid(self.centerness_logits))
        parts.append(torch.sigmoid(self.seg_logits))
        if self.plane is not None:
            scale = self.plane.new_tensor([2 / math.pi, 2 / math.pi, 1 / offset_scale])
            parts.append(self.plane * scale.view(1, 3, 1, 1))
        return torch.cat(parts, dim=1)


def cascade_channels(adaptive: bool, predict_plane: bool) -> int:
    """Number of channels of `StageOutput.cascade_input`."""
    return int(adaptive) + 1 + 3 * int(predict_plane)


class AdaptiveFusion(nn.Module):
    """One cascade stage: encoder map (B, E, h, w) [+ previous StageOutput] -> StageOutput.

    adaptive=False is the ablation without AF: no centerness branch and no (1 - C) gating; the
    previous stage's segmentation and plane predictions are still concatenated (the cascade).
    The first stage has no previous stage (`with_previous=False`).
    """

    def __init__(
        self,
        in_channels: int,
        channels: int,
        with_previous: bool,
        adaptive: bool,
        predict_plane: bool,
        refine_convs: int,
        branch_convs: int,
        centerness_convs: int,
        offset_scale: float,
        groups: int,
    ):
        super().__init__()
        self.adaptive = adaptive
        self.offset_scale = offset_scale
        self.reduce = ConvNormAct(in_channels, channels, kernel_size=1, groups=groups)
        previous = cascade_channels(adaptive, predict_plane) if with_previous else 0
        self.refine = _conv_stack(channels + previous, channels, refine_convs, groups)
        if adaptive:
            self.centerness_branch = _conv_stack(channels, channels, centerness_convs, groups)
            self.centerness_head = nn.Conv2d(channels, 1, kernel_size=1)
        self.seg_branch = _conv_stack(channels, channels, branch_convs, groups)
        self.seg_head = nn.Conv2d(channels, 1, kernel_size=1)
        if predict_plane:
            self.plane_branch = _conv_stack(channels, channels, branch_convs, groups)
            self.plane_head = nn.Conv2d(channels, 3, kernel_size=1)
        self.predict_plane = predict_plane

    def forward(self, features: torch.Tensor, previous: StageOutput | None) -> StageOutput:
        x = self.reduce(features)
        if previous is not None:
            x = torch.cat([x, previous.cascade_input(self.offset_scale)], dim=1)
        x = self.refine(x)
        centerness_logits = None
        if self.adaptive:
            centerness_logits = self.centerness_head(self.centerness_branch(x))
            # eq. 7: attenuate the glass interior, keep the context near the boundaries.
            gate = 1.0 - torch.sigmoid(centerness_logits)
        seg_features = self.seg_branch(x)
        if self.adaptive:
            seg_features = seg_features * gate
        plane = plane_features = None
        if self.predict_plane:
            plane_features = self.plane_branch(x)
            if self.adaptive:
                plane_features = plane_features * gate
            plane = plane_activation(self.plane_head(plane_features), self.offset_scale)
        return StageOutput(
            centerness_logits=centerness_logits,
            seg_logits=self.seg_head(seg_features),
            plane=plane,
            seg_features=seg_features,
            plane_features=plane_features,
        )


def _conv_stack(in_channels: int, channels: int, count: int, groups: int) -> nn.Sequential:
    """`count` 3 x 3 ConvNormAct blocks (count >= 1), the first one changing the width."""
    if count < 1:
        raise ValueError(f"a convolution stack needs at least one layer, got {count}")
    blocks = [ConvNormAct(in_channels if i == 0 else channels, channels, 3, groups) for i in range(count)]
    return nn.Sequential(*blocks)
