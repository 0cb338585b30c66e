"""Training losses of MonoGlass3D (paper section "Loss Function", eqs. 8-12).

L = L_c + L_s + L_p (eq. 8, `eq:loss_overall`), each a stage-weighted sum (eq. 12):
- L_c: BCE of the centerness logits of the cascade stages against the soft centerness map;
- L_s = 0.5 BCE + soft IoU loss (eq. 9, `eq:seg_loss`), at every stage and the final output;
- L_p = L_param + L_dist (eq. 10, `eq:plane_loss`) per glass pixel, averaged per instance (plane
  id) and then over the instances of an image (eq. 11, `eq:plane_loss_norm`), at every stage and
  the final output. The ablation's L_depth (|z - z*|) can replace L_dist.
`monoglass3d_loss(output, batch, config)` returns a dict of named terms (see there).

The plane distance loss, per glass pixel with ray r = K^-1 [u, v, 1]^T:
P = t r is where the ray meets the predicted plane (n, d) (t clamped, see `LossConfig`), then
projected onto that plane so that it lies on it exactly whatever the clamp did. Four points
Q = P +- s e1, P +- s e2 lie on the predicted plane, s = `distance_spacing_m` (1 m, as the
reference code), with e1 the unit projection of the ground-truth normal n* onto the predicted
plane and e2 = n x e1. Their signed distances to the ground-truth plane are a + s sin(phi) (twice
with a sign) and a (twice), where a = n* . P + d* and sin(phi) = |n x n*|. So:
- "absolute" (default, the paper's "sum of the distances"): 2|a| + |a + s sin phi| + |a - s sin phi|;
- "squared" (basis-free: the same for any orthonormal in-plane pair): 4 a^2 + 2 s^2 sin^2 phi.
Both are built from the two planes and the ray only (no camera axes, unlike the reference code),
so they do not change when planes and rays are rotated together, and they are finite for every
normal, including n = (0, 0, -1), where the reference code's in-plane directions divide by zero.
Note the absolute form senses the tilt only where the four points straddle the ground-truth plane
(|a| < s sin phi); L_param supervises the angles everywhere.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import torch
import torch.nn.functional as F

from synthglass.model.plane_ops import normal_from_angles, pixel_rays, ray_plane_depth

@dataclass(frozen=True)
class LossConfig:
    """Weights and settings of the MonoGlass3D loss (embedded in the training config).

    Choices the paper does not state, made here:
    - Resolution: every stage's predictions (H/14 x W/14) are resized bilinearly to the labels'
      H x W before any term is computed, so masks, plane ids and rays are used exactly as
      labelled, with the batch's K, and no label is ever resampled.
    - Centerness target: the ground-truth centerness C in [0, 1] itself, as a soft BCE target
      (zero gradient exactly at sigmoid(logit) = C), over all labelled pixels (C = 0 off glass).
    - BCE terms average over labelled pixels of the batch; the IoU loss is per image, then
      averaged over images; plane terms follow eq. 11, averaged over images that have glass.
    - L_param per pixel is |d theta1| + |d theta2| + |d d| (radians and metres, summed).
    """

    seg_stage_weights: tuple[float, ...] = (0.1, 0.1, 0.2, 0.6)
    """L_s weights of stages 1, 2, 3 and the final output (eq. 12). With fewer stages (no
    cascades) the last ones are used: the final output always gets the last weight."""
    plane_stage_weights: tuple[float, ...] = (0.1, 0.1, 0.2, 0.6)
    """L_p weights of stages 1, 2, 3 and the final output (eq. 12), aligned like the above."""
    centerness_stage_weights: tuple[float, ...] = (0.2, 0.3, 0.5)
    """L_c weights of stages 1, 2, 3 (eq. 12; centerness exists only at the cascade stages)."""
    seg_bce_weight: float = 0.5
    """Weight of BCE in L_s (eq. 9)."""
    seg_iou_weight: float = 1.0
    """Weight of the soft IoU loss in L_s (eq. 9)."""
    iou_smooth: float = 1.0
    """Added to intersection and union (pixels): an image without glass still has a gradient."""
    plane_param_weight: float = 1.0
    """Weight of L_param in L_p (eq. 10)."""
    plane_geometry_weight: float = 1.0
    """Weight of L_dist (or L_depth) in L_p (eq. 10)."""
    plane_geometry: str = "distance"
    """"distance": L_dist (the paper); "depth": L_depth = |z - z*| on pixels with glass_depth > 0
    (the ablation row; z from the predicted plane, clamped as below)."""
    distance_kind: str = "absolute"
    """"absolute": sum of the four point-to-plane distances (directions from the planes, see the
    module docstring); "squared": sum of their squares (basis-free)."""
    distance_spacing_m: float = 1.0
    """Distance s, metres, of the four points from P along the in-plane directions."""
    min_ray_cosine: float = 1e-6
    """|n . r| is raised to at least this times |r| before dividing (a plane parallel to the ray)."""
    max_ray_depth_m: float = 100.0
    """|t| of the ray-plane intersection is clamped to this, metres (glass reaches 17.76 m)."""
    # Added after study results were cached: left out of their ids at its default (synthglass.identity).
    stage_label_stride: int = field(default=1, metadata={"added_later": True})
    """The cascade stages' terms (not the final output's) use every k-th labelled pixel in each
    direction: the labels at those pixels exactly (no label is resampled), the stage's prediction
    resized as always. 1: every pixel (as above). A stage predicts at H/14 x W/14, so k up to
    about 7 loses little; k = 4 cuts the loss's work by about 3x (BENCHMARKS.md, "Training step
    parts"). A project option for CPU training, not in the paper."""

    def __post_init__(self):
        for name in ("seg_stage_weights", "plane_stage_weights", "centerness_stage_weights"):
            object.__setattr__(self, name, tuple(float(w) for w in getattr(self, name)))  # a YAML list
        if self.plane_geometry not in ("distance", "depth"):
            raise ValueError(f"plane_geometry must be 'distance' or 'depth', got {self.plane_geometry!r}")
        if self.distance_kind not in ("absolute", "squared"):
            raise ValueError(f"distance_kind must be 'absolute' or 'squared', got {self.distance_kind!r}")
        if self.stage_label_stride < 1:
            raise ValueError(f"stage_label_stride must be at least 1, got {self.stage_label_stride}")


