"""MonoGlass3D: its configuration, the network, and the paper's variants as factories.

Sizes chosen here (the paper gives only the 256 channels and the totals):
- fusion stage (one per encoder level, x3): 1x1 reduction to 256, one 3x3 refinement, a
  centerness branch of two 3x3 convolutions, one 3x3 convolution per segmentation / plane branch,
  1x1 prediction heads; GroupNorm(32) + ReLU after every convolution;
- attention: 8 heads, feed-forward width 2048, pre-norm, no dropout; segmentation
  self-attention 3 layers at 512 (F_s and F_p concatenated; 256 in seg-only), plane encoder
  3 layers and plane decoder (cross-attention) 4 layers at 256;
- upsampling heads: transpose convolutions 256 -> 128 -> 64 -> 32 (x8), 3x3 prediction, bilinear
  x1.75 to exactly H x W.
Resulting counts (paper in brackets): full 52.46M (52.43M), seg-only 34.08M (34.0M), backbone
22.06M (22.06M). The ablation rows come out as: without AF 48.92M (48.56M), without AF and SA
35.38M (38.97M), base 29.07M (31.15M), without cascades 46.34M (45.87M). The flags put the plane
encoder under SA ("self-attention layers") and the decoder under CA; the paper does not say how
it split its counts, and its SA row (9.59M) is about the segmentation self-attention alone.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path

import torch
from torch import nn

from synthglass.errors import UserError
from synthglass.model.attention import GlassAttention
from synthglass.model.backbone import DinoV2Backbone, init_backbone_weights
from synthglass.model.conv_backbone import ConvBackbone
from synthglass.model.fusion import AdaptiveFusion, StageOutput
from synthglass.model.heads import UpsamplingHead, plane_activation

ENCODERS = ("dinov2", "cnn")
IMAGENET_MEAN = (0.485, 0.456, 0.406)
IMAGENET_STD = (0.229, 0.224, 0.225)


@dataclass(frozen=True)
class MonoGlass3DConfig:
    """Architecture of MonoGlass3D. The defaults are the paper's full model (`full()`)."""

    predict_plane: bool = True
    """Plane regression layers (fusion plane branches, plane transformer, plane head). False is the
    segmentation-only model of the paper's GDD/GSD tables."""
    adaptive_fusion: bool = True
    """Centerness branch and (1 - C) gating in every fusion stage (ablation column AF)."""
    self_attention: bool = True
    """Segmentation self-attention and the plane transformer encoder (ablation column SA)."""
    cross_attention: bool = True
    """Plane transformer decoder, segmentation features as queries (ablation column CA)."""
    cascades: bool = True
    """A fusion stage on each of the last `encoder_levels` blocks, each fed the previous stage's
    predictions; False keeps only the stage on the last block (ablation column Cascades)."""
    encoder_levels: int = 3
    """Number of last encoder blocks used (the paper: the last three)."""
    channels: int = 256
    """Width of the fusion, attention and head features (the paper: 256)."""
    encoder: str = "dinov2"
    """"dinov2": the paper's ViT (sizes below); "cnn": a timm ResNet from scratch (`cnn_name`,
    `cnn_channels`; model/conv_backbone.py), the CPU-scale study's departure."""
    cnn_name: str = "resnet18d"
    """timm ResNet of the "cnn" encoder."""
    cnn_channels: tuple[int, ...] = (32, 64, 128, 256)
    """Widths of its four stages (timm's resnet18d: 64, 128, 256, 512)."""
    cnn_grid: int = 14
    """Pixels per cell of the "cnn" encoder's fusion grid (its levels are resampled to H/g x W/g;
    H and W must be multiples of g). 14 is the ViT's patch grid; the ViT ignores this."""
    backbone_embed_dim: int | None = None
    """ViT width override (None: ViT-S's 384). The small and tiny variants set these three."""
    backbone_depth: int | None = None
    """Encoder depth override (None: 12 blocks)."""
    backbone_heads: int | None = None
    """Encoder attention heads override (None: 6)."""
    refine_convs: int = 1
    """3x3 convolutions refining the reduced features plus the previous predictions."""
    centerness_convs: int = 2
    """3x3 convolutions of the centerness branch."""
    branch_convs: int = 1
    """3x3 convolutions of each of the segmentation and plane branches."""
    attention_heads: int = 8
    """Heads of every transformer layer."""
    seg_attention_layers: int = 3
    """Segmentation self-attention layers."""
    plane_encoder_layers: int = 3
    """Plane transformer encoder (self-attention) layers."""
    plane_decoder_layers: int = 4
    """Plane transformer decoder (cross-attention) layers."""
    ffn_dim: int = 2048
    """Feed-forward width of the transformer layers."""
    dropout: float = 0.0
    """Dropout of the transformer feed-forward and residual branches (not given in the paper; 0
    as in Mask2Former's transformer decoder)."""
    upsample_widths: tuple[int, ...] = (128, 64, 32)
    """Output widths of the stride-2 transpose convolutions of each upsampling head."""
    offset_scale: float = 5.0
    """d = offset_scale x (linear head output), metres (the paper: 5)."""
    norm_groups: int = 32
    """GroupNorm groups (reduced to a divisor of the width where needed)."""
    normalize_input: bool = True
    """The model normalises [0, 1] RGB input with the ImageNet mean and std itself; False when the
    data pipeline has already done so."""

    def __post_init__(self):
        object.__setattr__(self, "upsample_widths", tuple(self.upsample_widths))  # a YAML list
        object.__setattr__(self, "cnn_channels", tuple(self.cnn_channels))
        if self.encoder not in ENCODERS:
            raise ValueError(f"encoder = {self.encoder!r}: allowed {list(ENCODERS)}")
        if self.channels % 4 or self.channels % self.attention_heads:
            raise ValueError(
                f"channels ({self.channels}) must be divisible by 4 (position encoding) and by "
                f"attention_heads ({self.attention_heads})"
            )
        if self.cnn_grid < 1:
            raise ValueError(f"cnn_grid must be at least 1 pixel, got {self.cnn_grid}")
        if self.encoder_levels < 1:
            raise ValueError(f"encoder_levels must be at least 1, got {self.encoder_levels}")

    def replace(self, **changes) -> "MonoGlass3DConfig":
        """A copy with some fields changed; unknown names raise TypeError."""
        return dataclasses.replace(self, **changes)


