"""Prediction: glass instances and their planes from predicted maps, camera intrinsics, and the
outputs of a segmentation-only checkpoint."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

from synthglass import geometry
from synthglass.engine import checkpoint as checkpoints
from synthglass.engine.instances import InstanceSettings, extract_instances
from synthglass.engine.predict import camera_matrix, predict
from synthglass.formats import jsonio, png
from synthglass.model import network


def _planar_maps(K, width, height, rects, noise=0.0, seed=0):
    """Probability and plane maps with glass rectangles on given planes ((t1, t2, d), (v0, v1, u0, u1))."""
    rng = np.random.default_rng(seed)
    probability = np.zeros((height, width))
    plane_map = np.zeros((3, height, width))
    plane_map[2] = 1.0
    for (theta1, theta2, offset), (v0, v1, u0, u1) in rects:
        probability[v0:v1, u0:u1] = 0.9
        plane_map[:, v0:v1, u0:u1] = np.array([theta1, theta2, offset])[:, None, None]
    plane_map[:2] += rng.normal(0.0, noise, size=(2, height, width))
    return probability, plane_map


def test_instances_split_one_region_into_its_planes():
    width, height = 84, 70
    K = geometry.intrinsics_from_fov(width, height, 60.0)
    left, right = (0.1, 0.3, 3.0), (-0.05, -0.5, 2.0)
    probability, plane_map = _planar_maps(K, width, height, [
        (left, (10, 60, 5, 40)), (right, (10, 60, 40, 80)), ((0.0, 0.0, 4.0), (0, 5, 0, 5))], noise=0.01)
    result = extract_instances(probability, plane_map, K, InstanceSettings(min_pixels=50))
    assert len(result.planes) == 2  # one connected region, two planes; the 25-pixel blob is no instance
    assert result.glass.sum() == 50 * 75 + 25
    for found, (theta1, theta2, offset) in zip(sorted(result.planes, key=lambda p: p["bbox"][0]), (left, right)):
        normal = geometry.normal_from_angles(theta1, theta2)
        assert np.degrees(np.arccos(np.clip(np.dot(found["normal"], normal), -1, 1))) < 1.0
        assert found["d"] == pytest.approx(offset, rel=0.01)
    # Depth of instance pixels comes from the fitted plane: exact when the prediction is noise-free.
    exact_probability, exact_map = _planar_maps(K, width, height, [(left, (10, 60, 5, 40))])
    exact = extract_instances(exact_probability, exact_map, K)
    rays = geometry.pixel_rays(K, width, height)
    truth = geometry.depth_from_plane(geometry.normal_from_angles(*left[:2]), left[2], rays)
    assert np.allclose(exact.depth[10:60, 5:40], truth[10:60, 5:40], rtol=1e-6)  # float32 storage
    assert np.all(exact.depth[exact_probability < 0.5] == 0)


def test_camera_matrix_sources(tmp_path):
    K, _ = camera_matrix(640, 512)
    assert K[0, 0] == pytest.approx(625.0, rel=1e-6) and K[0, 2] == 319.5  # fx 1250 px at 1280 px
    full = geometry.intrinsics_from_fov(1280, 1024, 50.0)
    path = tmp_path / "camera.json"
    jsonio.write_json(path, {"K": full, "width": 1280, "height": 1024})
    K, _ = camera_matrix(640, 512, camera=path)
    assert np.allclose(K, geometry.scale_intrinsics(full, 0.5, 0.5))
    path = tmp_path / "frame_camera_config.json"
    jsonio.write_json(path, {"camera_internal": {"fx": 600.0, "fy": 601.0, "cx": 300.0, "cy": 250.0}})
    K, _ = camera_matrix(640, 512, camera=path)
    assert np.allclose(K, [[600, 0, 300], [0, 601, 250], [0, 0, 1]])
    K, _ = camera_matrix(640, 512, fov_x_deg=90.0)
    assert K[0, 0] == pytest.approx(320.0)


def test_segmentation_only_checkpoint_predicts_masks_without_planes(tmp_path):
    config = network.VARIANTS["tiny"](predict_plane=False, normalize_input=False)
    torch.manual_seed(0)
    model = network.MonoGlass3D(config)
    checkpoints.save(tmp_path / "seg.pt", {
        "model_variant": "seg-only", "model_config": checkpoints.model_config_to_dict(config),
        "train_config": {"data": {"width": 42, "height": 28}}, "config_origin": "test",
        "model": model.state_dict(), "progress": {},
    })
    image = tmp_path / "room.png"
    png.write_png(image, np.random.default_rng(0).integers(0, 256, (50, 60, 3), dtype=np.uint8))
    out = tmp_path / "out"
    [summary] = predict(tmp_path / "seg.pt", [image], out, device="cpu")
    assert sorted(p.name for p in out.iterdir()) == ["room_mask.png", "room_overlay.png", "room_planes.json"]
    assert png.read_gray8(out / "room_mask.png").shape == (50, 60)
    report = json.loads((out / "room_planes.json").read_text())
    assert report["planes"] == [] and "segmentation-only" in report["method"]
    assert summary["glass_pixels"] == int((png.read_gray8(out / "room_mask.png") == 255).sum())
