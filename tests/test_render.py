"""Rendering with real Mitsuba: determinism, pane identity, glass, textures, sky, export, labels.

Expected values come from the scene's own coordinates projected with geometry.py's K (not from
the renderer), from physics (clear glass at normal incidence transmits about 92 %), or from a
second, independent path through Mitsuba (scene.xml loaded from disk).
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import trimesh

from synthglass import geometry
from synthglass.scene.types import (
    AreaLight, Box, Camera, GlassMaterial, Material, Pane, PointLight, Rect, Scene, SkyLight, SunLight, Surface,
)
from tests.conftest import (
    BRIGHT_BOX_CENTER, CAMERA_ORIGIN, PANE_Z, TINY_HEIGHT, TINY_MAX_DEPTH, TINY_SPP, TINY_WIDTH,
    make_room_scene, pane_rect, room_camera,
)

W, H = TINY_WIDTH, TINY_HEIGHT


@pytest.fixture(scope="module")
def render(mitsuba_variant):
    """render_scene through one template for the module, as a render worker keeps one."""
    from synthglass.render.mitsuba import render_scene
    from synthglass.render.template import SceneTemplate

    template = SceneTemplate()

    def run(scene, spp=TINY_SPP, seed=1, width=W, height=H, **kwargs):
        return render_scene(scene, width, height, spp, TINY_MAX_DEPTH, seed, template=template, **kwargs)

    yield run
    template.close()


@pytest.fixture(scope="module")
def hits(mitsuba_variant):
    from synthglass.render.mitsuba import pixel_hits

    return lambda scene, width=W, height=H: pixel_hits(scene, width, height)


def projected_inside(scene: Scene, rect: Rect, width=W, height=H) -> np.ndarray:
    """(H, W) bool: pixel-centre rays that meet `rect` (computed with geometry.py, not Mitsuba)."""
    K = scene.camera.intrinsics(width, height)
    camera_to_world = np.linalg.inv(scene.camera.world_to_camera())
    directions = geometry.pixel_rays(K, width, height) @ camera_to_world[:3, :3].T
    origin = scene.camera.origin
    t = ((rect.center - origin) @ rect.normal) / (directions @ rect.normal)
    offset = origin + t[..., None] * directions - rect.center
    inside = (np.abs(offset @ rect.axis_u) < rect.half_u) & (np.abs(offset @ rect.axis_v) < rect.half_v)
    return (t > 0) & inside


def box_pixel_window(scene: Scene, half: int = 2) -> tuple[slice, slice]:
    """Rows and columns of a (2 half + 1)^2 window around the bright box's projected centre."""
    K = scene.camera.intrinsics(W, H)
    centre = geometry.transform_points(scene.camera.world_to_camera(), BRIGHT_BOX_CENTER)
    u, v = geometry.project_points(K, centre)
    u, v = int(round(u)), int(round(v))
    return slice(v - half, v + half + 1), slice(u - half, u + half + 1)


# Thresholds on rendered pixels. RGB differs between CPUs (and between llvm_ad_rgb and scalar_rgb
# in the same way), so each quantity below is measured over 5 render seeds under both variants by
# `python benchmarks/test_margins.py render` (BENCHMARKS.md, "Test margins"), and each threshold
# lies at least 3 spreads from every measured value. Enough samples per pixel keep the spreads
# small; where a quantity is a single pixel, it is a small window's mean instead.
MEASURE_SPP = 256
# Clear thin glass at normal incidence: n = 1.5, R = 0.04 per interface, T = (1 - R) / (1 + R).
THIN_GLASS_TRANSMITTANCE = 0.96 / 1.04


def lamp_scene(with_pane: bool) -> Scene:
    """A lamp facing the camera where the bright box stands, the clear pane in front of it or not,
    and nothing else: no sky, no other surface that the pane could reflect into the camera."""
    lamp = AreaLight(Rect(BRIGHT_BOX_CENTER, (-1.0, 0.0, 0.0), (0.0, 1.0, 0.0), 0.3, 0.3), (1.0, 1.0, 1.0))
    panes = [Pane(1, "window", pane_rect(), GlassMaterial())] if with_pane else []
    return Scene("test-lamp", room_camera(), panes, [], [lamp])


