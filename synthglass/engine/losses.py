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
    """Per pixel plane distance loss L_dist (module docstring): normals (..., N, 3), offsets
    (..., N), rays (N, 3) -> (..., N) (leading dimensions: several predictions of the same pixels).
    Finite, with finite gradients, for every input."""
    depth = ray_plane_depth(pred_normal, pred_offset, rays, min_ray_cosine, max_ray_depth)
    point = depth[..., None] * rays
    # Put P back on the predicted plane exactly (a clamped t leaves it off the plane).
    point = point - ((pred_normal * point).sum(-1) + pred_offset)[..., None] * pred_normal
    offset_error = (gt_normal * point).sum(-1) + gt_offset  # a: signed distance of P
    sin_squared = torch.linalg.cross(pred_normal, gt_normal.expand_as(pred_normal)).pow(2).sum(-1)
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

    def add(name: str, output_names: list[str], values: torch.Tensor, weights: tuple[float, ...]) -> None:
        # values (S,): one term of S outputs; their weighted sum in one product.
        for output_name, value in zip(output_names, values.detach().unbind(0)):
            terms[f"{name}@{output_name}"] = value
        total = (values * values.new_tensor(weights)).sum()
        weighted[name] = weighted[name] + total if name in weighted else total

    stage_seg = list(output["stage_seg_logits"])
    stage_names = [f"stage{k + 1}" for k in range(len(stage_seg))]
    stage_centerness = list(output.get("stage_centerness_logits", []))
    if stage_centerness and "centerness" not in batch:
        raise KeyError("the model predicts centerness but the batch has no 'centerness' labels")
    has_plane = "plane" in output
    stage_plane = list(output["stage_plane"]) if has_plane else []
    seg_weights = _stage_weights(config.seg_stage_weights, len(stage_seg) + 1, "seg_stage_weights")
    plane_weights = _stage_weights(config.plane_stage_weights, len(stage_plane) + 1, "plane_stage_weights")
    centerness_weights = _stage_weights(config.centerness_stage_weights, len(stage_centerness),
                                        "centerness_stage_weights")
    labels = _LabelViews(batch, config, with_planes=has_plane)

    # The cascade stages: every prediction resized in one pass, at the stride's pixels only.
    stride = config.stage_label_stride
    if stage_seg:
        maps = _resize_to_labels(stage_seg + stage_centerness + stage_plane, size, stride)
        count, centers = len(stage_seg), len(stage_centerness)
        view = labels.at(stride)
        logits = maps[:, :count]
        add("seg_bce", stage_names, _bce_per_output(logits, view.glass, view.valid), seg_weights[:-1])
        add("seg_iou", stage_names, _iou_per_output(logits, view.glass, view.valid, config.iou_smooth),
            seg_weights[:-1])
        if centers:
            add("centerness", stage_names[:centers],
                _bce_per_output(maps[:, count:count + centers], view.centerness, view.valid), centerness_weights)
        if stage_plane:
            planes = maps[:, count + centers:].unflatten(1, (len(stage_plane), 3))
            for term, values in _plane_terms_per_output(planes, view, config).items():
                add(f"plane_{term}", stage_names, values, plane_weights[:-1])

    # The final output: every labelled pixel.
    view = labels.at(1)
    logits = _resize_to_labels([output["seg_logits"]], size, 1)
    add("seg_bce", ["final"], _bce_per_output(logits, view.glass, view.valid), seg_weights[-1:])
    add("seg_iou", ["final"], _iou_per_output(logits, view.glass, view.valid, config.iou_smooth), seg_weights[-1:])
    if has_plane:
        planes = _resize_to_labels([output["plane"]], size, 1)[:, None]
        for term, values in _plane_terms_per_output(planes, view, config).items():
            add(f"plane_{term}", ["final"], values, plane_weights[-1:])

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