def full_config(**changes) -> MonoGlass3DConfig:
    """The paper's full model (52.43M parameters in its ablation table)."""
    return MonoGlass3DConfig(**changes)


def seg_only_config(**changes) -> MonoGlass3DConfig:
    """Plane layers disabled: the paper's glass segmentation model (34.0M, GDD/GSD tables)."""
    return MonoGlass3DConfig(predict_plane=False, **changes)


def tiny_config(**changes) -> MonoGlass3DConfig:
    """Same code path as `full`, small sizes: for tests (a few hundred thousand parameters)."""
    sizes = dict(
        backbone_embed_dim=48, backbone_depth=3, backbone_heads=2, channels=32, norm_groups=8,
        attention_heads=2, seg_attention_layers=1, plane_encoder_layers=1, plane_decoder_layers=1,
        ffn_dim=64, upsample_widths=(16, 16, 8),
    )
    sizes.update(changes)
    return MonoGlass3DConfig(**sizes)


def small_config(**changes) -> MonoGlass3DConfig:
    """Same code path as `full` at reduced widths and depths, for training from scratch on a CPU
    (the CPU-scale study): a ViT of width 192 and 5 blocks, fusion and attention at 64 channels,
    3.75M parameters, sized for speed at 224x182 on 2 cores (its training throughput: BENCHMARKS.md,
    "The small variant at 224 x 182")."""
    sizes = dict(
        backbone_embed_dim=192, backbone_depth=5, backbone_heads=3, channels=64, norm_groups=16,
        attention_heads=4, seg_attention_layers=2, plane_encoder_layers=1, plane_decoder_layers=2,
        ffn_dim=256, upsample_widths=(32, 16, 8),
    )
    sizes.update(changes)
    return MonoGlass3DConfig(**sizes)


