"""Whole-sample transforms: flips keep depth = plane depth under the flipped K; a resize matches
the same scene labelled natively at the target size; photometric changes touch the image only."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from hypothesis import assume, example, given, settings
from hypothesis import strategies as st

from synthglass.data import transforms
from synthglass.data.schema import IMAGENET_MEAN, IMAGENET_STD, make_sample
from synthglass.labels.compute import compute_labels
from synthglass.scene.types import Camera, Material, Pane, Rect, Scene, Surface


def _pixel_rays(height: int, width: int, K: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(u, v, K^-1 [u, v, 1]) of every pixel, in float64."""
    v, u = np.mgrid[0:height, 0:width].astype(np.float64)
    fx, fy, cx, cy = K[0, 0], K[1, 1], K[0, 2], K[1, 2]
    return u, v, np.stack([(u - cx) / fx, (v - cy) / fy, np.ones_like(u)])


def _depth_by_hand(plane_map: np.ndarray, K: np.ndarray) -> np.ndarray:
    """z = -d / (n . K^-1 [u, v, 1]) per pixel, n = (cos t1 sin t2, sin t1, -cos t1 cos t2),
    written out here rather than taken from the code under test."""
    theta1, theta2, offset = plane_map.astype(np.float64)
    normal = np.stack([np.cos(theta1) * np.sin(theta2), np.sin(theta1), -np.cos(theta1) * np.cos(theta2)])
    _, _, rays = _pixel_rays(*theta1.shape, K)
    with np.errstate(divide="ignore", invalid="ignore"):
        return -offset / (normal * rays).sum(axis=0)


def _off_centre_sample() -> dict:
    """48 x 40 sample with a principal point far from the centre, so that not mirroring cx or cy
    would be caught; two tilted planes; depth computed by hand."""
    height, width = 40, 48
    K = np.array([[55.0, 0.0, 30.25], [0.0, 60.0, 14.5], [0.0, 0.0, 1.0]])
    plane_ids = np.zeros((height, width), dtype=np.int64)
    plane_ids[3:30, 2:20] = 1
    plane_ids[10:38, 25:46] = 2
    normals = {1: np.array([0.3, -0.2, -0.9327379]), 2: np.array([-0.45, 0.1, -0.887412])}
    planes = {k: (n / np.linalg.norm(n), d) for (k, n), d in zip(normals.items(), (2.0, 3.5))}
    plane_map = np.zeros((3, height, width))
    for plane_id, (normal, offset) in planes.items():
        plane_map[0][plane_ids == plane_id] = np.arcsin(normal[1])
        plane_map[1][plane_ids == plane_id] = np.arctan2(normal[0], -normal[2])
        plane_map[2][plane_ids == plane_id] = offset
    depth = np.where(plane_ids > 0, _depth_by_hand(plane_map, K), 0.0)
    rng = np.random.default_rng(0)
    return make_sample(
        rgb=rng.integers(0, 256, (height, width, 3), dtype=np.uint8),
        plane_ids=plane_ids,
        planes=planes,
        glass_depth=depth,
        centerness=rng.random((height, width)) * (plane_ids > 0),
        K=K,
        source="test",
        name="test/0",
    )


@pytest.mark.parametrize("horizontal", [True, False])
def test_flip_keeps_depth_equal_to_plane_depth_under_flipped_K(horizontal):
    sample = _off_centre_sample()
    flipped = transforms.flip(sample, horizontal)
    axis = -1 if horizontal else -2
    for key in ("image", "glass_mask", "plane_id", "glass_depth", "centerness", "valid"):
        assert torch.equal(flipped[key], torch.flip(sample[key], dims=[axis])), key
    K = flipped["K"].double().numpy()
    if horizontal:
        assert K[0, 2] == pytest.approx(47 - 30.25) and K[1, 2] == pytest.approx(14.5)
    else:
        assert K[1, 2] == pytest.approx(39 - 14.5) and K[0, 2] == pytest.approx(30.25)
    glass = flipped["plane_id"].numpy() > 0
    recomputed = _depth_by_hand(flipped["plane_map"].numpy(), K)
    np.testing.assert_allclose(recomputed[glass], flipped["glass_depth"].numpy()[glass], rtol=2e-6)
    assert np.all(flipped["plane_map"].numpy()[:, ~glass] == 0)
    # The other angle and d are untouched; the flipped one is negated.
    negated = 1 if horizontal else 0
    np.testing.assert_array_equal(flipped["plane_map"][negated], -torch.flip(sample["plane_map"][negated], dims=[axis]))
    np.testing.assert_array_equal(flipped["plane_map"][2], torch.flip(sample["plane_map"][2], dims=[axis]))
    twice = transforms.flip(flipped, horizontal)
    for key in ("image", "plane_map", "glass_depth"):
        assert torch.equal(twice[key], sample[key]), key
    np.testing.assert_allclose(twice["K"].numpy(), sample["K"].numpy(), rtol=1e-7)