# ----------------------------------------------------------------------------- the batched path
# `monoglass3d_loss` computes the terms of all outputs that share a label stride together: the
# same formulas as the per-output functions above (the definitions; tests compare the two), with
# the labels' masks, rays and instance indices built once per batch and stride.


def _bilinear_rows(size_out: int, size_in: int, stride: int, dtype: torch.dtype, device) -> torch.Tensor:
    """(ceil(size_out / stride), size_in) weights of F.interpolate(mode="bilinear",
    align_corners=False) along one axis, for every `stride`-th output index."""
    out_index = torch.arange(0, size_out, stride, device=device, dtype=torch.float64)
    source = ((out_index + 0.5) * (size_in / size_out) - 0.5).clamp(min=0.0)
    low = source.floor().long().clamp(max=size_in - 1)
    high = (low + 1).clamp(max=size_in - 1)
    high_weight = source - low
    rows = torch.zeros(len(out_index), size_in, dtype=torch.float64, device=device)
    rows.index_put_((torch.arange(len(out_index), device=device), low), 1.0 - high_weight, accumulate=True)
    rows.index_put_((torch.arange(len(out_index), device=device), high), high_weight, accumulate=True)
    return rows.to(dtype)


def _resize_to_labels(maps: list[torch.Tensor], size: tuple[int, int], stride: int) -> torch.Tensor:
    """Maps (B, C_i, h, w) of one grid, float32, concatenated and resized bilinearly to the labels'
    H x W at every `stride`-th pixel: (B, sum C_i, ceil(H / k), ceil(W / k)). As
    `_every(_to_label_size(x), k)`, by two small matrix products (no full-size map is made)."""
    x = torch.cat([m.float() for m in maps], dim=1) if len(maps) > 1 else maps[0].float()
    height, width = x.shape[-2:]
    if (height, width) == tuple(size):
        return _every(x, stride)
    rows = _bilinear_rows(size[0], height, stride, x.dtype, x.device)
    columns = _bilinear_rows(size[1], width, stride, x.dtype, x.device)
    return rows @ x @ columns.T


def _bce_per_output(logits: torch.Tensor, target: torch.Tensor, valid: torch.Tensor) -> torch.Tensor:
    """`masked_bce_with_logits` of each output: logits (B, S, h, w), target and valid (B, h, w) -> (S,)."""
    losses = F.binary_cross_entropy_with_logits(logits, target[:, None].expand_as(logits), reduction="none")
    weights = valid[:, None].to(losses.dtype)
    return (losses * weights).sum((0, 2, 3)) / weights.sum().clamp(min=1.0)


def _iou_per_output(logits: torch.Tensor, target: torch.Tensor, valid: torch.Tensor, smooth: float) -> torch.Tensor:
    """`soft_iou_loss` of each output's sigmoid: logits (B, S, h, w) -> (S,)."""
    prob = torch.sigmoid(logits)
    target = target[:, None]
    weights = valid[:, None].to(prob.dtype)
    product = prob * target
    intersection = (product * weights).sum((2, 3))
    union = ((prob + target - product) * weights).sum((2, 3))
    return (1.0 - (intersection + smooth) / (union + smooth)).mean(0)


class _Instances:
    """The eq. 11 grouping of N glass pixels (image index, instance id), built once and applied
    to the per-pixel losses of several outputs: `mean(losses (S, N)) -> (S,)`, each row as
    `instance_mean` of that row."""

    def __init__(self, image_index: torch.Tensor, instance_id: torch.Tensor, batch_size: int):
        self.count = image_index.numel()
        if self.count == 0:
            return
        slots = int(instance_id.max()) + 1
        self.slot = image_index * slots + instance_id
        self.slot_total = batch_size * slots
        counts = torch.bincount(self.slot, minlength=self.slot_total)
        self.present = counts > 0
        self.instance_counts = counts[self.present]
        self.image_of_instance = torch.div(torch.nonzero(self.present).squeeze(1), slots, rounding_mode="floor")
        image_counts = torch.bincount(self.image_of_instance, minlength=batch_size)
        self.has_glass = image_counts > 0
        self.image_counts = image_counts[self.has_glass]
        self.batch_size = batch_size

    def mean(self, losses: torch.Tensor) -> torch.Tensor:
        if self.count == 0:
            return losses.sum(-1)
        sums = losses.new_zeros(losses.shape[0], self.slot_total).index_add(1, self.slot, losses)
        instance_means = sums[:, self.present] / self.instance_counts.to(sums.dtype)
        image_sums = losses.new_zeros(losses.shape[0], self.batch_size).index_add(1, self.image_of_instance,
                                                                                   instance_means)
        return (image_sums[:, self.has_glass] / self.image_counts.to(image_sums.dtype)).mean(-1)