# ----------------------------------------------------------------------------- segmentation terms


def masked_bce_with_logits(logits: torch.Tensor, target: torch.Tensor, valid: torch.Tensor) -> torch.Tensor:
    """Mean BCE over valid pixels; logits, target (soft, in [0, 1]) and valid (bool) of one shape."""
    losses = F.binary_cross_entropy_with_logits(logits, target, reduction="none")
    weights = valid.to(losses.dtype)
    return (losses * weights).sum() / weights.sum().clamp(min=1.0)


def soft_iou_loss(
    prob: torch.Tensor, target: torch.Tensor, valid: torch.Tensor, smooth: float = 1.0
) -> torch.Tensor:
    """1 - soft IoU per image, averaged over images: probabilities, no threshold (differentiable).

    prob, target (B, H, W) in [0, 1], valid (B, H, W) bool. IoU = (sum p g + smooth) /
    (sum (p + g - p g) + smooth) over valid pixels; exactly 0 when p = g.
    """
    weights = valid.to(prob.dtype)
    intersection = (prob * target * weights).flatten(1).sum(1)
    union = ((prob + target - prob * target) * weights).flatten(1).sum(1)
    return (1.0 - (intersection + smooth) / (union + smooth)).mean()


# ----------------------------------------------------------------------------- plane terms