def _float32_depth_rtol(plane_map: np.ndarray, K: np.ndarray, depth: np.ndarray) -> np.ndarray:
    """Per-pixel relative tolerance of a depth recomputed from float32 angles, offset and K.

    z = -d / (n . r) with r = K^-1 [u, v, 1]: rounding the inputs to float32 moves n . r by about
    eps * ((|t1| + |t2|) |r| + (u + |cx|) / fx + (v + |cy|) / fy), i.e. z by that much over
    |n . r| = |d| / |z|. Near grazing incidence |z| / |d| is large and so is the tolerance; a flat
    bound fails there on float32 rounding alone (e.g. a plane seen at 5,512 m with d = 1 m)."""
    theta1, theta2, offset = plane_map.astype(np.float64)
    u, v, rays = _pixel_rays(*theta1.shape, K)
    fx, fy, cx, cy = K[0, 0], K[1, 1], K[0, 2], K[1, 2]
    ray_norm = np.linalg.norm(rays, axis=0)
    moved = (np.abs(theta1) + np.abs(theta2)) * ray_norm + (u + abs(cx)) / fx + (v + abs(cy)) / fy
    condition = np.abs(depth) / np.maximum(np.abs(offset), 1e-12) * moved
    return 8 * np.finfo(np.float32).eps * (2.0 + condition)


@settings(max_examples=30, deadline=None)
@given(
    focal=st.floats(10, 40), cx=st.floats(-3, 20), cy=st.floats(-3, 14),
    theta1=st.floats(-1.2, 1.2), theta2=st.floats(-1.2, 1.2), offset=st.floats(0.5, 9), horizontal=st.booleans(),
)
# A near-grazing plane (glass depth up to 5,512 m) that failed a flat rtol of 1e-4 on float32 rounding.
@example(focal=10.0, cx=1.921875, cy=0.999, theta1=0.999, theta2=0.9375, offset=1.0, horizontal=False)
def test_flip_property_for_any_camera_and_plane(focal, cx, cy, theta1, theta2, offset, horizontal):
    height, width = 12, 16
    K = np.array([[focal, 0, cx], [0, focal * 1.1, cy], [0, 0, 1]])
    plane_ids = np.zeros((height, width), dtype=np.int64)
    plane_ids[2:10, 3:14] = 1
    normal = np.array([np.cos(theta1) * np.sin(theta2), np.sin(theta1), -np.cos(theta1) * np.cos(theta2)])
    plane_map = np.where(plane_ids > 0, np.array([theta1, theta2, offset])[:, None, None], 0.0)
    depth = np.where(plane_ids > 0, _depth_by_hand(plane_map, K), 0.0)
    assume(np.all(np.isfinite(depth)) and np.all(np.abs(depth) < 1e4))
    sample = make_sample(rgb=np.zeros((height, width, 3), np.uint8), plane_ids=plane_ids,
                         planes={1: (normal, offset)}, glass_depth=depth, centerness=np.zeros((height, width)),
                         K=K, source="test", name="test/0")
    flipped = transforms.flip(sample, horizontal)
    glass = flipped["plane_id"].numpy() > 0
    flipped_K = flipped["K"].double().numpy()
    stored = flipped["glass_depth"].numpy().astype(np.float64)
    recomputed = _depth_by_hand(flipped["plane_map"].numpy(), flipped_K)
    rtol = _float32_depth_rtol(flipped["plane_map"].numpy(), flipped_K, stored)
    error = np.abs(recomputed - stored)
    assert np.all(error[glass] <= rtol[glass] * np.abs(stored[glass]) + 1e-5), (
        f"worst relative error {np.max(error[glass] / np.abs(stored[glass])):.3g}, "
        f"allowed there {rtol[glass][np.argmax(error[glass] / np.abs(stored[glass]))]:.3g}")


# ----------------------------------------------------------------------------- resize vs native


def _scene() -> Scene:
    """A camera 1.6 m up looking down -z at three panes (two coplanar, one tilted) and a wall."""
    camera = Camera(origin=[0.0, 1.6, 0.0], target=[0.3, 1.5, -4.0], up=[0.0, 1.0, 0.0], fov_x_deg=58.0)
    panes = [
        Pane(1, "window", Rect([-1.0, 1.6, -3.0], [1.0, 0.0, 0.1], [0.0, 1.0, 0.0], 0.6, 0.9)),
        Pane(2, "window", Rect([0.45, 1.6, -3.0 + 0.145], [1.0, 0.0, 0.1], [0.0, 1.0, 0.0], 0.5, 0.9)),
        Pane(3, "door", Rect([1.9, 1.2, -3.6], [0.8, 0.0, 0.6], [0.0, 1.0, 0.1], 0.5, 1.0)),
    ]
    wall = Surface("wall", Rect([0.0, 1.5, -7.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], 20.0, 20.0), Material())
    return Scene(family="test", camera=camera, panes=panes, surfaces=[wall], lights=[])