def small_cnn_config(**changes) -> MonoGlass3DConfig:
    """The small variant with a convolutional encoder in place of the ViT (a timm resnet18d at half
    width, 2.83M parameters of 3.97M): the CPU-scale study's departure, since a ViT of this size
    learns less from scratch at this scale (docs/study/cpu/README.md, "Recipe")."""
    sizes = dict(encoder="cnn", cnn_name="resnet18d", cnn_channels=(32, 64, 128, 256))
    sizes.update(changes)
    return small_config(**sizes)


VARIANTS = {"full": full_config, "seg-only": seg_only_config, "small": small_config,
            "small-cnn": small_cnn_config, "tiny": tiny_config}
"""Variant name (as the CLI spells it) -> config factory."""


class MonoGlass3D(nn.Module):
    """Glass segmentation and per-pixel plane regression from one RGB image.

    Input: images (B, 3, H, W), RGB in [0, 1] (ImageNet-normalised instead when
    `config.normalize_input` is False), H and W multiples of 14 (training size 504 x 630).
    Output dict, h x w = H/14 x W/14 (H/g x W/g for the cnn encoder, g = cnn_grid), S = number of
    fusion stages (3; 1 without cascades):
    - "seg_logits": (B, 1, H, W) final glass logits (sigmoid: probability);
    - "plane": (B, 3, H, W) final (theta1 [rad], theta2 [rad], d [m]) per pixel, the plane
      n . X + d = 0 with n = (cos t1 sin t2, sin t1, -cos t1 cos t2) in the camera frame;
    - "stage_centerness_logits": S tensors (B, 1, h, w), centerness logits (empty without AF);
    - "stage_seg_logits": S tensors (B, 1, h, w), glass logits;
    - "stage_plane": S tensors (B, 3, h, w), (theta1, theta2, d) as above.
    The plane keys are absent when `config.predict_plane` is False. Angles are tanh x pi/2 in
    (-pi/2, pi/2); d is unbounded (offset_scale x a linear output).

    The backbone starts randomly initialised; see `init_backbone_weights` or the factories.
    """

    def __init__(self, config: MonoGlass3DConfig | None = None):
        super().__init__()
        self.config = config = config or MonoGlass3DConfig()
        stages = config.encoder_levels if config.cascades else 1
        if config.encoder == "cnn":
            self.backbone = ConvBackbone(config.cnn_name, config.cnn_channels, num_outputs=stages,
                                         grid=config.cnn_grid)
            level_dims = self.backbone.level_dims
        else:
            self.backbone = DinoV2Backbone(
                config.backbone_embed_dim, config.backbone_depth, config.backbone_heads, num_outputs=stages
            )
            level_dims = (self.backbone.embed_dim,) * stages
        self.fusion = nn.ModuleList(
            AdaptiveFusion(
                level_dims[index], config.channels, with_previous=index > 0,
                adaptive=config.adaptive_fusion, predict_plane=config.predict_plane,
                refine_convs=config.refine_convs, branch_convs=config.branch_convs,
                centerness_convs=config.centerness_convs, offset_scale=config.offset_scale,
                groups=config.norm_groups,
            )
            for index in range(stages)
        )
        self.attention = GlassAttention(
            config.channels, config.predict_plane, config.self_attention, config.cross_attention,
            config.attention_heads, config.seg_attention_layers, config.plane_encoder_layers,
            config.plane_decoder_layers, config.ffn_dim, config.dropout,
        )
        heads = {"seg": UpsamplingHead(config.channels, 1, config.upsample_widths, config.norm_groups)}
        if config.predict_plane:
            heads["plane"] = UpsamplingHead(config.channels, 3, config.upsample_widths, config.norm_groups)
        self.heads = nn.ModuleDict(heads)
        self.register_buffer("pixel_mean", torch.tensor(IMAGENET_MEAN).view(1, 3, 1, 1), persistent=False)
        self.register_buffer("pixel_std", torch.tensor(IMAGENET_STD).view(1, 3, 1, 1), persistent=False)

    def forward(self, images: torch.Tensor) -> dict[str, torch.Tensor | list[torch.Tensor]]:
        if images.ndim != 4 or images.shape[1] != 3:
            raise ValueError(f"expected images (B, 3, H, W), got {tuple(images.shape)}")
        height, width = images.shape[-2:]
        patch = self.backbone.patch_size
        if height % patch or width % patch:
            raise ValueError(f"image height and width must be multiples of {patch}, got {height} x {width}")
        if self.config.normalize_input:
            images = (images - self.pixel_mean) / self.pixel_std
        stages: list[StageOutput] = []
        previous = None
        for fusion, features in zip(self.fusion, self.backbone(images)):
            previous = fusion(features, previous)
            stages.append(previous)
        seg_features, plane_features = self.attention(previous.seg_features, previous.plane_features)
        output = {
            "seg_logits": self.heads["seg"](seg_features, (height, width)),
            "stage_centerness_logits": [
                s.centerness_logits for s in stages if s.centerness_logits is not None
            ],
            "stage_seg_logits": [s.seg_logits for s in stages],
        }
        if self.config.predict_plane:
            raw = self.heads["plane"](plane_features, (height, width))
            output["plane"] = plane_activation(raw, self.config.offset_scale)
            output["stage_plane"] = [s.plane for s in stages]
        return output

    def parameter_counts(self) -> dict[str, int]:
        """Parameters by part: backbone, fusion, attention, heads, total."""
        counts = {
            part: sum(p.numel() for p in getattr(self, part).parameters())
            for part in ("backbone", "fusion", "attention", "heads")
        }
        counts["total"] = sum(p.numel() for p in self.parameters())
        return counts

    def decoder_parameters(self):
        """Every parameter outside the backbone (the paper trains them at a 10x learning rate)."""
        for name, parameter in self.named_parameters():
            if not name.startswith("backbone."):
                yield parameter