def clear_glass_quantities(render, seed: int = 1) -> dict[str, float]:
    """Radiance of the bright box seen directly and behind a black sheet (against direct), and of a
    lamp seen through the clear pane against the lamp seen directly."""
    rows, cols = box_pixel_window(make_room_scene())
    without, blocked = (
        render(scene, spp=MEASURE_SPP, seed=seed)["rgb_linear"][rows, cols].mean()
        for scene in (make_room_scene(with_pane=False), make_room_scene(with_pane=False, occluder=True)))
    lamp_through, lamp_direct = (
        render(lamp_scene(with_pane), spp=MEASURE_SPP, seed=seed)["rgb_linear"][rows, cols].mean()
        for with_pane in (True, False))
    return {"direct": float(without), "behind black / direct": float(blocked / without),
            "lamp through / direct": float(lamp_through / lamp_direct)}


def texture_error(render, seed: int = 1) -> float:
    """Largest error of the quadrant texture's colours (3x3 windows at the tile quarters) on a
    2 m x 1 m wall under a uniform unit sky, where radiance = albedo (0.9)."""
    wall_rect = Rect((0.0, 0.0, 3.0), (-1.0, 0.0, 0.0), (0.0, 1.0, 0.0), 1.0, 0.5)
    wall = Surface("wall", wall_rect, Material(texture=quadrant_texture(), texture_size_m=1.0))
    camera = Camera((0.0, 0.0, 0.0), (0.0, 0.0, 1.0), (0.0, 1.0, 0.0), 60.0)
    scene = Scene("texture", camera, [], [wall], [SkyLight((1.0, 1.0, 1.0))])
    image = render(scene, spp=MEASURE_SPP, seed=seed)["rgb_linear"]
    K = camera.intrinsics(W, H)
    # Two 1 m tiles side by side (axis_u is the image's right), each red|green over blue|white.
    expected = {(-0.75, 0.25): "r", (-0.25, 0.25): "g", (0.25, 0.25): "r", (0.75, 0.25): "g",
                (-0.75, -0.25): "b", (-0.25, -0.25): "w", (0.25, -0.25): "b", (0.75, -0.25): "w"}
    colours = {"r": [1, 0, 0], "g": [0, 1, 0], "b": [0, 0, 1], "w": [1, 1, 1]}
    error = 0.0
    for (a, b), colour in expected.items():
        point = wall_rect.center + a * wall_rect.axis_u + b * wall_rect.axis_v
        u, v = geometry.project_points(K, geometry.transform_points(camera.world_to_camera(), point))
        u, v = int(round(u)), int(round(v))
        window = image[v - 1: v + 2, u - 1: u + 2].mean(axis=(0, 1))
        error = max(error, float(np.abs(window - 0.9 * np.array(colours[colour])).max()))
    return error


def tinted_slab_through(render, seed: int = 1) -> np.ndarray:
    """Mean RGB of the bright box seen through a green-tinted 2 cm slab."""
    slab = Pane(1, "window", pane_rect(), GlassMaterial(tint=(0.8, 0.9, 0.8)), thickness=0.02)
    rows, cols = box_pixel_window(make_room_scene(pane=slab))
    return render(make_room_scene(pane=slab), spp=MEASURE_SPP, seed=seed)["rgb_linear"][rows, cols].mean(axis=(0, 1))


def frosted_contrasts(render, seed: int = 1) -> dict[str, float]:
    """The bright box's centre against the wall 12 px to its side, through clear and frosted glass."""
    def contrast(image):
        rows, cols = box_pixel_window(make_room_scene(), half=1)
        beside = slice(cols.start - 12, cols.stop - 12)
        return float(image[rows, cols].mean() - image[rows, beside].mean())

    clear = render(make_room_scene(), spp=MEASURE_SPP, seed=seed)["rgb_linear"]
    frosted_pane = Pane(1, "window", pane_rect(), GlassMaterial(roughness=0.5))
    frosted = render(make_room_scene(pane=frosted_pane), spp=MEASURE_SPP, seed=seed)["rgb_linear"]
    return {"clear": contrast(clear), "frosted / clear": contrast(frosted) / contrast(clear)}