def _labelled_sample(width: int, height: int, with_instances: bool = False):
    labels = compute_labels(_scene(), width, height)
    planes = {}
    for pane in labels.planes:
        planes.setdefault(pane["plane_id"], (np.array(pane["normal"]), pane["d"]))
    sample = make_sample(
        rgb=np.zeros((height, width, 3), np.uint8),
        plane_ids=labels.plane_ids,
        planes=planes,
        glass_depth=labels.glass_depth,
        centerness=labels.centerness,
        K=labels.K,
        source="native",
        name="native/0",
    )
    return (sample, labels.instances.astype(np.int64)) if with_instances else sample


def _away_from_edges(instances: np.ndarray, margin: int, image_border: bool = False) -> np.ndarray:
    """Pixels whose (2 margin + 1)^2 neighbourhood holds one pane id only (pane edges excluded;
    with `image_border`, pixels within `margin` of the image border too)."""
    padded = np.pad(instances, margin, mode="constant", constant_values=-1) if image_border else np.pad(
        instances, margin, mode="edge"
    )
    height, width = instances.shape
    same = np.ones_like(instances, dtype=bool)
    for dv in range(2 * margin + 1):
        for du in range(2 * margin + 1):
            same &= padded[dv : dv + height, du : du + width] == instances
    return same


@pytest.mark.parametrize("source_size", [(160, 128), (120, 96), (50, 40)])
def test_resize_matches_the_scene_labelled_at_the_target_size(source_size):
    target, instances = _labelled_sample(80, 64, with_instances=True)
    resized = transforms.resize(_labelled_sample(*source_size), 80, 64)
    np.testing.assert_allclose(resized["K"].numpy(), target["K"].numpy(), rtol=1e-6, atol=1e-6)
    inner = _away_from_edges(instances, margin=1)
    assert inner.mean() > 0.8 and (target["plane_id"].numpy()[inner] > 0).sum() > 500
    for key in ("plane_id", "glass_mask", "valid", "depth_valid"):
        np.testing.assert_array_equal(resized[key].numpy()[inner], target[key].numpy()[inner], err_msg=key)
    np.testing.assert_allclose(resized["plane_map"].numpy()[:, inner], target["plane_map"].numpy()[:, inner], atol=1e-6)
    np.testing.assert_allclose(resized["glass_depth"].numpy()[inner], target["glass_depth"].numpy()[inner], rtol=1e-5)
    # Centerness is a pixel-distance ratio: nearly scale invariant away from the contours when
    # shrinking (upscaled contours, C = 0, are several target pixels wide: not compared).
    if source_size[0] > 80:
        inner = _away_from_edges(instances, margin=1, image_border=True)
        np.testing.assert_allclose(resized["centerness"].numpy()[inner], target["centerness"].numpy()[inner], atol=0.1)
    assert resized["image"].shape == (3, 64, 80)


def test_resize_by_nearest_keeps_stored_depth_values():
    sample = _labelled_sample(160, 128)
    resized = transforms.resize(sample, 80, 64, depth_from_planes=False)
    # nearest-exact: output pixel i reads source pixel floor((i + 0.5) * 2) = 2 i + 1.
    np.testing.assert_array_equal(resized["glass_depth"].numpy(), sample["glass_depth"].numpy()[1::2, 1::2])


# ----------------------------------------------------------------------------- image-only steps


def test_photometric_jitter_changes_only_the_image_and_is_seeded():
    sample = _off_centre_sample()
    jitter = transforms.PhotometricJitter(brightness=0.4, contrast=0.4, saturation=0.4, gamma=0.2, noise_std=0.02)
    first = jitter(sample, np.random.default_rng(5))
    again = jitter(sample, np.random.default_rng(5))
    other = jitter(sample, np.random.default_rng(6))
    assert torch.equal(first["image"], again["image"]) and not torch.equal(first["image"], other["image"])
    assert not torch.equal(first["image"], sample["image"])
    assert float(first["image"].min()) >= 0.0 and float(first["image"].max()) <= 1.0
    for key in sample:
        if key != "image":
            assert first[key] is sample[key], key


def test_normalize_is_imagenet():
    sample = _off_centre_sample()
    out = transforms.Normalize()(sample, np.random.default_rng(0))
    for channel in range(3):
        expected = (sample["image"][channel] - IMAGENET_MEAN[channel]) / IMAGENET_STD[channel]
        torch.testing.assert_close(out["image"][channel], expected)


def test_training_pipeline_flips_with_the_given_rng():
    sample = _labelled_sample(80, 64)
    pipeline = transforms.Compose([transforms.RandomFlip(horizontal=1.0, vertical=0.0)])
    out = pipeline(sample, np.random.default_rng(0))
    assert torch.equal(out["plane_id"], torch.flip(sample["plane_id"], dims=[-1]))
    full = transforms.training_transform(40, 32)
    a, b = full(sample, np.random.default_rng(3)), full(sample, np.random.default_rng(3))
    assert torch.equal(a["image"], b["image"]) and a["image"].shape == (3, 32, 40)