def build(variant: str, backbone_weights: str | Path | None = None, **changes) -> MonoGlass3D:
    """Model of a named variant ("full", "seg-only", "tiny") with `changes` to its config; loads
    the backbone from a local checkpoint, or warns that it stays random when None."""
    if variant not in VARIANTS:
        raise ValueError(f"unknown variant {variant!r}; choose one of {', '.join(VARIANTS)}")
    model = MonoGlass3D(VARIANTS[variant](**changes))
    init_encoder(model, backbone_weights)
    return model


def init_encoder(model: MonoGlass3D, backbone_weights: str | Path | None) -> None:
    """Load the ViT encoder's weights from a local checkpoint (or warn that it stays random); a
    convolutional encoder always starts from scratch, and naming weights for it is a UserError."""
    if model.config.encoder == "cnn":
        if backbone_weights is not None:
            raise UserError(f"backbone_weights = {backbone_weights}: the convolutional encoder (encoder: cnn) "
                            "starts from scratch; set model.backbone_weights to null")
        return
    init_backbone_weights(model.backbone, backbone_weights)


def full(backbone_weights: str | Path | None = None, **changes) -> MonoGlass3D:
    """The paper's full model; ablation rows are `full(adaptive_fusion=False)` and the like."""
    return build("full", backbone_weights, **changes)


def seg_only(backbone_weights: str | Path | None = None, **changes) -> MonoGlass3D:
    """The segmentation-only model (plane layers disabled)."""
    return build("seg-only", backbone_weights, **changes)


def tiny(backbone_weights: str | Path | None = None, **changes) -> MonoGlass3D:
    """The tiny test model (tiny ViT, same code path)."""
    return build("tiny", backbone_weights, **changes)
