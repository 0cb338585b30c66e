"""Losses of MonoGlass3D and the torch plane formulas (numpy `synthglass.geometry` as reference)."""

from __future__ import annotations

import math

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from synthglass import geometry  # noqa: E402
from synthglass.engine.losses import (  # noqa: E402
    LossConfig,
    instance_mean,
    masked_bce_with_logits,
    monoglass3d_loss,
    plane_distance,
    plane_loss_terms,
    soft_iou_loss,
)
from synthglass.model import MonoGlass3D, tiny_config  # noqa: E402
from torch.nn import functional as F  # noqa: E402
from synthglass.model.plane_ops import (  # noqa: E402
    angles_from_normal,
    normal_from_angles,
    pixel_rays,
    ray_plane_depth,
)

HEIGHT, WIDTH = 28, 42
# Two glass planes (canonical: n_z < 0, d > 0), one per image half, with an opaque band between.
PLANES = [(np.array([0.3, -0.2, -0.9]), 2.5), (np.array([-0.4, 0.1, -0.8]), 4.0)]


def _K(height=HEIGHT, width=WIDTH):
    return geometry.intrinsics_from_fov(width, height, 60.0)


def _batch(batch_size=2):
    """Labels built with the numpy reference: plane ids 1 (left) and 2 (right), no glass in the
    middle columns; the second image has only plane 2."""
    K = _K()
    rays = geometry.pixel_rays(K, WIDTH, HEIGHT)
    plane_id = np.zeros((batch_size, HEIGHT, WIDTH), dtype=np.int64)
    plane_id[:, :, :18] = 1
    plane_id[:, :, 24:] = 2
    plane_id[1, :, :18] = 0
    plane_map = np.zeros((batch_size, 3, HEIGHT, WIDTH))
    depth = np.zeros((batch_size, HEIGHT, WIDTH))
    for index, (normal, offset) in enumerate(PLANES, start=1):
        normal, offset = geometry.canonical_plane(normal, offset)
        theta1, theta2 = geometry.angles_from_normal(normal)
        on_plane = plane_id == index
        for channel, value in enumerate((theta1, theta2, offset)):
            plane_map[:, channel][on_plane] = value
        plane_depth = geometry.depth_from_plane(normal, offset, rays)
        depth[on_plane] = np.broadcast_to(plane_depth, on_plane.shape)[on_plane]
    centerness = np.where(plane_id > 0, np.random.default_rng(0).uniform(0.05, 0.95, plane_id.shape), 0.0)
    as_float = lambda x: torch.tensor(x, dtype=torch.float32)  # noqa: E731
    return {
        "glass_mask": as_float(plane_id > 0),
        "plane_id": torch.tensor(plane_id),
        "plane_map": as_float(plane_map),
        "glass_depth": as_float(depth),
        "centerness": as_float(centerness),
        "K": as_float(np.broadcast_to(K, (batch_size, 3, 3)).copy()),
        "valid": torch.ones(batch_size, HEIGHT, WIDTH, dtype=torch.bool),
    }


def _logit(p):
    return torch.log(p) - torch.log1p(-p)


CONFIGS = [LossConfig(), LossConfig(distance_kind="squared"), LossConfig(plane_geometry="depth")]


def _random_planes(rng, count):
    """Canonical planes facing the camera roughly, 1 to 5 m away."""
    return geometry.canonical_plane(rng.normal(size=(count, 3)) + [0, 0, -2], rng.uniform(1, 5, count))


def _random_rotation(rng):
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q = q * np.sign(np.diag(r))
    return q if np.linalg.det(q) > 0 else -q


# ----------------------------------------------------------------------------- plane formulas


