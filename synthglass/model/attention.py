"""Attention layers after the last fusion stage (paper sections "Framework Overview" and
"Plane Parameter Regression").

Segmentation: the last stage's F_s and F_p, concatenated (2C channels; C in the segmentation-only
model), plus a sine position encoding, go through self-attention (a transformer encoder) and a
linear projection back to C channels: the refined segmentation features.
Planes: F_p plus the position encoding goes through a transformer encoder (self-attention), then
a transformer decoder whose queries are the refined segmentation features (plus the position
encoding) cross-attends to it: the refined plane features, on the query grid.
Transformer layers are pre-norm (more stable to train from scratch on top of a pretrained
encoder), with GELU feed-forward blocks, dropout on the residual branches and a final LayerNorm
per stack; attention runs through `torch.nn.functional.scaled_dot_product_attention` (fused
kernels on CPU and GPU).
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F
from torch import nn


def sine_position_encoding(channels: int, height: int, width: int, like: torch.Tensor) -> torch.Tensor:
    """2D sine-cosine position encoding (1, height * width, channels), row-major tokens.

    Half the channels encode the row, half the column, with coordinates normalised to [0, 2 pi]
    so that grids of any size (any input H, W) get encodings of the same range. Needs channels
    divisible by 4.
    """
    if channels % 4:
        raise ValueError(f"position encoding needs channels divisible by 4, got {channels}")
    quarter = channels // 4
    exponents = torch.arange(quarter, device=like.device, dtype=torch.float32) / quarter
    frequencies = 1.0 / (10000.0**exponents)

    def encode(count: int) -> torch.Tensor:  # (count, 2 * quarter)
        position = (torch.arange(count, device=like.device, dtype=torch.float32) + 0.5) / count * 2 * math.pi
        angles = position[:, None] * frequencies[None, :]
        return torch.cat([angles.sin(), angles.cos()], dim=1)

    rows = encode(height)[:, None, :].expand(height, width, 2 * quarter)
    columns = encode(width)[None, :, :].expand(height, width, 2 * quarter)
    encoding = torch.cat([rows, columns], dim=-1).reshape(1, height * width, channels)
    return encoding.to(like.dtype)


class MultiHeadAttention(nn.Module):
    """Multi-head attention over token sequences (B, N, d) via `scaled_dot_product_attention`.

    No dropout on the attention weights: it would force the math kernel (a full N x N matrix per
    head, about 5x slower on CPU at N = 1620 tokens) instead of the fused one.
    """

    def __init__(self, d_model: int, heads: int):
        super().__init__()
        if d_model % heads:
            raise ValueError(f"d_model {d_model} is not divisible by {heads} heads")
        self.heads = heads
        self.query = nn.Linear(d_model, d_model)
        self.key_value = nn.Linear(d_model, 2 * d_model)
        self.out = nn.Linear(d_model, d_model)

    def forward(self, queries: torch.Tensor, context: torch.Tensor) -> torch.Tensor:
        batch, count, d_model = queries.shape

        def split(x: torch.Tensor) -> torch.Tensor:  # (B, N, d) -> (B, heads, N, d / heads)
            return x.reshape(batch, -1, self.heads, d_model // self.heads).transpose(1, 2)

        key, value = self.key_value(context).chunk(2, dim=-1)
        attended = F.scaled_dot_product_attention(split(self.query(queries)), split(key), split(value))
        return self.out(attended.transpose(1, 2).reshape(batch, count, d_model))


class FeedForward(nn.Sequential):
    def __init__(self, d_model: int, ffn_dim: int, dropout: float):
        super().__init__(
            nn.Linear(d_model, ffn_dim), nn.GELU(), nn.Dropout(dropout), nn.Linear(ffn_dim, d_model)
        )


class SelfAttentionLayer(nn.Module):
    """Pre-norm transformer encoder layer: x + SA(LN x), then x + FFN(LN x)."""

    def __init__(self, d_model: int, heads: int, ffn_dim: int, dropout: float):
        super().__init__()
        self.attention_norm = nn.LayerNorm(d_model)
        self.attention = MultiHeadAttention(d_model, heads)
        self.ffn_norm = nn.LayerNorm(d_model)
        self.ffn = FeedForward(d_model, ffn_dim, dropout)
        self.dropout = nn.Dropout(dropout)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        normed = self.attention_norm(x)
        x = x + self.dropout(self.attention(normed, normed))
        return x + self.dropout(self.ffn(self.ffn_norm(x)))


class CrossAttentionLayer(nn.Module):
    """Pre-norm transformer decoder layer: queries self-attend, then attend to the memory, then FFN."""

    def __init__(self, d_model: int, heads: int, ffn_dim: int, dropout: float):
        super().__init__()
        self.self_attention_norm = nn.LayerNorm(d_model)
        self.self_attention = MultiHeadAttention(d_model, heads)
        self.cross_attention_norm = nn.LayerNorm(d_model)
        self.cross_attention = MultiHeadAttention(d_model, heads)
        self.ffn_norm = nn.LayerNorm(d_model)
        self.ffn = FeedForward(d_model, ffn_dim, dropout)
        self.dropout = nn.Dropout(dropout)

    def forward(self, queries: torch.Tensor, memory: torch.Tensor) -> torch.Tensor:
        normed = self.self_attention_norm(queries)
        queries = queries + self.dropout(self.self_attention(normed, normed))
        queries = queries + self.dropout(self.cross_attention(self.cross_attention_norm(queries), memory))
        return queries + self.dropout(self.ffn(self.ffn_norm(queries)))


class TransformerEncoder(nn.Module):
    """`layers` SelfAttentionLayers and a final LayerNorm: tokens (B, N, d) -> (B, N, d)."""

    def __init__(self, d_model: int, heads: int, layers: int, ffn_dim: int, dropout: float):
        super().__init__()
        self.layers = nn.ModuleList(
            SelfAttentionLayer(d_model, heads, ffn_dim, dropout) for _ in range(layers)
        )
        self.norm = nn.LayerNorm(d_model)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        for layer in self.layers:
            x = layer(x)
        return self.norm(x)


class TransformerDecoder(nn.Module):
    """`layers` CrossAttentionLayers and a final LayerNorm: (queries (B, N, d), memory (B, M, d))
    -> (B, N, d). The memory is used as given (the encoder's output is already normalised)."""

    def __init__(self, d_model: int, heads: int, layers: int, ffn_dim: int, dropout: float):
        super().__init__()
        self.layers = nn.ModuleList(
            CrossAttentionLayer(d_model, heads, ffn_dim, dropout) for _ in range(layers)
        )
        self.norm = nn.LayerNorm(d_model)

    def forward(self, queries: torch.Tensor, memory: torch.Tensor) -> torch.Tensor:
        for layer in self.layers:
            queries = layer(queries, memory)
        return self.norm(queries)


class GlassAttention(nn.Module):
    """(F_s, F_p) of the last stage, (B, C, h, w) each -> refined (seg, plane) features, same shape.

    Flags (the paper's ablation rows): `self_attention` off skips the segmentation self-attention
    (seg features = F_s) and the plane encoder; `cross_attention` off skips the decoder (plane
    features = the plane encoder output, or F_p). `predict_plane` off (segmentation-only model)
    drops every plane layer and self-attends F_s alone; the plane output is then None.
    """

    def __init__(
        self,
        channels: int,
        predict_plane: bool,
        self_attention: bool,
        cross_attention: bool,
        heads: int,
        seg_layers: int,
        plane_encoder_layers: int,
        plane_decoder_layers: int,
        ffn_dim: int,
        dropout: float,
    ):
        super().__init__()
        self.channels = channels
        self.predict_plane = predict_plane
        self.seg_width = 2 * channels if predict_plane else channels
        self.seg_self_attention = self.seg_projection = None
        self.plane_encoder = self.plane_decoder = None
        if self_attention and seg_layers > 0:
            self.seg_self_attention = TransformerEncoder(self.seg_width, heads, seg_layers, ffn_dim, dropout)
            if self.seg_width != channels:
                self.seg_projection = nn.Linear(self.seg_width, channels)
        if predict_plane and self_attention and plane_encoder_layers > 0:
            self.plane_encoder = TransformerEncoder(channels, heads, plane_encoder_layers, ffn_dim, dropout)
        if predict_plane and cross_attention and plane_decoder_layers > 0:
            self.plane_decoder = TransformerDecoder(channels, heads, plane_decoder_layers, ffn_dim, dropout)

    def forward(
        self, seg_features: torch.Tensor, plane_features: torch.Tensor | None
    ) -> tuple[torch.Tensor, torch.Tensor | None]:
        batch, channels, height, width = seg_features.shape

        def tokens(x: torch.Tensor) -> torch.Tensor:  # (B, C, h, w) -> (B, h w, C)
            return x.flatten(2).transpose(1, 2)

        def grid(x: torch.Tensor) -> torch.Tensor:  # (B, h w, C) -> (B, C, h, w)
            return x.transpose(1, 2).reshape(batch, -1, height, width)

        encoding = sine_position_encoding(channels, height, width, seg_features)
        if self.seg_self_attention is not None:
            joint = seg_features if plane_features is None else torch.cat([seg_features, plane_features], 1)
            joint_encoding = sine_position_encoding(self.seg_width, height, width, seg_features)
            refined = self.seg_self_attention(tokens(joint) + joint_encoding)
            if self.seg_projection is not None:
                refined = self.seg_projection(refined)
            seg_tokens = refined
        else:
            seg_tokens = tokens(seg_features)
        if plane_features is None:
            return grid(seg_tokens), None
        plane_tokens = tokens(plane_features) + encoding
        if self.plane_encoder is not None:
            plane_tokens = self.plane_encoder(plane_tokens)
        if self.plane_decoder is not None:
            plane_tokens = self.plane_decoder(seg_tokens + encoding, plane_tokens)
        return grid(seg_tokens), grid(plane_tokens)
