"""Sensor effects on the RGB: each effect against its definition, switches, seeds, and the render
job (labels byte-identical with the sensor on and off, RGB equal to the clean render when off)."""

from __future__ import annotations

import dataclasses
import json
import math
import os
from pathlib import Path

import numpy as np
import pytest
import yaml
from PIL import Image

from synthglass.errors import UserError
from synthglass.family_config import IntRange, Range, SensorConfig, load_family
from synthglass.render.tonemap import srgb_to_linear, tonemap_srgb8
from synthglass.render.sensor import (
    EFFECTS, add_noise, apply_blur, apply_sensor, draw_sensor_parameters, jpeg_round_trip,
    sensor_active, vignetting_gain,
)
from synthglass.seeds import sensor_rng

DEFAULT = Path(__file__).resolve().parents[1] / "synthglass" / "families" / "default.yaml"
ALL_OFF = SensorConfig(vignetting=False, blur=False, noise=False, white_balance=False, jpeg=False)
# Every effect on, each applied with certainty and with visible strength.
ALL_ON = SensorConfig(blur_probability=1.0, jpeg_probability=1.0, vignetting_strength=Range(0.3, 0.3),
                      gain_red=Range(1.1, 1.1), gain_blue=Range(0.9, 0.9))
H, W = 48, 64


def textured_linear(seed: int = 0) -> np.ndarray:
    """(H, W, 3) float32 linear image: a smooth gradient with texture, values in (0, 0.8)."""
    rng = np.random.default_rng(seed)
    v, u = np.mgrid[0:H, 0:W]
    base = 0.05 + 0.6 * (u / W)[..., None] * np.array([1.0, 0.8, 0.6])
    return (base + 0.15 * rng.random((H, W, 3))).astype(np.float32)


def only(effect: str) -> SensorConfig:
    return dataclasses.replace(ALL_ON, **{name: name == effect for name in EFFECTS})


# ----------------------------------------------------------------------------- switches and seeds


def test_every_switch_off_gives_the_clean_render_byte_for_byte():
    linear = textured_linear()
    clean = tonemap_srgb8(linear)
    for config in (ALL_OFF, dataclasses.replace(ALL_ON, enabled=False)):
        rgb, record = apply_sensor(linear, config, sensor_rng(0, 0))
        assert record == {} and not sensor_active(config)
        assert rgb.dtype == np.uint8 and rgb.tobytes() == clean.tobytes()


@pytest.mark.parametrize("effect", EFFECTS)
def test_each_effect_changes_the_image_and_its_switch_turns_it_off(effect):
    linear = textured_linear()
    clean = tonemap_srgb8(linear)
    rgb, record = apply_sensor(linear, only(effect), sensor_rng(1, 2))
    assert record and rgb.shape == clean.shape
    assert np.count_nonzero(rgb != clean) > 0.05 * rgb.size  # more than a few rounding flips
    switched_off = dataclasses.replace(only(effect), **{effect: False})
    rgb_off, record_off = apply_sensor(linear, switched_off, sensor_rng(1, 2))
    assert record_off == {} and rgb_off.tobytes() == clean.tobytes()


def test_effects_are_deterministic_per_seed_and_index():
    linear = textured_linear()
    first, record = apply_sensor(linear, ALL_ON, sensor_rng(3, 5))
    again, record_again = apply_sensor(linear, ALL_ON, sensor_rng(3, 5))
    assert first.tobytes() == again.tobytes() and record == record_again
    assert set(record) == {"vignetting_strength", "blur_sigma_px", "shot_noise", "read_noise",
                           "white_balance_gains", "jpeg_quality"}
    for other in (sensor_rng(3, 6), sensor_rng(4, 5)):
        assert apply_sensor(linear, ALL_ON, other)[0].tobytes() != first.tobytes()
    json.dumps(record)  # the record goes into meta.json


def test_sensor_stream_differs_from_the_builder_and_renderer_streams():
    from synthglass.scene import scene_rng
    from synthglass.seeds import render_seed

    ours = sensor_rng(7, 3).integers(0, 2**32, 4)
    assert not np.array_equal(ours, scene_rng(7, 3).integers(0, 2**32, 4))
    assert render_seed(7, 3) not in ours


def test_switching_one_effect_off_keeps_the_other_draws():
    config = SensorConfig(blur_probability=1.0, jpeg_probability=1.0)
    full = draw_sensor_parameters(config, sensor_rng(11, 0))
    for effect in EFFECTS:
        reduced = draw_sensor_parameters(dataclasses.replace(config, **{effect: False}), sensor_rng(11, 0))
        kept = {key: value for key, value in full.items() if key in reduced}
        assert reduced == kept and len(reduced) < len(full)