class _LabelView:
    """The labels at every `stride`-th pixel, and what the plane terms need of their glass pixels."""

    def __init__(self, batch: dict, stride: int, rays: torch.Tensor | None, config: LossConfig):
        self.valid = _every(batch["valid"].bool(), stride)
        self.glass = _every(batch["glass_mask"].float(), stride)
        self.centerness = _every(batch["centerness"].float(), stride) if "centerness" in batch else None
        if rays is None:
            return
        plane_id = _every(batch["plane_id"], stride)
        self.mask = (plane_id > 0) & self.valid
        image_index = torch.nonzero(self.mask)[:, 0]
        instance_id = plane_id[self.mask]
        self.instances = _Instances(image_index, instance_id, plane_id.shape[0])
        self.target = _every(batch["plane_map"], stride).permute(0, 2, 3, 1)[self.mask].float()
        self.rays = rays[:, ::stride, ::stride][self.mask]
        if config.plane_geometry == "distance":
            self.gt_normal = normal_from_angles(self.target[:, 0], self.target[:, 1])
        else:
            depth_target = _every(batch["glass_depth"], stride)[self.mask].float()
            self.labelled = depth_target > 0
            self.depth_target = depth_target[self.labelled]
            self.labelled_instances = _Instances(image_index[self.labelled], instance_id[self.labelled],
                                                 plane_id.shape[0])


class _LabelViews:
    """`at(stride)`: the batch's `_LabelView` at that stride, built on first use."""

    def __init__(self, batch: dict, config: LossConfig, with_planes: bool):
        self.batch, self.config, self.views = batch, config, {}
        self.rays = None
        if with_planes:
            height, width = batch["plane_id"].shape[-2:]
            self.rays = pixel_rays(batch["K"].float(), height, width)

    def at(self, stride: int) -> _LabelView:
        if stride not in self.views:
            self.views[stride] = _LabelView(self.batch, stride, self.rays, self.config)
        return self.views[stride]


def _plane_terms_per_output(planes: torch.Tensor, view: _LabelView, config: LossConfig) -> dict[str, torch.Tensor]:
    """`plane_loss_terms` of S plane maps (B, S, 3, h, w) at the view's pixels: term -> (S,)."""
    pred = planes.permute(1, 0, 3, 4, 2)[:, view.mask]  # (S, N, 3)
    terms = {"param": view.instances.mean(plane_param_l1(pred, view.target))}
    pred_normal = normal_from_angles(pred[..., 0], pred[..., 1])
    if config.plane_geometry == "distance":
        distance = plane_distance(pred_normal, pred[..., 2], view.gt_normal, view.target[:, 2], view.rays,
                                  config.distance_spacing_m, config.distance_kind, config.min_ray_cosine,
                                  config.max_ray_depth_m)
        terms["dist"] = view.instances.mean(distance)
    else:
        labelled = view.labelled
        depth = ray_plane_depth(pred_normal[:, labelled], pred[:, labelled, 2], view.rays[labelled],
                                config.min_ray_cosine, config.max_ray_depth_m)
        terms["depth"] = view.labelled_instances.mean((depth - view.depth_target).abs())
    return terms