def test_render_is_non_black_deterministic_and_documented(render):
    first = render(make_room_scene())
    second = render(make_room_scene())
    assert first["rgb"].shape == (H, W, 3) and first["rgb"].dtype == np.uint8
    assert first["rgb_linear"].shape == (H, W, 3) and first["rgb_linear"].dtype == np.float32
    assert first["rgb"].mean() > 40 and np.isfinite(first["rgb_linear"]).all()
    # Box filter: byte-identical renders with the same seed.
    assert first["rgb"].tobytes() == second["rgb"].tobytes()
    assert first["rgb_linear"].tobytes() == second["rgb_linear"].tobytes()
    assert render(make_room_scene(), seed=2)["rgb"].tobytes() != first["rgb"].tobytes()
    assert {"load_s", "render_s"} <= set(first["timings"]) and "albedo" not in first


def test_pane_keeps_its_shape_id_and_hits_lie_on_its_plane(hits):
    scene = make_room_scene()
    found = hits(scene)
    expected = projected_inside(scene, pane_rect())
    assert expected.sum() > 500
    on_pane = found["shape_id"] == "pane_1"
    np.testing.assert_array_equal(on_pane, expected)
    assert np.abs(found["position"][on_pane][:, 2] - PANE_Z).max() < 1e-5
    # Besides the scene's shapes: the bounds and the pad light every SceneSpec has (scene_spec.py).
    assert set(found["ids"]) == {
        "pane_1", "surface_0_floor", "surface_1_back-wall", "surface_2_bright-box", "light_0", "bounds",
        "pad_light"}
    assert (found["shape_id"][-1] == "surface_0_floor").all()
    assert np.abs(found["position"][-1, :, 1]).max() < 1e-5


def test_two_panes_with_the_same_glass_stay_two_shapes(hits):
    scene = make_room_scene()
    scene.panes.append(Pane(id=2, kind="window", rect=pane_rect(z=1.5, x=1.1)))
    found = hits(scene)
    assert (found["shape_id"] == "pane_2").sum() > 20
    np.testing.assert_array_equal(found["shape_id"] == "pane_2", projected_inside(scene, scene.panes[1].rect))


def test_clear_glass_transmits_the_bright_box(render):
    measured = clear_glass_quantities(render)
    assert measured["direct"] > 0.4
    # Thin glass, n = 1.5, normal incidence: R = 0.04 per interface, and with the inter-reflections
    # T = (1 - R) / (1 + R) = 0.923. Nothing else reaches the camera (see lamp_scene), so the ratio
    # is T: glass that reflects nothing gives 1, a single interface 0.96, either fails.
    # Measured over render seeds 1-5 under llvm_ad_rgb and scalar_rgb: 0.9175-0.9270 (spread 0.0095,
    # the thin-glass sampler's reflect-or-transmit choice); the bounds lie 3 spreads beyond that.
    assert abs(measured["lamp through / direct"] - THIN_GLASS_TRANSMITTANCE) < 0.035
    assert measured["behind black / direct"] < 0.05


def test_scene_a_then_b_then_a_repeats_a_exactly(render):
    scene_b = make_room_scene(pane=Pane(1, "window", pane_rect(z=2.5, x=0.3)), wall_color=(0.2, 0.5, 0.7))
    first = render(make_room_scene())["rgb"]
    other = render(scene_b)["rgb"]
    again = render(make_room_scene())["rgb"]
    assert other.tobytes() != first.tobytes()
    assert again.tobytes() == first.tobytes()


def test_same_structure_scenes_reuse_the_compiled_kernels(render):
    import drjit as dr

    scene_b = make_room_scene(pane=Pane(1, "window", pane_rect(z=2.5, x=0.3)), wall_color=(0.2, 0.5, 0.7))
    render(make_room_scene())  # warm up
    dr.set_flag(dr.JitFlag.KernelHistory, True)
    try:
        dr.kernel_history()
        render(make_room_scene())
        kernels_a = {k["hash"] for k in dr.kernel_history() if k["type"] == dr.KernelType.JIT}
        render(scene_b, seed=5)
        kernels_b = {k["hash"] for k in dr.kernel_history() if k["type"] == dr.KernelType.JIT}
    finally:
        dr.set_flag(dr.JitFlag.KernelHistory, False)
    # A freed scene leaves no object ids behind: B runs exactly A's kernels (no new compilation).
    assert kernels_a and kernels_b <= kernels_a