def test_plane_formulas_match_the_numpy_reference():
    rng = np.random.default_rng(1)
    normals, _ = geometry.canonical_plane(rng.normal(size=(50, 3)), np.ones(50))
    theta1, theta2 = geometry.angles_from_normal(normals)
    torch_normals = normal_from_angles(torch.tensor(theta1), torch.tensor(theta2))
    np.testing.assert_allclose(torch_normals.numpy(), geometry.normal_from_angles(theta1, theta2), atol=1e-12)
    back = angles_from_normal(torch.tensor(normals))
    np.testing.assert_allclose(back[0].numpy(), theta1, atol=1e-12)
    np.testing.assert_allclose(back[1].numpy(), theta2, atol=1e-12)
    K = _K()
    rays = pixel_rays(torch.tensor(K)[None], HEIGHT, WIDTH)[0]
    np.testing.assert_allclose(rays.numpy(), geometry.pixel_rays(K, WIDTH, HEIGHT), atol=1e-12)
    normal, offset = geometry.canonical_plane(*PLANES[0])
    depth = ray_plane_depth(torch.tensor(normal), torch.tensor(offset), rays)
    expected = geometry.depth_from_plane(normal, offset, rays.numpy())
    np.testing.assert_allclose(depth.numpy(), expected, rtol=1e-12)


def test_ray_plane_depth_is_clamped_for_a_parallel_plane():
    normal = torch.tensor([1.0, 0.0, 0.0], requires_grad=True)
    offset = torch.tensor(1.0, requires_grad=True)
    depth = ray_plane_depth(normal, offset, torch.tensor([0.0, 0.3, 1.0]), max_depth=50.0)
    depth.backward()
    assert depth.abs().item() == 50.0
    assert torch.isfinite(normal.grad).all() and torch.isfinite(offset.grad)


# ----------------------------------------------------------------------------- segmentation terms


def test_soft_iou_is_zero_at_the_ground_truth_positive_elsewhere_and_has_a_gradient():
    batch = _batch()
    target, valid = batch["glass_mask"], batch["valid"]
    assert soft_iou_loss(target.clone(), target, valid).item() == 0.0
    logits = torch.zeros_like(target, requires_grad=True)
    loss = soft_iou_loss(torch.sigmoid(logits), target, valid)
    loss.backward()
    assert loss.item() > 0.1
    # Gradient descent raises glass logits and lowers the others.
    assert (logits.grad[target == 1] < 0).all() and (logits.grad[target == 0] > 0).all()


def test_bce_terms_have_zero_gradient_at_a_soft_target():
    batch = _batch()
    target = batch["centerness"].clamp(0.05, 0.95)
    logits = _logit(target).requires_grad_(True)
    masked_bce_with_logits(logits, target, batch["valid"]).backward()
    assert logits.grad.abs().max() < 1e-7
    # The same through the whole loss: centerness logits at logit(C) get no gradient from L_c.
    batch["centerness"] = target
    stage_logits = [_logit(target)[:, None].requires_grad_(True) for _ in range(3)]
    output = _output_at_ground_truth(batch)
    output["stage_centerness_logits"] = stage_logits
    monoglass3d_loss(output, batch)["centerness"].backward()
    assert all(x.grad.abs().max() < 1e-7 for x in stage_logits)


# ----------------------------------------------------------------------------- plane terms


def _output_at_ground_truth(batch, plane=None):
    plane = batch["plane_map"].clone() if plane is None else plane
    logits = torch.where(batch["glass_mask"] > 0, 30.0, -30.0)[:, None]
    return {
        "seg_logits": logits,
        "plane": plane,
        "stage_seg_logits": [logits] * 3,
        "stage_plane": [plane] * 3,
        "stage_centerness_logits": [_logit(batch["centerness"].clamp(0.05, 0.95))[:, None]] * 3,
    }