def plane_param_l1(pred: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    """Per pixel |d theta1| + |d theta2| + |d d|: (N, 3) (theta1, theta2, d) each -> (N,)."""
    return (pred - target).abs().sum(-1)


def plane_distance(
    pred_normal: torch.Tensor,
    pred_offset: torch.Tensor,
    gt_normal: torch.Tensor,
    gt_offset: torch.Tensor,
    rays: torch.Tensor,
    spacing: float = 1.0,
    kind: str = "absolute",
    min_ray_cosine: float = 1e-6,
    max_ray_depth: float = 100.0,
) -> torch.Tensor:
    """Per pixel plane distance loss L_dist (module docstring): normals (N, 3), offsets (N,),
    rays (N, 3) -> (N,). Finite, with finite gradients, for every input."""
    depth = ray_plane_depth(pred_normal, pred_offset, rays, min_ray_cosine, max_ray_depth)
    point = depth[:, None] * rays
    # Put P back on the predicted plane exactly (a clamped t leaves it off the plane).
    point = point - ((pred_normal * point).sum(-1) + pred_offset)[:, None] * pred_normal
    offset_error = (gt_normal * point).sum(-1) + gt_offset  # a: signed distance of P
    sin_squared = torch.linalg.cross(pred_normal, gt_normal).pow(2).sum(-1)
    if kind == "squared":
        return 4.0 * offset_error**2 + 2.0 * spacing**2 * sin_squared
    if kind != "absolute":
        raise ValueError(f"kind must be 'absolute' or 'squared', got {kind!r}")
    # sin(phi) = |n x n*|, with gradient 0 instead of nan at parallel planes (the inner where
    # keeps sqrt away from 0; its gradient times d|c|^2 stays bounded as |c| -> 0).
    positive = sin_squared > 0
    tilt = spacing * torch.where(positive, torch.where(positive, sin_squared, 1.0).sqrt(), 0.0)
    return 2.0 * offset_error.abs() + (offset_error + tilt).abs() + (offset_error - tilt).abs()


def instance_mean(
    pixel_loss: torch.Tensor, image_index: torch.Tensor, instance_id: torch.Tensor, batch_size: int
) -> torch.Tensor:
    """Eq. 11: mean over each instance's pixels, then over the instances of each image, then over
    the images that have any. pixel_loss (N,), image_index (N,) in [0, B), instance_id (N,) >= 1.
    Zero (still attached to the graph) when N = 0."""
    if pixel_loss.numel() == 0:
        return pixel_loss.sum()
    slots = int(instance_id.max()) + 1
    slot = image_index * slots + instance_id
    sums = pixel_loss.new_zeros(batch_size * slots).index_add(0, slot, pixel_loss)
    counts = torch.bincount(slot, minlength=batch_size * slots)
    present = counts > 0
    instance_means = sums[present] / counts[present].to(sums.dtype)
    image_of_instance = torch.div(torch.nonzero(present).squeeze(1), slots, rounding_mode="floor")
    image_sums = pixel_loss.new_zeros(batch_size).index_add(0, image_of_instance, instance_means)
    image_counts = torch.bincount(image_of_instance, minlength=batch_size)
    has_glass = image_counts > 0
    return (image_sums[has_glass] / image_counts[has_glass].to(image_sums.dtype)).mean()


def plane_loss_terms(plane: torch.Tensor, batch: dict, config: LossConfig, stride: int = 1) -> dict[str, torch.Tensor]:
    """L_param and L_dist (or L_depth) of one plane map (B, 3, H, W) at the labels' size, each
    normalised by eq. 11, on every `stride`-th pixel in each direction; returns
    {"param": ..., "dist" or "depth": ...}."""
    plane_id = batch["plane_id"]
    batch_size, height, width = plane_id.shape
    mask = (plane_id > 0) & batch["valid"].bool()
    rays = pixel_rays(batch["K"].to(plane.dtype), height, width)
    if stride > 1:
        plane_id, mask = _every(plane_id, stride), _every(mask, stride)
        rays, plane = rays[:, ::stride, ::stride], _every(plane, stride)
    image_index = torch.nonzero(mask)[:, 0]
    instance_id = plane_id[mask]
    pred = plane.permute(0, 2, 3, 1)[mask]  # (N, 3)
    target = _every(batch["plane_map"], stride).permute(0, 2, 3, 1)[mask].to(pred.dtype)
    terms = {"param": instance_mean(plane_param_l1(pred, target), image_index, instance_id, batch_size)}
    rays = rays[mask]
    pred_normal = normal_from_angles(pred[:, 0], pred[:, 1])
    if config.plane_geometry == "distance":
        gt_normal = normal_from_angles(target[:, 0], target[:, 1])
        distance = plane_distance(
            pred_normal, pred[:, 2], gt_normal, target[:, 2], rays, config.distance_spacing_m,
            config.distance_kind, config.min_ray_cosine, config.max_ray_depth_m,
        )
        terms["dist"] = instance_mean(distance, image_index, instance_id, batch_size)
    else:
        depth_target = _every(batch["glass_depth"], stride)[mask].to(pred.dtype)
        # Glass without a depth label (0: a slab's edge seen grazing, or the real data's gaps) is
        # left out of the means, not counted as a zero error.
        labelled = depth_target > 0
        depth = ray_plane_depth(pred_normal[labelled], pred[labelled, 2], rays[labelled],
                                config.min_ray_cosine, config.max_ray_depth_m)
        terms["depth"] = instance_mean((depth - depth_target[labelled]).abs(), image_index[labelled],
                                       instance_id[labelled], batch_size)
    return terms


# ----------------------------------------------------------------------------- the total


def _stage_weights(weights: tuple[float, ...], count: int, name: str) -> tuple[float, ...]:
    if count > len(weights):
        raise ValueError(f"{name} has {len(weights)} weights for {count} outputs")
    return tuple(weights[len(weights) - count:])


def _every(x: torch.Tensor, stride: int) -> torch.Tensor:
    """Every `stride`-th pixel of the last two dimensions (all of them for stride 1)."""
    return x if stride == 1 else x[..., ::stride, ::stride]


def _to_label_size(x: torch.Tensor, size: tuple[int, int]) -> torch.Tensor:
    """Float32 (plane geometry in half precision loses centimetres) and the labels' size."""
    x = x.float()
    if tuple(x.shape[-2:]) == tuple(size):
        return x
    return F.interpolate(x, size=size, mode="bilinear", align_corners=False)


def monoglass3d_loss(output: dict, batch: dict, config: LossConfig | None = None) -> dict[str, torch.Tensor]:
    """All loss terms of a MonoGlass3D output against a batch.

    output: the model's dict (`MonoGlass3D.forward`). batch: "glass_mask" (B, H, W) float 0/1,
    "valid" (B, H, W) bool, "centerness" (B, H, W) in [0, 1] (when the model predicts centerness),
    and for the plane terms "plane_id" (B, H, W) int64 (0 = none), "plane_map" (B, 3, H, W)
    (theta1, theta2, d), "K" (B, 3, 3) for the H x W image, "glass_depth" (B, H, W) (L_depth only).

    Returns scalar tensors: "total" = "centerness" + "seg" + "plane" (the stage-weighted L_c, L_s,
    L_p of eqs. 8 and 12); the stage-weighted parts "seg_bce", "seg_iou" (seg = 0.5 seg_bce +
    seg_iou), "plane_param", "plane_dist" or "plane_depth"; and every unweighted per-output term
    as "<term>@stage<k>" or "<term>@final" (e.g. "seg_iou@final"). Keys of parts a model does not
    have (centerness without AF, planes in the seg-only model) are absent.
    """
    config = config or LossConfig()
    valid = batch["valid"].bool()
    size = tuple(valid.shape[-2:])
    glass = batch["glass_mask"].float()
    terms: dict[str, torch.Tensor] = {}
    weighted: dict[str, torch.Tensor] = {}

    def add(name: str, output_name: str, value: torch.Tensor, weight: float) -> None:
        terms[f"{name}@{output_name}"] = value.detach()
        weighted[name] = weighted.get(name, 0.0) + weight * value

    seg_outputs = list(output["stage_seg_logits"]) + [output["seg_logits"]]
    names = [f"stage{k + 1}" for k in range(len(seg_outputs) - 1)] + ["final"]
    strides = [config.stage_label_stride] * (len(seg_outputs) - 1) + [1]  # the final output: every pixel
    seg_weights = _stage_weights(config.seg_stage_weights, len(seg_outputs), "seg_stage_weights")
    for name, logits, weight, k in zip(names, seg_outputs, seg_weights, strides):
        logits = _every(_to_label_size(logits, size)[:, 0], k)
        seen, target = _every(valid, k), _every(glass, k)
        add("seg_bce", name, masked_bce_with_logits(logits, target, seen), weight)
        add("seg_iou", name, soft_iou_loss(torch.sigmoid(logits), target, seen, config.iou_smooth), weight)

    centerness_outputs = list(output.get("stage_centerness_logits", []))
    if centerness_outputs:
        if "centerness" not in batch:
            raise KeyError("the model predicts centerness but the batch has no 'centerness' labels")
        target = batch["centerness"].to(glass.dtype)
        weights = _stage_weights(
            config.centerness_stage_weights, len(centerness_outputs), "centerness_stage_weights"
        )
        for name, logits, weight, k in zip(names, centerness_outputs, weights, strides):
            logits = _every(_to_label_size(logits, size)[:, 0], k)
            add("centerness", name, masked_bce_with_logits(logits, _every(target, k), _every(valid, k)), weight)

    if "plane" in output:
        plane_outputs = list(output["stage_plane"]) + [output["plane"]]
        weights = _stage_weights(config.plane_stage_weights, len(plane_outputs), "plane_stage_weights")
        for name, plane, weight, k in zip(names, plane_outputs, weights, strides):
            for term, value in plane_loss_terms(_to_label_size(plane, size), batch, config, k).items():
                add(f"plane_{term}", name, value, weight)

    losses = dict(weighted)
    losses["seg"] = config.seg_bce_weight * weighted["seg_bce"] + config.seg_iou_weight * weighted["seg_iou"]
    total = losses["seg"]
    if "centerness" in weighted:
        total = total + weighted["centerness"]
    if "plane_param" in weighted:
        geometry = weighted.get("plane_dist", weighted.get("plane_depth"))
        losses["plane"] = (
            config.plane_param_weight * weighted["plane_param"] + config.plane_geometry_weight * geometry
        )
        total = total + losses["plane"]
    losses["total"] = total
    losses.update(terms)
    return losses