def test_exposure_scales_linear_radiance_and_tonemaps(render):
    from synthglass.render.tonemap import tonemap_srgb8

    plain = render(make_room_scene())
    scene = make_room_scene()
    scene.exposure_ev = 1.0
    brighter = render(scene)
    np.testing.assert_array_equal(brighter["rgb_linear"], 2.0 * plain["rgb_linear"])
    np.testing.assert_array_equal(brighter["rgb"], tonemap_srgb8(2.0 * plain["rgb_linear"]))


def test_guides_give_albedo_and_normals_without_changing_rgb(render):
    plain = render(make_room_scene())
    guided = render(make_room_scene(), guides=True)
    assert guided["rgb"].tobytes() == plain["rgb"].tobytes()
    assert guided["albedo"].shape == guided["normal"].shape == (H, W, 3)
    # Bottom row: the floor, albedo 0.5, normal +y; row 10, column 5: the back wall, albedo 0.6.
    np.testing.assert_allclose(guided["albedo"][-1, 5:-5], 0.5, atol=1e-5)
    np.testing.assert_allclose(guided["normal"][-1, 5:-5], np.tile([0.0, 1.0, 0.0], (W - 10, 1)), atol=1e-5)
    np.testing.assert_allclose(guided["albedo"][10, 5], 0.6, atol=1e-5)


def quadrant_texture() -> np.ndarray:
    """16 x 16: red top-left, green top-right, blue bottom-left, white bottom-right."""
    texture = np.zeros((16, 16, 3), np.float32)
    texture[:8, :8] = (0.9, 0.0, 0.0)
    texture[:8, 8:] = (0.0, 0.9, 0.0)
    texture[8:, :8] = (0.0, 0.0, 0.9)
    texture[8:, 8:] = (0.9, 0.9, 0.9)
    return texture


def test_texture_tiles_in_metres_and_stays_upright(render):
    # A wrong tiling, a mirrored or upside-down texture puts another colour there: an error near 0.9.
    assert texture_error(render) < 0.15


def sky_means(render, seed: int = 1) -> dict[str, float]:
    """Mean radiance looking up and down into a sky image whose top half is 2 and bottom half 0."""
    sky = np.zeros((16, 32, 3), np.float32)
    sky[:8] = 2.0
    looks = {}
    for name, target in (("up", (0.0, 1.0, 0.0)), ("down", (0.0, -1.0, 0.0))):
        camera = Camera((0.0, 0.0, 0.0), target, (0.0, 0.0, 1.0), 60.0)
        scene = Scene("sky", camera, [], [], [SkyLight(image=sky)])
        looks[name] = float(render(scene, width=16, height=16, seed=seed)["rgb_linear"].mean())
    return looks


def test_sky_image_top_is_up(render):
    looks = sky_means(render)
    assert looks["up"] == pytest.approx(2.0, abs=0.05) and looks["down"] == pytest.approx(0.0, abs=0.05)