@pytest.mark.parametrize("config", CONFIGS)
def test_plane_terms_are_zero_at_the_ground_truth_and_positive_away(config):
    batch = _batch()
    at_truth = plane_loss_terms(batch["plane_map"], batch, config)
    assert at_truth["param"].item() == 0.0
    geometry_term = "depth" if config.plane_geometry == "depth" else "dist"
    assert abs(at_truth[geometry_term].item()) < 1e-5
    for change in ([0.05, 0.0, 0.0], [0.0, -0.05, 0.0], [0.0, 0.0, 0.1]):
        moved = batch["plane_map"] + torch.tensor(change)[None, :, None, None]
        away = plane_loss_terms(moved, batch, config)
        assert away["param"].item() > 0.04 and away[geometry_term].item() > 1e-3


def test_plane_distance_is_the_four_point_definition():
    """Closed form against the explicit points: P on the predicted plane, P +- 1 m along the
    projection e1 of the ground-truth normal onto the predicted plane and along e2 = n x e1."""
    rng = np.random.default_rng(2)
    rays = geometry.pixel_rays(_K(), WIDTH, HEIGHT).reshape(-1, 3)[::37]
    count = len(rays)
    (pred_n, pred_d), (gt_n, gt_d) = _random_planes(rng, count), _random_planes(rng, count)
    depth = np.array([geometry.depth_from_plane(n, d, r) for n, d, r in zip(pred_n, pred_d, rays)])
    point = depth[:, None] * rays
    e1 = gt_n - np.sum(gt_n * pred_n, 1, keepdims=True) * pred_n
    e1 /= np.linalg.norm(e1, axis=1, keepdims=True)
    e2 = np.cross(pred_n, e1)
    corners = [point + e1, point - e1, point + e2, point - e2]
    signed = [np.sum(gt_n * q, 1) + gt_d for q in corners]
    expected_absolute = sum(np.abs(s) for s in signed)
    # Squared distances do not depend on the in-plane basis: any orthonormal pair gives the same.
    f1 = np.cross(pred_n, rng.normal(size=(count, 3)))
    f1 /= np.linalg.norm(f1, axis=1, keepdims=True)
    f2 = np.cross(pred_n, f1)
    corners = [point + f1, point - f1, point + f2, point - f2]
    expected_squared = sum((np.sum(gt_n * q, 1) + gt_d) ** 2 for q in corners)
    args = [torch.tensor(x) for x in (pred_n, pred_d, gt_n, gt_d, rays)]
    np.testing.assert_allclose(plane_distance(*args).numpy(), expected_absolute, rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(plane_distance(*args, kind="squared").numpy(), expected_squared, rtol=1e-9)


@pytest.mark.parametrize("kind", ["absolute", "squared"])
def test_plane_distance_does_not_change_in_a_rotated_frame(kind):
    rng = np.random.default_rng(3)
    rays = geometry.pixel_rays(_K(), WIDTH, HEIGHT).reshape(-1, 3)[::11]
    count = len(rays)
    (pred_n, pred_d), (gt_n, gt_d) = _random_planes(rng, count), _random_planes(rng, count)
    original = plane_distance(*(torch.tensor(x) for x in (pred_n, pred_d, gt_n, gt_d, rays)), kind=kind)
    for _ in range(3):
        rotation = _random_rotation(rng)
        rotated_inputs = (pred_n @ rotation.T, pred_d, gt_n @ rotation.T, gt_d, rays @ rotation.T)
        rotated = plane_distance(*(torch.tensor(x) for x in rotated_inputs), kind=kind)
        np.testing.assert_allclose(rotated.numpy(), original.numpy(), rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("config", CONFIGS)
def test_plane_loss_is_finite_for_a_fronto_parallel_normal_and_a_plane_parallel_to_the_ray(config):
    batch = _batch()
    batch["K"][:, 0, 2] = 20.0  # principal point on a pixel centre: rays (0, y, 1) in column 20
    batch["K"][:, 1, 2] = 14.0
    batch["plane_id"][:, :, 18:24] = 3  # the middle band is glass too, on a third plane
    batch["plane_map"][:, :, :, 18:24] = torch.tensor([0.1, 0.2, 3.0])[None, :, None, None]
    frontal = torch.zeros_like(batch["plane_map"])  # theta = 0: n = (0, 0, -1), n_x = n_y = 0
    frontal[:, 2] = 2.0
    parallel = torch.zeros_like(batch["plane_map"])
    parallel[:, 1] = math.pi / 2  # n = (1, 0, 0): parallel to every ray of column u = c_x
    parallel[:, 2] = 1.0
    for plane in (frontal, parallel):
        plane = plane.requires_grad_(True)
        terms = plane_loss_terms(plane, batch, config)
        sum(terms.values()).backward()
        assert all(torch.isfinite(value) for value in terms.values())
        assert torch.isfinite(plane.grad).all() and plane.grad.abs().sum() > 0


def test_depth_term_leaves_out_glass_without_a_depth_label():
    config = LossConfig(plane_geometry="depth")
    batch = _batch()
    moved = batch["plane_map"] + torch.tensor([0.0, 0.0, 0.1])[None, :, None, None]
    # Pixels with depth 0 on glass (no label, as in the real format) weigh in the depth term as if
    # they were not glass, whatever is predicted there; the other terms still see them.
    unlabelled = batch["glass_depth"].clone()
    unlabelled[:, ::2, :4] = 0.0
    no_glass = batch["plane_id"].clone()
    no_glass[:, ::2, :4] = 0
    expected = plane_loss_terms(moved, dict(batch, plane_id=no_glass), config)["depth"]
    other = moved.clone()
    other[:, :, ::2, :4] += 5.0
    found = plane_loss_terms(other, dict(batch, glass_depth=unlabelled), config)
    assert found["param"].item() > plane_loss_terms(moved, batch, config)["param"].item()
    assert found["depth"].item() == pytest.approx(expected.item(), rel=1e-6)


def test_plane_loss_is_normalised_per_instance_then_per_image():
    # Image 0: instance 1 with one pixel of loss 1, instance 2 with nine pixels of loss 0 -> 0.5.
    # Image 1: one instance, two pixels of losses 2 and 4 -> 3. Image 2: no glass, left out.
    pixel_loss = torch.tensor([1.0] + [0.0] * 9 + [2.0, 4.0])
    image_index = torch.tensor([0] * 10 + [1, 1])
    instance_id = torch.tensor([1] + [2] * 9 + [5, 5])
    loss = instance_mean(pixel_loss, image_index, instance_id, batch_size=3)
    assert loss.item() == pytest.approx((0.5 + 3.0) / 2)
    empty = torch.zeros(0, requires_grad=True)
    assert instance_mean(empty, empty.long(), empty.long(), batch_size=2).item() == 0.0


# ----------------------------------------------------------------------------- the total


def test_total_loss_weights_the_stages_as_eq_12():
    batch = _batch()
    moved = batch["plane_map"] + torch.tensor([0.1, -0.1, 0.3])[None, :, None, None]
    output = _output_at_ground_truth(batch, plane=moved)
    output["seg_logits"] = torch.zeros_like(output["seg_logits"])
    losses = monoglass3d_loss(output, batch)
    for term, weights in (("seg_bce", (0.1, 0.1, 0.2, 0.6)), ("plane_dist", (0.1, 0.1, 0.2, 0.6)),
                          ("centerness", (0.2, 0.3, 0.5, 0.0))):
        names = ["stage1", "stage2", "stage3", "final"][: 3 if term == "centerness" else 4]
        expected = sum(w * losses[f"{term}@{name}"] for w, name in zip(weights, names))
        assert losses[term].item() == pytest.approx(expected.item(), rel=1e-6)
    seg = 0.5 * losses["seg_bce"] + losses["seg_iou"]
    assert losses["seg"].item() == pytest.approx(seg.item(), rel=1e-6)
    plane = losses["plane_param"] + losses["plane_dist"]
    assert losses["plane"].item() == pytest.approx(plane.item(), rel=1e-6)
    total = losses["centerness"] + losses["seg"] + losses["plane"]
    assert losses["total"].item() == pytest.approx(total.item(), rel=1e-6)


def test_stage_label_stride_uses_every_kth_label_for_the_stages_only():
    batch = _batch()
    model = MonoGlass3D(tiny_config(dropout=0.0)).eval()
    with torch.no_grad():
        output = model(torch.rand(2, 3, HEIGHT, WIDTH))
    full = monoglass3d_loss(output, batch)
    strided = monoglass3d_loss(output, batch, LossConfig(stage_label_stride=3))
    for term in ("seg_bce", "seg_iou", "plane_param", "plane_dist"):
        assert strided[f"{term}@final"].item() == full[f"{term}@final"].item()  # every pixel, as before
    # A stage's term equals the full-resolution rule on the labels and predictions at those pixels.
    k = 3
    logits = F.interpolate(output["stage_seg_logits"][0], size=(HEIGHT, WIDTH), mode="bilinear",
                           align_corners=False)[:, 0, ::k, ::k]
    expected = masked_bce_with_logits(logits, batch["glass_mask"][:, ::k, ::k].float(),
                                      batch["valid"][:, ::k, ::k].bool())
    assert strided["seg_bce@stage1"].item() == pytest.approx(expected.item(), rel=1e-6)
    assert strided["seg_bce@stage1"].item() != full["seg_bce@stage1"].item()
    plane = F.interpolate(output["stage_plane"][1], size=(HEIGHT, WIDTH), mode="bilinear", align_corners=False)
    reference = plane_loss_terms(plane, batch, LossConfig(), stride=k)
    assert strided["plane_dist@stage2"].item() == pytest.approx(reference["dist"].item(), rel=1e-6)
    assert all(torch.isfinite(v) for v in strided.values())
    with pytest.raises(ValueError, match="stage_label_stride"):
        LossConfig(stage_label_stride=0)


def test_loss_of_the_tiny_model_is_finite_and_trains_everything():
    batch = _batch()
    model = MonoGlass3D(tiny_config(dropout=0.0))
    losses = monoglass3d_loss(model(torch.rand(2, 3, HEIGHT, WIDTH)), batch)
    assert all(torch.isfinite(value) for value in losses.values())
    losses["total"].backward()
    assert all(p.grad is not None and torch.isfinite(p.grad).all() for p in model.parameters())
    seg_only = MonoGlass3D(tiny_config(predict_plane=False, cascades=False))
    losses = monoglass3d_loss(seg_only(torch.rand(2, 3, HEIGHT, WIDTH)), batch)
    assert "plane" not in losses and set(k for k in losses if "@" in k) == {
        "seg_bce@stage1", "seg_iou@stage1", "centerness@stage1", "seg_bce@final", "seg_iou@final"}


def test_loss_config_rejects_unknown_choices():
    with pytest.raises(ValueError, match="plane_geometry"):
        LossConfig(plane_geometry="normal")
    with pytest.raises(ValueError, match="distance_kind"):
        LossConfig(distance_kind="huber")


# ----------------------------------------------------------------------------- the batched total


def _per_output_loss(output, batch, config):
    """The total as it was computed before the batched path: each output on its own, resized with
    F.interpolate to the labels' size, through the per-output definitions of the terms."""
    valid = batch["valid"].bool()
    size = tuple(valid.shape[-2:])
    glass = batch["glass_mask"].float()
    terms, weighted = {}, {}

    def at_label_size(x):
        x = x.float()
        return x if tuple(x.shape[-2:]) == size else F.interpolate(x, size=size, mode="bilinear",
                                                                    align_corners=False)

    def every(x, k):
        return x if k == 1 else x[..., ::k, ::k]

    def add(name, output_name, value, weight):
        terms[f"{name}@{output_name}"] = value
        weighted[name] = weighted.get(name, 0.0) + weight * value

    seg_outputs = list(output["stage_seg_logits"]) + [output["seg_logits"]]
    names = [f"stage{k + 1}" for k in range(len(seg_outputs) - 1)] + ["final"]
    strides = [config.stage_label_stride] * (len(seg_outputs) - 1) + [1]
    seg_weights = config.seg_stage_weights[len(config.seg_stage_weights) - len(seg_outputs):]
    for name, logits, weight, k in zip(names, seg_outputs, seg_weights, strides):
        logits = every(at_label_size(logits)[:, 0], k)
        seen, target = every(valid, k), every(glass, k)
        add("seg_bce", name, masked_bce_with_logits(logits, target, seen), weight)
        add("seg_iou", name, soft_iou_loss(torch.sigmoid(logits), target, seen, config.iou_smooth), weight)
    centerness = list(output.get("stage_centerness_logits", []))
    weights = config.centerness_stage_weights[len(config.centerness_stage_weights) - len(centerness):]
    for name, logits, weight, k in zip(names, centerness, weights, strides):
        logits = every(at_label_size(logits)[:, 0], k)
        add("centerness", name, masked_bce_with_logits(logits, every(batch["centerness"], k), every(valid, k)),
            weight)
    if "plane" in output:
        planes = list(output["stage_plane"]) + [output["plane"]]
        weights = config.plane_stage_weights[len(config.plane_stage_weights) - len(planes):]
        for name, plane, weight, k in zip(names, planes, weights, strides):
            for term, value in plane_loss_terms(at_label_size(plane), batch, config, k).items():
                add(f"plane_{term}", name, value, weight)
    losses = dict(weighted)
    losses["seg"] = config.seg_bce_weight * weighted["seg_bce"] + config.seg_iou_weight * weighted["seg_iou"]
    total = losses["seg"] + weighted.get("centerness", 0.0)
    if "plane_param" in weighted:
        geometry = weighted.get("plane_dist", weighted.get("plane_depth"))
        losses["plane"] = config.plane_param_weight * weighted["plane_param"] + config.plane_geometry_weight * geometry
        total = total + losses["plane"]
    losses["total"] = total
    losses.update(terms)
    return losses


@pytest.mark.parametrize("config", CONFIGS + [LossConfig(stage_label_stride=2, plane_param_weight=0.3,
                                                         plane_geometry_weight=0.3),
                                              LossConfig(stage_label_stride=3, plane_geometry="depth")])
@pytest.mark.parametrize("model_config", [tiny_config(dropout=0.0), tiny_config(predict_plane=False, cascades=False)])
def test_batched_loss_equals_the_per_output_definition_in_value_and_gradient(config, model_config):
    batch = _batch()
    # The second image's glass without depth labels in a band, so L_depth leaves pixels out.
    batch["glass_depth"][1, :5] = 0.0
    torch.manual_seed(0)
    model = MonoGlass3D(model_config)
    images = torch.rand(2, 3, HEIGHT, WIDTH)
    gradients = []
    for loss_of in (monoglass3d_loss, _per_output_loss):
        model.zero_grad(set_to_none=True)
        losses = loss_of(model(images), batch, config)
        losses["total"].backward()
        gradients.append([p.grad.clone() for p in model.parameters() if p.grad is not None])
        if loss_of is monoglass3d_loss:
            batched = {key: value.detach() for key, value in losses.items()}
        else:
            reference = {key: value.detach() for key, value in losses.items()}
    assert batched.keys() == reference.keys()
    for key in reference:
        assert batched[key].item() == pytest.approx(reference[key].item(), rel=1e-5, abs=1e-7), key
    assert len(gradients[0]) == len(gradients[1]) > 0
    for new, old in zip(*gradients):  # float32 sums in another order: tolerance on each tensor's scale
        torch.testing.assert_close(new, old, rtol=1e-4, atol=1e-5 * float(old.abs().max()) + 1e-9)
