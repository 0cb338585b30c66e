"""Denoising (the default): Open Image Denoise on the RGB image only; labels untouched; a clear
error without it; --no-denoise switches it off."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import numpy as np
import pytest
import yaml
from PIL import Image

from synthglass.cli import main
from synthglass.errors import UserError

needs_oidn = pytest.mark.skipif(importlib.util.find_spec("pyoidn") is None,
                                reason="pyoidn (a core dependency) is not installed")

TINY = ["--width", "48", "--height", "32", "--spp", "2", "--no-progress", "--seed", "9"]
LABEL_FILES = ["instances.png", "depth.exr", "centerness.exr", "planes.json", "camera.json"]


@pytest.fixture(scope="module")
def runs(tmp_path_factory) -> tuple[Path, Path]:
    root = tmp_path_factory.mktemp("denoise")
    plain, denoised = root / "plain", root / "denoised"
    assert main(["render", "--n", "2", "--out", str(plain), "--no-denoise", *TINY]) == 0
    assert main(["render", "--n", "2", "--out", str(denoised), *TINY]) == 0
    return plain, denoised


@needs_oidn
def test_denoise_changes_the_rgb_and_leaves_every_label_byte_identical(runs):
    plain, denoised = runs
    for sample in ("000000", "000001"):
        noisy_rgb = np.asarray(Image.open(plain / sample / "rgb.png"))
        clean_rgb = np.asarray(Image.open(denoised / sample / "rgb.png"))
        assert noisy_rgb.shape == clean_rgb.shape == (32, 48, 3)
        # Denoising smooths: much more than a few pixels change, and neighbours get closer.
        assert np.mean(np.any(noisy_rgb != clean_rgb, axis=-1)) > 0.2
        roughness = [np.abs(np.diff(image.astype(np.int32), axis=1)).mean()
                     for image in (noisy_rgb, clean_rgb)]
        assert roughness[1] < roughness[0]
        for name in LABEL_FILES:
            assert (plain / sample / name).read_bytes() == (denoised / sample / name).read_bytes(), name


@needs_oidn
def test_denoise_is_part_of_the_run_configuration(runs, capsys):
    plain, denoised = runs
    assert yaml.safe_load((plain / "config.yaml").read_text())["render"]["denoise"] is False
    assert yaml.safe_load((denoised / "config.yaml").read_text())["render"]["denoise"] is True
    meta_plain = json.loads((plain / "000000" / "meta.json").read_text())
    meta_denoised = json.loads((denoised / "000000" / "meta.json").read_text())
    assert (meta_plain["render"]["denoise"], meta_denoised["render"]["denoise"]) == (False, True)
    for meta in (meta_plain, meta_denoised):
        meta["render"].pop("denoise")
        meta.pop("config_sha256")
    assert meta_plain == meta_denoised
    # Resuming the denoised run with --no-denoise would mix two kinds of images: refused.
    capsys.readouterr()
    assert main(["render", "--n", "3", "--out", str(denoised), "--no-denoise", *TINY]) == 2
    error = capsys.readouterr().err
    assert "render.denoise" in error and len(error.strip().splitlines()) == 1
    assert not (denoised / "000002").exists()


def test_a_missing_denoiser_is_one_line_naming_the_extra_and_nothing_is_written(tmp_path, capsys,
                                                                                monkeypatch):
    from synthglass.render import denoise

    with pytest.raises(UserError) as raised:
        denoise.require_denoiser("synthglass_no_such_denoiser")
    message = str(raised.value)
    assert "pip install pyoidn" in message and "--no-denoise" in message and "\n" not in message
    # Through the CLI: the job stops before the run folder exists.
    monkeypatch.setattr(denoise, "DENOISER_MODULE", "synthglass_no_such_denoiser")
    out = tmp_path / "never"
    assert main(["render", "--n", "1", "--out", str(out), *TINY]) == 2
    error = capsys.readouterr().err
    assert "pip install pyoidn" in error and len(error.strip().splitlines()) == 1
    assert not out.exists()


@needs_oidn
def test_denoising_brings_a_noisy_render_closer_to_a_converged_one(mitsuba_variant, room_scene):
    from synthglass.render.denoise import denoised_srgb8
    from synthglass.render.mitsuba import render_scene

    def render(spp, seed, guides=False):
        return render_scene(room_scene, 80, 64, spp, 6, seed=seed, guides=guides)

    reference = render(256, seed=1)["rgb"]
    noisy = render(4, seed=2, guides=True)
    clean = denoised_srgb8(noisy)

    def mse(image):
        return float(np.mean((image.astype(np.float64) - reference.astype(np.float64)) ** 2))

    # Measured: about 260 -> 17 (sRGB levels squared); the claim checked is a 3x reduction.
    assert mse(clean) < mse(noisy["rgb"]) / 3
    assert np.array_equal(clean, denoised_srgb8(noisy))  # deterministic
    assert np.array_equal(noisy["rgb"], render(4, seed=2)["rgb"])  # the guide pass leaves rgb alone


def test_guides_at_glass_pixels_describe_the_surface_behind_the_glass(mitsuba_variant):
    """A clear pane is a window to the denoiser: its guides equal those of the room without it."""
    from synthglass.labels.compute import compute_labels
    from synthglass.render.mitsuba import render_scene
    from tests.conftest import make_room_scene

    def guides(scene):
        rendered = render_scene(scene, 48, 40, 1, 6, seed=3, guides=True)
        return rendered["albedo"], rendered["normal"]

    with_pane = make_room_scene()
    glass = compute_labels(with_pane, 48, 40).instances > 0
    assert glass.mean() > 0.1
    (albedo, normal), (albedo_open, normal_open) = guides(with_pane), guides(make_room_scene(with_pane=False))
    # Same rays, straight through the sheet (its tint is 1): equal up to the hit point's offset.
    assert np.abs(albedo[glass] - albedo_open[glass]).max() < 1e-3
    assert np.abs(normal[glass] - normal_open[glass]).max() < 1e-3
    assert albedo[glass].mean() > 0.3  # the grey wall and the bright box, not a black "glass" colour


def test_guides_follow_the_reflection_where_a_coated_tinted_pane_reflects_more_than_it_passes(
        mitsuba_variant):
    """Coated (0.3 per face: 0.46 for the sheet) and tinted to 0.2 (0.54 x 0.2 passes), the pane is
    a mirror to the denoiser: its guides equal those of a perfect mirror in its place. The
    reflectance is under one half, so a rule of "reflect where Fresnel exceeds 0.5" would look through."""
    from synthglass.labels.compute import compute_labels
    from synthglass.render.mitsuba import render_scene
    from synthglass.scene.glazing import ior_for_reflectance
    from synthglass.scene.types import GlassMaterial, Material, Pane, Surface
    from tests.conftest import make_room_scene, pane_rect

    def guides(scene):
        rendered = render_scene(scene, 48, 40, 1, 6, seed=3, guides=True)
        return rendered["albedo"], rendered["normal"]

    coated = GlassMaterial(ior=ior_for_reflectance(0.3), tint=(0.2, 0.2, 0.2))
    scene = make_room_scene(pane=Pane(id=1, kind="window", rect=pane_rect(), glass=coated))
    glass = compute_labels(scene, 48, 40).instances > 0
    mirror = make_room_scene(with_pane=False)
    mirror.surfaces.append(Surface("mirror", pane_rect(), Material(base_color=(1.0, 1.0, 1.0), kind="metal",
                                                                   roughness=0.0)))
    (albedo, normal), (albedo_mirror, normal_mirror) = guides(scene), guides(mirror)
    (albedo_open, _) = guides(make_room_scene(with_pane=False))
    assert np.abs(albedo[glass] - albedo_mirror[glass]).max() < 1e-3
    assert np.abs(normal[glass] - normal_mirror[glass]).max() < 1e-3
    assert np.abs(albedo[glass] - albedo_open[glass]).max() > 0.1  # not the view through it


def test_replayed_guides_equal_traced_ones(mitsuba_variant):
    """The frozen guide pass of a warm template gives what tracing it afresh gives, scene after scene."""
    import mitsuba as mi

    from synthglass.render.mitsuba import _pixel_means, render_scene, specular_guides
    from synthglass.render.template import SceneTemplate
    from tests.conftest import make_room_scene

    template = SceneTemplate()
    scenes = [make_room_scene(), make_room_scene(with_pane=False), make_room_scene(wall_color=(0.2, 0.4, 0.6))]
    for seed, scene in enumerate(scenes):
        rendered = render_scene(scene, 40, 32, 1, 6, seed=seed, guides=True, template=template)
        traced = specular_guides(template.scene, mi.UInt32(seed), 40, 32)
        np.testing.assert_array_equal(rendered["albedo"], _pixel_means(traced[0], 40, 32))
        np.testing.assert_array_equal(rendered["normal"], _pixel_means(traced[1], 40, 32))
    template.close()