def test_slab_is_hit_on_its_camera_facing_face(hits, render):
    slab = Pane(1, "window", pane_rect(), GlassMaterial(tint=(0.8, 0.9, 0.8)), thickness=0.02)
    scene = make_room_scene(pane=slab)
    found = hits(scene)
    centre = found["shape_id"][H // 2, W // 2]
    assert centre == "pane_1"
    assert found["position"][H // 2, W // 2, 2] == pytest.approx(PANE_Z - 0.01, abs=1e-5)
    through = tinted_slab_through(render)
    # Tinted slab: green passes best; light still gets through both interfaces.
    assert through[1] - through[0] > 0.04 and through[1] > 0.3


def every_material_scene() -> Scene:
    """The test room with a frosted pane, a rough slab, and plastic and metal boxes, textured."""
    texture = quadrant_texture()
    scene = make_room_scene(pane=Pane(1, "window", pane_rect(), GlassMaterial(roughness=0.2)))
    kinds = [("plastic", 0.2), ("plastic", 0.0), ("metal", 0.1), ("metal", 0.0)]
    for index, (kind, roughness) in enumerate(kinds):
        box = Box((-1.5 + index, 0.3, 3.0), np.eye(3), np.full(3, 0.2))
        material = Material(kind=kind, roughness=roughness, texture=texture)
        scene.surfaces.append(Surface(f"{kind}{index}", box, material))
    rough_slab = Pane(2, "window", pane_rect(z=1.5, x=1.1), GlassMaterial(roughness=0.1), thickness=0.01)
    scene.panes.append(rough_slab)
    return scene


def test_every_material_and_glass_kind_renders(render):
    image = render(every_material_scene())["rgb_linear"]
    assert np.isfinite(image).all() and image.mean() > 0.05


def test_frosted_glass_blurs_what_is_behind_it(render):
    measured = frosted_contrasts(render)
    assert measured["clear"] > 0.3
    assert measured["frosted / clear"] < 0.65  # measured 0.17-0.29; glass that does not blur gives 1


def test_unknown_material_kind_is_refused(render):
    scene = make_room_scene()
    scene.surfaces[0].material = Material(kind="velvet")
    with pytest.raises(ValueError, match="velvet"):
        render(scene)


def test_scene_xml_loads_and_renders_the_same_pixels(render, tmp_path):
    import mitsuba as mi

    from synthglass.render.scene_xml import write_scene_xml

    scene = make_room_scene()
    # A camera off the axes: its to_world must reach Mitsuba bit for bit through both paths.
    scene.camera = Camera(CAMERA_ORIGIN, (0.13, 1.27, 1.0), (0.05, 1.0, 0.0), 57.3)
    scene.panes.append(Pane(id=2, kind="window", rect=pane_rect(z=1.5, x=1.1)))  # same glass as pane 1
    scene.surfaces[1].material = Material(texture=quadrant_texture(), texture_size_m=0.5)
    scene.lights[1] = SkyLight(image=np.full((8, 16, 3), 0.3, np.float32))
    # One of every BSDF and light the export writes.
    scene.panes.append(Pane(3, "window", pane_rect(z=2.5, x=-1.2), GlassMaterial(roughness=0.1)))
    scene.panes.append(Pane(4, "window", pane_rect(z=3.0, x=1.4), GlassMaterial(tint=(0.8, 1.0, 0.9)), 0.02))
    scene.panes.append(Pane(5, "window", pane_rect(z=3.5, x=-1.4), GlassMaterial(roughness=0.2), 0.02))
    for index, (kind, roughness) in enumerate([("plastic", 0.2), ("metal", 0.1), ("metal", 0.0)]):
        box = Box((-1.0 + index, 0.3, 2.8), np.eye(3), np.full(3, 0.2))
        scene.surfaces.append(Surface(f"{kind} {index}", box, Material(kind=kind, roughness=roughness)))
    scene.lights.append(SunLight(direction=(0.3, -1.0, 0.5), irradiance=(2.0, 1.8, 1.5)))
    scene.lights.append(PointLight(position=(0.5, 2.0, 1.0), intensity=(1.0, 1.0, 1.0)))
    direct = render(scene, seed=11)["rgb_linear"]
    path = write_scene_xml(scene, tmp_path / "sample", W, H, TINY_SPP, TINY_MAX_DEPTH, 11)
    assert path == tmp_path / "sample" / "scene.xml"
    loaded = mi.load_file(str(path))  # default options: the loader's mesh merging is on
    ids = sorted(shape.id() for shape in loaded.shapes())
    assert ids == sorted([f"pane_{k}" for k in range(1, 6)] + [
        "surface_0_floor", "surface_1_back-wall", "surface_2_bright-box", "surface_3_plastic-0",
        "surface_4_metal-1", "surface_5_metal-2", "light_0", "bounds", "pad_light"])
    assert len(loaded.emitters()) == 6  # area, sky, sun, point and the two pads
    from_file = np.array(mi.render(loaded), dtype=np.float32)
    del loaded
    np.testing.assert_array_equal(from_file, direct)
    # Meshes on disk: a rect is 2 triangles, a box 12; paths are relative.
    meshes = tmp_path / "sample" / "meshes"
    assert len(trimesh.load(meshes / "pane_1.ply", process=False).faces) == 2
    assert len(trimesh.load(meshes / "surface_2_bright-box.ply", process=False).faces) == 12
    assert str(tmp_path) not in path.read_text()


def test_scalar_variant_renders_and_hits_the_same_pane(tmp_path):
    # Variants are process-global: the scalar path runs in its own process.
    code = (
        "import numpy as np\n"
        "from tests.conftest import make_room_scene\n"
        "from synthglass.render.variant import select_variant\n"
        "assert select_variant('scalar_rgb') == 'scalar_rgb'\n"
        "from synthglass.render.mitsuba import render_scene, pixel_hits\n"
        "image = render_scene(make_room_scene(), 20, 16, 4, 6, 1)['rgb_linear']\n"
        "found = pixel_hits(make_room_scene(), 20, 16)\n"
        f"np.save(r'{tmp_path}/image.npy', image)\n"
        f"np.save(r'{tmp_path}/ids.npy', found['shape_id'])\n"
    )
    repository = Path(__file__).resolve().parents[1]
    result = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=300, cwd=repository
    )
    assert result.returncode == 0, result.stderr
    image = np.load(tmp_path / "image.npy")
    ids = np.load(tmp_path / "ids.npy")
    assert image.shape == (16, 20, 3) and image.mean() > 0.1
    np.testing.assert_array_equal(ids == "pane_1", projected_inside(make_room_scene(), pane_rect(), 20, 16))


def near_an_edge(labels: np.ndarray) -> np.ndarray:
    """(H, W) bool: pixels within 1 px (8-neighbourhood) of a pixel with another label."""
    padded = np.pad(labels, 1, mode="edge")
    near = np.zeros(labels.shape, dtype=bool)
    for dv in (-1, 0, 1):
        for du in (-1, 0, 1):
            near |= padded[1 + dv: 1 + dv + labels.shape[0], 1 + du: 1 + du + labels.shape[1]] != labels
    return near


def test_sensor_frame_is_mitsubas_look_at(mitsuba_variant):
    import mitsuba as mi

    from synthglass.render.scene_spec import sensor_to_world

    camera = Camera((0.3, 1.4, -0.2), (1.1, 0.9, 3.0), (0.1, 1.0, 0.2), 50.0)
    look_at = mi.ScalarTransform4f().look_at(origin=camera.origin, target=camera.target, up=camera.up)
    np.testing.assert_allclose(sensor_to_world(camera), np.array(look_at.matrix), atol=1e-6)


def test_labels_agree_with_mitsubas_first_hits(hits):
    labels_module = pytest.importorskip("synthglass.labels.compute")
    scene = make_room_scene()
    scene.camera = Camera(CAMERA_ORIGIN, (0.1, 1.15, 1.0), (-0.04, 1.0, 0.0), 62.0)
    tilted = Rect((-1.0, 1.0, 2.8), (0.9, 0.0, 0.45), (0.0, 1.0, 0.1), 0.5, 0.6)
    scene.panes.append(Pane(id=2, kind="window", rect=tilted))
    scene.panes.append(Pane(id=3, kind="window", rect=pane_rect(z=3.0, x=1.0), thickness=0.03))
    labels = labels_module.compute_labels(scene, W, H)
    found = hits(scene)
    world_to_camera = scene.camera.world_to_camera()

    mitsuba_instances = np.zeros((H, W), dtype=np.int64)
    for pane in scene.panes:
        mitsuba_instances[found["shape_id"] == f"pane_{pane.id}"] = pane.id
    assert {1, 2, 3} <= set(np.unique(mitsuba_instances))
    # Instance ids agree (a slab's thin edge is glass in both) except within one pixel of a boundary.
    disagree = labels.instances.astype(np.int64) != mitsuba_instances
    assert not (disagree & ~near_an_edge(mitsuba_instances)).any()

    glass = (labels.instances > 0) & (labels.instances == mitsuba_instances)
    points = geometry.transform_points(world_to_camera, found["position"])
    planes = {entry["id"]: entry for entry in labels.planes}
    for pane in scene.panes:
        mask = glass & (labels.instances == pane.id)
        normal, offset = np.array(planes[pane.id]["normal"]), planes[pane.id]["d"]
        # Hits on the pane's plane; a slab's side faces (glass, with the plane's depth) lie off it.
        on_plane = mask & (np.abs(points @ normal + offset) < 1e-4)
        assert on_plane.sum() > 10 and (pane.thickness > 0 or on_plane.sum() == mask.sum()), pane.id
        np.testing.assert_allclose(labels.glass_depth[on_plane], points[on_plane][:, 2], rtol=1e-5, atol=1e-5)


def test_srgb_tonemap_matches_known_values():
    from synthglass.render.tonemap import linear_to_srgb, srgb_to_linear, tonemap_srgb8

    linear = np.array([0.0, 0.0031308, 0.18, 0.5, 1.0, 4.0, np.nan, np.inf, -1.0], np.float32)
    # 18 % grey is sRGB 118; linear 0.5 is 188; the curve's knee 0.0031308 maps to 0.04045.
    np.testing.assert_array_equal(tonemap_srgb8(linear), [0, 10, 118, 188, 255, 255, 0, 0, 0])
    np.testing.assert_array_equal(tonemap_srgb8(linear[:5] / 2, exposure_ev=1.0), tonemap_srgb8(linear[:5]))
    x = np.linspace(0.0, 1.0, 101)
    np.testing.assert_allclose(srgb_to_linear(linear_to_srgb(x)), x, atol=1e-12)
    assert srgb_to_linear(np.array([188], np.uint8))[0] == pytest.approx(0.5, abs=0.003)


def _room_with_lamps(radiance_step: float = 0.0) -> Scene:
    """The test room lit by its sky and four equal ceiling lamps; radiance_step > 0 makes each lamp's
    blue a hair brighter than the last, so that no two share a radiance (and a mesh)."""
    scene = make_room_scene()
    scene.lights = [light for light in scene.lights if isinstance(light, SkyLight)]
    for k in range(4):
        rect = Rect((-1.2 + 0.8 * k, 3.0, 1.5), (1.0, 0.0, 0.0), (0.0, 0.0, 1.0), 0.3, 0.3)
        scene.lights.append(AreaLight(rect, (8.0, 8.0, 8.0 * (1.0 + radiance_step * (k + 1)))))
    return scene


def test_area_lights_of_one_radiance_share_one_emitting_mesh():
    from synthglass.render.scene_spec import PAD_LIGHT, scene_spec

    scene = _room_with_lamps()
    scene.lights.append(AreaLight(Rect((0.0, 3.0, 3.5), (1.0, 0.0, 0.0), (0.0, 0.0, 1.0), 0.3, 0.3), (2.0, 2.0, 2.0)))
    emitting = [m for m in scene_spec(scene, W, H, 1, 4, 0).meshes if m.emitter is not None and m.id != PAD_LIGHT]
    # Named after their first light (index 1: the sky is light 0); the four lamps in one mesh,
    # picked as often as the four were.
    assert [m.id for m in emitting] == ["light_1", "light_5"]
    assert len(emitting[0].faces) == 8 and emitting[0].emitter["sampling_weight"] == 4.0
    assert len(emitting[1].faces) == 2 and "sampling_weight" not in emitting[1].emitter
    lamp_corners = np.concatenate([light.rect.corners() for light in scene.lights[1:5]])
    np.testing.assert_allclose(emitting[0].vertices, lamp_corners, atol=1e-6)


def test_merged_lamps_give_the_light_of_separate_ones(render):
    """The merged mesh samples lamps of one size as picking one lamp, then a point on it, did: the
    image's mean is the same. Measured over seeds 0-5 at this size (64x48, 16 spp): the two means
    differ by 0.002-0.13 %; a misplaced or mis-weighted lamp moves them by far more than 1 %."""
    from synthglass.render.scene_spec import scene_spec

    separate_scene = _room_with_lamps(radiance_step=1e-6)
    # Four lamp meshes and the pad light.
    assert sum(m.emitter is not None for m in scene_spec(separate_scene, W, H, 1, 4, 0).meshes) == 4 + 1
    merged = render(_room_with_lamps(), spp=16, seed=3, width=64, height=48)["rgb_linear"].mean()
    separate = render(separate_scene, spp=16, seed=3, width=64, height=48)["rgb_linear"].mean()
    assert abs(merged / separate - 1.0) < 0.01