def test_probabilities_decide_how_often_blur_and_jpeg_happen():
    never = dataclasses.replace(ALL_ON, blur_probability=0.0, jpeg_probability=0.0)
    half = dataclasses.replace(ALL_ON, blur_probability=0.5, jpeg_probability=0.5)
    records = [draw_sensor_parameters(never, sensor_rng(0, i)) for i in range(50)]
    assert not any("blur_sigma_px" in r or "jpeg_quality" in r for r in records)
    records = [draw_sensor_parameters(ALL_ON, sensor_rng(0, i)) for i in range(50)]
    assert all("blur_sigma_px" in r and "jpeg_quality" in r for r in records)
    records = [draw_sensor_parameters(half, sensor_rng(0, i)) for i in range(400)]
    for key in ("blur_sigma_px", "jpeg_quality"):
        assert 0.4 < np.mean([key in r for r in records]) < 0.6
    qualities = {r["jpeg_quality"] for r in records if "jpeg_quality" in r}
    assert qualities <= set(range(75, 96)) and len(qualities) > 10


# ----------------------------------------------------------------------------- each effect


def test_vignetting_follows_the_cos4_law_of_the_field_angle():
    focal = 1250.0 * W / 1280.0
    # Ray through pixel (u, v): ((u - cx) / f, (v - cy) / f, 1); cos of its angle to the axis.
    v, u = np.mgrid[0:H, 0:W]
    cx, cy = W / 2 - 0.5, H / 2 - 0.5
    cos_angle = 1.0 / np.sqrt(((u - cx) / focal) ** 2 + ((v - cy) / focal) ** 2 + 1.0)
    natural = 1.0 - cos_angle[0, 0] ** 4  # the lens's own corner falloff
    np.testing.assert_allclose(vignetting_gain(H, W, natural, focal), cos_angle**4, rtol=1e-6)
    gain = vignetting_gain(H, W, 0.3, focal)
    for corner in (gain[0, 0], gain[0, -1], gain[-1, 0], gain[-1, -1]):
        assert corner == pytest.approx(0.7, abs=1e-6)
    assert gain.max() == pytest.approx(1.0, abs=1e-3) and gain.min() == pytest.approx(0.7, abs=1e-6)
    # Flat grey through the whole pipeline: corners darker by the strength, centre unchanged.
    config = dataclasses.replace(only("vignetting"), vignetting_strength=Range(0.3, 0.3))
    rgb, _ = apply_sensor(np.full((H, W, 3), 0.5, np.float32), config, sensor_rng(0, 0), focal)
    assert srgb_to_linear(rgb[0, 0]) == pytest.approx([0.35] * 3, abs=0.004)
    assert srgb_to_linear(rgb[H // 2, W // 2]) == pytest.approx([0.5] * 3, abs=0.004)


def test_blur_is_a_gaussian_of_the_given_sigma():
    impulse = np.zeros((41, 41, 3), np.float32)
    impulse[20, 20] = 1.0
    blurred = apply_blur(impulse, 1.5)
    v, u = np.mgrid[0:41, 0:41]
    for channel in range(3):
        weights = blurred[..., channel].astype(np.float64)
        assert weights.sum() == pytest.approx(1.0, abs=1e-5)
        assert (weights * (u - 20) ** 2).sum() == pytest.approx(1.5**2, rel=0.02)
        assert (weights * (v - 20) ** 2).sum() == pytest.approx(1.5**2, rel=0.02)
    flat = np.full((H, W, 3), 0.3, np.float32)
    np.testing.assert_allclose(apply_blur(flat, 2.0), flat, atol=1e-6)


def test_noise_has_shot_and_read_variance():
    rng = np.random.default_rng(5)
    shot, read = 0.02, 0.01
    for level in (0.0, 0.25, 0.9):
        flat = np.full((200, 200, 3), level, np.float32)
        noisy = add_noise(flat, shot, read, rng)
        expected = math.sqrt(shot**2 * level + read**2)
        assert noisy.std() == pytest.approx(expected, rel=0.02)
        assert noisy.mean() == pytest.approx(level, abs=4 * expected / 346)


def test_white_balance_multiplies_each_channel():
    config = dataclasses.replace(only("white_balance"), gain_red=Range(1.2, 1.2), gain_green=Range(1.0, 1.0),
                                 gain_blue=Range(0.8, 0.8))
    rgb, record = apply_sensor(np.full((H, W, 3), 0.2, np.float32), config, sensor_rng(0, 0))
    assert record == {"white_balance_gains": [1.2, 1.0, 0.8]}
    expected = tonemap_srgb8(np.array([0.24, 0.2, 0.16], np.float32))
    assert (rgb == expected).all()


def test_jpeg_round_trip_loses_more_at_lower_quality():
    image = tonemap_srgb8(textured_linear())
    errors = {}
    for quality in (30, 90):
        decoded = jpeg_round_trip(image, quality)
        assert decoded.shape == image.shape and decoded.dtype == np.uint8
        errors[quality] = np.abs(decoded.astype(int) - image).mean()
    assert 0 < errors[90] < errors[30] < 20
    assert jpeg_round_trip(image, 90).tobytes() == jpeg_round_trip(image, 90).tobytes()


# ----------------------------------------------------------------------------- configuration


@pytest.mark.parametrize("text, key", [
    ("sensor:\n  shot_noise: [-0.1, 0.2]\n", "sensor.shot_noise"),
    ("sensor:\n  jpeg_quality: [0, 90]\n", "sensor.jpeg_quality"),
    ("sensor:\n  blur_probability: 2\n", "sensor.blur_probability"),
    ("sensor:\n  iso: 800\n", "sensor.iso"),
    ("sensor:\n  noise: maybe\n", "sensor.noise"),
])
def test_bad_sensor_values_name_file_and_key(tmp_path, text, key):
    path = tmp_path / "family.yaml"
    path.write_text("family: f\n" + text)
    with pytest.raises(UserError) as caught:
        load_family(path)
    assert "family.yaml" in str(caught.value) and key in str(caught.value)


def test_default_family_has_moderate_sensor_effects():
    sensor = load_family(DEFAULT).sensor
    assert sensor == SensorConfig()
    assert sensor_active(sensor) and sensor.jpeg_quality == IntRange(75, 95)
    assert sensor.shot_noise.hi <= 0.02 and sensor.read_noise.hi <= 0.005 and sensor.blur_sigma_px.hi <= 1.5


# ----------------------------------------------------------------------------- the render job

TINY = ["--width", "64", "--height", "48", "--spp", "2", "--no-progress"]
LABEL_FILES = ["instances.png", "depth.exr", "centerness.exr", "planes.json", "camera.json"]


def family_file(folder: Path, sensor: dict) -> Path:
    data = yaml.safe_load(DEFAULT.read_text())
    data["sensor"] = sensor
    path = folder / "family.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """Two samples of the default family rendered with every effect on and with every switch off."""
    from synthglass.cli import main

    root = tmp_path_factory.mktemp("sensor")
    made = {}
    for name, sensor in (("on", {"blur_probability": 1.0, "jpeg_probability": 1.0}),
                         ("off", {effect: False for effect in EFFECTS})):
        folder = root / name
        folder.mkdir()
        scene = family_file(folder, sensor)
        assert main(["render", "--n", "2", "--seed", "5", "--scene", str(scene), "--out", str(folder / "run"),
                     *TINY]) == 0
        made[name] = (scene, folder / "run")
    return made


def test_labels_are_byte_identical_with_the_sensor_on_and_off(runs):
    for index in range(2):
        on = runs["on"][1] / f"{index:06d}"
        off = runs["off"][1] / f"{index:06d}"
        for name in LABEL_FILES:
            assert (on / name).read_bytes() == (off / name).read_bytes(), name
        assert (on / "rgb.png").read_bytes() != (off / "rgb.png").read_bytes()
        meta_on = json.loads((on / "meta.json").read_text())
        meta_off = json.loads((off / "meta.json").read_text())
        assert set(meta_on["sensor"]) == {"vignetting_strength", "blur_sigma_px", "shot_noise", "read_noise",
                                          "white_balance_gains", "jpeg_quality"}
        assert meta_off["sensor"] == {}
        assert meta_on["info"] == meta_off["info"] and meta_on["lighting"] == meta_off["lighting"]


def test_switches_off_give_the_clean_render_of_the_job(runs):
    from synthglass.render.denoise import denoised_srgb8
    from synthglass.render.mitsuba import render_scene
    from synthglass.render.variant import select_variant
    from synthglass.scene import build_scene, scene_rng
    from synthglass.seeds import render_seed

    scene_file, run = runs["off"]
    select_variant(None, threads=os.cpu_count() or 1)  # as the job: one worker, all cores
    scene = build_scene(load_family(scene_file), scene_rng(5, 0))
    # The job's clean image: the render, denoised (the default).
    clean = denoised_srgb8(render_scene(scene, 64, 48, 2, 12, seed=render_seed(5, 0), guides=True))
    stored = np.asarray(Image.open(run / "000000" / "rgb.png").convert("RGB"))
    assert stored.tobytes() == clean.tobytes()
    # With the effects on, the same render comes out visibly changed.
    with_sensor = np.asarray(Image.open(runs["on"][1] / "000000" / "rgb.png").convert("RGB"))
    assert np.count_nonzero(with_sensor != clean) > 0.05 * clean.size
