"""The default family's builder: determinism, and geometric promises checked independently of it."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from synthglass import geometry
from synthglass.errors import UserError
from synthglass.family_config import Choice, IntRange, Range, config_identity, load_family
from synthglass.family_schema import Colors, MaterialsConfig
from synthglass.scene import (
    AreaLight,
    Box,
    SkyLight,
    SunLight,
    build_scene,
    scene_rng,
)
from synthglass.labels.compute import compute_labels
from synthglass.scene.lighting import light_color, luminance
from synthglass.scene.materials import sample_palette
from synthglass.scene.room import split_wall

DEFAULT = Path(__file__).resolve().parents[1] / "synthglass" / "families" / "default.yaml"
SEEDS = range(50)
WIDTH, HEIGHT = 80, 64


@pytest.fixture(scope="module")
def config():
    return load_family(DEFAULT)


@pytest.fixture(scope="module")
def scenes(config):
    return [build_scene(config, scene_rng(7, index)) for index in SEEDS]


def flatten(value, path="scene"):
    """(path, leaf) pairs of every value in a scene, arrays included."""
    if dataclasses.is_dataclass(value):
        for f in dataclasses.fields(value):
            yield from flatten(getattr(value, f.name), f"{path}.{f.name}")
    elif isinstance(value, dict):
        for key in sorted(value):
            yield from flatten(value[key], f"{path}[{key!r}]")
    elif isinstance(value, (list, tuple)):
        yield f"{path}#len", len(value)
        for index, item in enumerate(value):
            yield from flatten(item, f"{path}[{index}]")
    else:
        yield path, value


def same(a, b) -> bool:
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        both = isinstance(a, np.ndarray) and isinstance(b, np.ndarray)
        return both and a.dtype == b.dtype and np.array_equal(a, b)
    return type(a) is type(b) and a == b


def room_bounds(scene):
    floor = next(s.shape for s in scene.surfaces if s.name == "floor0")
    ceiling = next(s.shape for s in scene.surfaces if s.name == "ceiling0")
    corners = floor.corners()
    return corners.min(axis=0), np.array([corners[:, 0].max(), ceiling.center[1], corners[:, 2].max()])


def faces(shape):
    return shape.faces() if isinstance(shape, Box) else [shape]


def pane_hits(scene) -> np.ndarray:
    """(H, W) bool: pixel-centre rays of a WIDTH x HEIGHT image that meet any pane in front."""
    world_to_camera = scene.camera.world_to_camera()
    rotation, origin = world_to_camera[:3, :3], scene.camera.origin
    rays = geometry.pixel_rays(scene.camera.intrinsics(WIDTH, HEIGHT), WIDTH, HEIGHT) @ rotation  # world dirs
    hit = np.zeros((HEIGHT, WIDTH), dtype=bool)
    for pane in scene.panes:
        rect = pane.rect
        with np.errstate(divide="ignore", invalid="ignore"):
            t = ((rect.center - origin) @ rect.normal) / (rays @ rect.normal)
        local = origin + t[..., None] * rays - rect.center
        inside = (np.abs(local @ rect.axis_u) <= rect.half_u) & (np.abs(local @ rect.axis_v) <= rect.half_v)
        hit |= inside & (t > 0) & np.isfinite(t)
    return hit


def polygon_area(points: np.ndarray) -> float:
    x, y = points[:, 0], points[:, 1]
    return 0.5 * abs(float(x @ np.roll(y, -1) - y @ np.roll(x, -1)))


def intersection_area(a: np.ndarray, b: np.ndarray) -> float:
    """Area of the intersection of two convex counter-clockwise polygons (N, 2) by clipping."""
    polygon = a
    for i in range(len(b)):
        p, q = b[i], b[(i + 1) % len(b)]
        edge = q - p
        side = lambda x: edge[0] * (x[..., 1] - p[1]) - edge[1] * (x[..., 0] - p[0])  # noqa: E731
        kept = []
        for j in range(len(polygon)):
            u, v = polygon[j], polygon[(j + 1) % len(polygon)]
            su, sv = side(u), side(v)
            if su >= 0:
                kept.append(u)
            if (su >= 0) != (sv >= 0):
                kept.append(u + (v - u) * (su / (su - sv)))
        if len(kept) < 3:
            return 0.0
        polygon = np.array(kept)
    return polygon_area(polygon)


def coplanar_overlaps(scene, tolerance=1e-7):
    """Pairs of faces that lie in one plane and overlap with positive area.

    Two faces of closed boxes that touch back to back (opposite normals) are inside the solid
    and allowed; everything else overlapping in one plane would flicker in a path tracer.
    """
    records = []  # (label, rect, is_box_face)
    for surface in scene.surfaces:
        records += [(surface.name, rect, isinstance(surface.shape, Box)) for rect in faces(surface.shape)]
    records += [(f"pane{p.id}", p.rect, False) for p in scene.panes]
    records += [(f"light{i}", light.rect, False) for i, light in enumerate(scene.lights)
                if isinstance(light, AreaLight)]
    groups = {}
    for label, rect, is_box in records:
        u, v = rect.axis_u, rect.axis_v
        normal = np.array([u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]])
        sign = 1.0 if next(c for c in normal if abs(c) > 1e-9) > 0 else -1.0
        key = tuple(np.round(np.append(sign * normal, sign * normal @ rect.center), 5))
        groups.setdefault(key, []).append((label, rect, is_box, normal, rect.corners()))
    found = []
    for members in groups.values():
        for i in range(len(members)):
            la, ra, box_a, na, ca = members[i]
            a2 = np.stack([(ca - ra.center) @ ra.axis_u, (ca - ra.center) @ ra.axis_v], axis=1)
            for j in range(i + 1, len(members)):
                lb, rb, box_b, nb, cb = members[j]
                if box_a and box_b and na @ nb < 0:
                    continue
                if abs((rb.center - ra.center) @ na) > tolerance:
                    continue
                b2 = np.stack([(cb - ra.center) @ ra.axis_u, (cb - ra.center) @ ra.axis_v], axis=1)
                apart = (np.any(a2.max(axis=0) <= b2.min(axis=0) + 1e-9)
                         or np.any(b2.max(axis=0) <= a2.min(axis=0) + 1e-9))
                if apart:
                    continue
                e1, e2 = b2[1] - b2[0], b2[2] - b2[1]
                if e1[0] * e2[1] - e1[1] * e2[0] < 0:
                    b2 = b2[::-1]
                if intersection_area(a2, b2) > 1e-8:
                    found.append((la, lb))
    return found


# ----------------------------------------------------------------------------- seeds


def test_scene_rng_is_the_seed_sequence_of_run_seed_and_index():
    expected = np.random.default_rng(np.random.SeedSequence([3, 11])).random(4)
    assert np.array_equal(scene_rng(3, 11).random(4), expected)
    assert not np.array_equal(scene_rng(3, 12).random(4), expected)
    with pytest.raises(UserError, match="seed"):
        scene_rng(-1, 0)
    with pytest.raises(ValueError):
        scene_rng(0, -1)


def test_same_seed_gives_an_identical_scene_and_other_seeds_differ(config):
    first = list(flatten(build_scene(config, scene_rng(5, 9))))
    second = list(flatten(build_scene(config, scene_rng(5, 9))))
    assert [path for path, _ in first] == [path for path, _ in second]
    mismatched = [path for (path, a), (_, b) in zip(first, second) if not same(a, b)]
    assert mismatched == []
    other = list(flatten(build_scene(config, scene_rng(5, 10))))
    assert [p for p, _ in other] != [p for p, _ in first] or any(
        not same(a, b) for (_, a), (_, b) in zip(first, other))
    origins = {tuple(build_scene(config, scene_rng(5, i)).camera.origin) for i in range(5)}
    assert len(origins) == 5


# ----------------------------------------------------------------------------- configured draws


def test_configured_building_and_tree_sizes_reach_the_scene(config):
    exterior = dataclasses.replace(
        config.exterior, buildings=IntRange(6, 6), building_width_m=Range(9.0, 9.0),
        building_height_m=Range(20.0, 20.0), building_depth_m=Range(11.0, 11.0), trees=IntRange(4, 4),
        tree_height_m=Range(6.0, 6.0), tree_trunk_width_m=Range(0.3, 0.3),
        tree_trunk_fraction=Range(0.5, 0.5))
    fixed = dataclasses.replace(config, exterior=exterior)
    for index in range(3):
        scene = build_scene(fixed, scene_rng(4, index))
        buildings = [s.shape for s in scene.surfaces if s.name.startswith("building")]
        trunks = [s.shape for s in scene.surfaces if s.name.endswith("_trunk")]
        assert buildings and all(np.allclose(box.half_extents, [4.5, 10.0, 5.5]) for box in buildings)
        assert trunks and all(np.allclose(box.half_extents, [0.15, 1.5, 0.15]) for box in trunks)


def test_configured_sun_colour_temperature_reaches_the_scene(config):
    lighting = dataclasses.replace(config.lighting, mode=Choice.of(day=1.0),
                                   sun_color_temperature_k=Range(3000.0, 3000.0))
    for index in range(3):
        scene = build_scene(dataclasses.replace(config, lighting=lighting), scene_rng(4, index))
        sun = next(light for light in scene.lights if isinstance(light, SunLight))
        irradiance = np.asarray(sun.irradiance)
        assert irradiance / luminance(irradiance) == pytest.approx(light_color(3000.0))


def test_configured_colours_reach_the_palette():
    materials = dataclasses.replace(
        MaterialsConfig(), floor=Choice.of(carpet=1.0), carpet_colors=Colors(((0.1, 0.2, 0.3),)),
        carpet_jitter=0.0, fabric_brightness=Range(0.3, 0.3), fabric_chroma=0.0)
    for seed in range(3):
        palette = sample_palette(materials, np.random.default_rng(seed), "grass")
        assert all(fabric.base_color == (0.3, 0.3, 0.3) for fabric in palette.fabric)
        # Carpet is its colour times a grey shade (never clipped): the mean keeps its hue.
        mean = np.asarray(palette.floor.base_color)
        assert mean / mean[2] == pytest.approx([1 / 3, 2 / 3, 1.0], rel=1e-5)


# ----------------------------------------------------------------------------- geometry over many seeds


def test_pane_counts_and_ids(scenes):
    for scene in scenes:
        assert 1 <= len(scene.panes) <= 10
        assert [p.id for p in scene.panes] == list(range(1, len(scene.panes) + 1))
        assert all(p.kind in ("window", "door", "partition") and p.thickness == 0.0 for p in scene.panes)
        assert scene.info["num_panes"] == len(scene.panes)
    counts = {len(scene.panes) for scene in scenes}
    assert min(counts) <= 3 and max(counts) >= 8


def test_camera_heights_lie_in_the_two_bands_and_both_occur(scenes):
    modes = set()
    for scene in scenes:
        floor_y = room_bounds(scene)[0][1]
        height = scene.camera.origin[1] - floor_y
        assert 1.2 <= height <= 1.8 or 0.4 <= height <= 0.8, height
        mode = "handheld" if height >= 1.2 else "robot"
        assert scene.info["camera_height_mode"] == mode
        modes.add(mode)
    assert modes == {"handheld", "robot"}


def test_camera_is_inside_the_room_and_outside_furniture(scenes):
    for scene in scenes:
        lo, hi = room_bounds(scene)
        origin = scene.camera.origin
        assert np.all(origin > lo) and np.all(origin < hi)
        for surface in scene.surfaces:
            if surface.category in ("furniture", "frame"):
                box = surface.shape
                local = box.rotation.T @ (origin - box.center)
                assert np.any(np.abs(local) > box.half_extents), surface.name


def test_glass_is_in_front_of_the_camera_and_in_the_image(scenes):
    for scene in scenes:
        hits = pane_hits(scene)
        assert hits.mean() >= 0.01, (scene.info, hits.mean())


def plane_through(corners):
    """Exact plane (normal, offset) through the first three of a planar polygon's corners."""
    normal = np.cross(corners[1] - corners[0], corners[2] - corners[0])
    normal /= np.linalg.norm(normal)
    return normal, -normal @ corners[0]


def test_rows_of_panes_share_exactly_one_plane(scenes):
    rows = 0
    for scene in scenes:
        world_to_camera = scene.camera.world_to_camera()
        panes = {p.id: p for p in scene.panes}
        for element in scene.info["elements"]:
            planes = []
            for pane_id in element["panes"]:
                corners = geometry.transform_points(world_to_camera, panes[pane_id].rect.corners())
                normal, offset = geometry.canonical_plane(*plane_through(corners))
                planes.append(np.append(normal, offset))
            assert np.abs(np.array(planes) - planes[0]).max() < 1e-9
            rows += len(planes) >= 2
        # Panes of different elements are on different planes (walls and a partition).
        for a in scene.info["elements"]:
            for b in scene.info["elements"]:
                if a is not b and a["wall"] == b["wall"]:
                    assert a["kind"] != "partition"
    assert rows >= 10


def test_nothing_overlaps_in_one_plane(scenes):
    for scene in scenes[:25]:
        assert coplanar_overlaps(scene) == [], scene.info["elements"]


def test_panes_sit_in_their_wall_openings(scenes):
    """Every outer-wall pane is in the plane of a wall and no wall piece covers any pane."""
    for scene in scenes:
        shell = [s for s in scene.surfaces
                 if s.category == "shell" and not s.name.startswith(("floor", "ceiling"))]
        outer = {i for e in scene.info["elements"] if e["wall"] != "partition" for i in e["panes"]}
        for pane in scene.panes:
            same_plane = [s.shape for s in shell
                          if abs(abs(s.shape.normal @ pane.rect.normal) - 1) < 1e-12
                          and abs((s.shape.center - pane.rect.center) @ pane.rect.normal) < 1e-12]
            assert same_plane or pane.id not in outer, f"pane {pane.id} lies in no wall"
            corners = pane.rect.corners()
            for rect in same_plane:
                local = corners - rect.center
                u, v = local @ rect.axis_u, local @ rect.axis_v
                overlap_u = min(u.max(), rect.half_u) - max(u.min(), -rect.half_u)
                overlap_v = min(v.max(), rect.half_v) - max(v.min(), -rect.half_v)
                assert overlap_u <= 1e-9 or overlap_v <= 1e-9, f"pane {pane.id} is covered by a wall"


def test_lighting_day_has_sun_and_sky_night_has_area_lights(scenes):
    seen = set()
    for scene in scenes:
        kinds = {type(light) for light in scene.lights}
        if scene.lighting == "day":
            assert SunLight in kinds and SkyLight in kinds
            sun = next(light for light in scene.lights if isinstance(light, SunLight))
            assert sun.direction[1] < 0 and 3.0 <= max(sun.irradiance) <= 10.0 * 1.5
        else:
            assert scene.lighting == "night"
            assert SunLight not in kinds
            area = [light for light in scene.lights if isinstance(light, AreaLight)]
            assert area and all(light.rect.normal[1] == -1.0 for light in area)
            sky = next(light for light in scene.lights if isinstance(light, SkyLight))
            assert max(sky.radiance) <= 0.03
        assert np.isfinite(scene.exposure_ev) and -12 <= scene.exposure_ev <= 12
        seen.add(scene.lighting)
    assert seen == {"day", "night"}


def test_area_lights_hang_below_the_ceiling_inside_the_room(scenes):
    for scene in scenes:
        lo, hi = room_bounds(scene)
        for light in scene.lights:
            if isinstance(light, AreaLight):
                corners = light.rect.corners()
                assert np.all(corners[:, 1] < hi[1]) and np.all(corners[:, 1] > hi[1] - 0.05)
                assert np.all(corners[:, [0, 2]] > lo[[0, 2]]) and np.all(corners[:, [0, 2]] < hi[[0, 2]])


def test_textures_are_small_linear_float_images(scenes):
    for scene in scenes[:5]:
        textures = [s.material.texture for s in scene.surfaces if s.material.texture is not None]
        assert textures
        for texture in textures:
            assert texture.dtype == np.float32 and texture.ndim == 3 and texture.shape[2] == 3
            assert texture.shape[0] <= 256 and texture.min() >= 0.0 and texture.max() <= 1.0
        sky = next(light for light in scene.lights if isinstance(light, SkyLight))
        assert sky.image.dtype == np.float32 and sky.image.shape[2] == 3 and np.all(sky.image >= 0)


def test_switches_turn_parts_off(config):
    off = dataclasses.replace(
        config,
        materials=dataclasses.replace(config.materials, textures=False),
        furniture=dataclasses.replace(config.furniture, enabled=False),
        exterior=dataclasses.replace(config.exterior, enabled=False),
    )
    for index in range(5):
        scene = build_scene(off, scene_rng(1, index))
        assert all(s.material.texture is None for s in scene.surfaces)
        assert not any(s.category in ("furniture", "exterior") for s in scene.surfaces)


def test_close_range_cameras_still_see_glass(config):
    camera = dataclasses.replace(config.camera, distance_to_glass_m=Range(0.07, 0.3))
    near = dataclasses.replace(config, camera=camera)
    for index in range(10):
        scene = build_scene(near, scene_rng(2, index))
        assert pane_hits(scene).mean() > 0.01
        if not scene.info["camera_fallback"]:
            assert 0.07 <= scene.info["distance_to_glass_m"] <= 0.3


def test_configured_sticker_shape_and_gap_reach_the_scene():
    config = load_family(DEFAULT, ["panes.sticker_probability=1", "panes.sticker_size_m=0.1",
                                   "panes.sticker_aspect=2.5", "panes.sticker_offset_m=0.004"])
    decals = 0
    for index in range(3):
        scene = build_scene(config, scene_rng(4, index))
        for decal in (s for s in scene.surfaces if s.category == "decal"):
            rect = decal.shape
            assert (rect.half_u, rect.half_v) == pytest.approx((0.05, 0.125))
            gaps = [abs((rect.center - p.rect.center) @ p.rect.normal) - p.thickness / 2 for p in scene.panes
                    if abs(abs(rect.normal @ p.rect.normal) - 1.0) < 1e-9]
            assert any(gap == pytest.approx(0.004) for gap in gaps)
            decals += 1
    assert decals


def test_a_configured_range_out_of_its_bounds_is_a_one_line_error_naming_the_key():
    with pytest.raises(UserError) as caught:
        load_family(DEFAULT, ["panes.sticker_aspect=[0.4, 30]"])
    message = str(caught.value)
    assert "panes.sticker_aspect" in message and "30" in message and "\n" not in message


def test_split_wall_covers_the_wall_minus_openings_exactly():
    openings = [(1.0, 2.0, 0.8, 2.0), (3.0, 4.5, 0.0, 2.2), (5.0, 6.0, 0.5, 3.0)]
    pieces = split_wall(7.0, 3.0, openings)
    area = sum((s1 - s0) * (y1 - y0) for s0, s1, y0, y1 in pieces)
    assert area == pytest.approx(7.0 * 3.0 - 1.0 * 1.2 - 1.5 * 2.2 - 1.0 * 2.5)
    rng = np.random.default_rng(0)
    points = rng.uniform([0, 0], [7, 3], (4000, 2))
    for s, y in points:  # every point is covered by exactly one piece or one opening
        covering = sum(s0 <= s < s1 and y0 <= y < y1 for s0, s1, y0, y1 in pieces + openings)
        assert covering == 1


def test_mix_draws_members_by_weight(tmp_path):
    small = tmp_path / "small.yaml"
    small.write_text("family: small\nroom:\n  width_m: 4\n  depth_m: 4\n")
    mix = tmp_path / "mix.yaml"
    mix.write_text(f"family: blend\nbuilder: mix\nmix:\n  - {{file: small.yaml, weight: 3}}\n"
                   f"  - {{file: {DEFAULT}, weight: 1}}\n")
    config = load_family(mix)
    families = [build_scene(config, scene_rng(0, i)).family for i in range(24)]
    assert set(families) == {"small", "default"}
    assert families.count("small") > families.count("default")
    again = [build_scene(config, scene_rng(0, i)).family for i in range(24)]
    assert again == families


def test_furniture_stays_in_the_room_and_out_of_the_glass(scenes):
    for scene in scenes[:30]:
        lo, hi = room_bounds(scene)
        boxes = [s.shape for s in scene.surfaces if s.category == "furniture"]
        for box in boxes:
            signs = np.array(np.meshgrid([-1, 1], [-1, 1], [-1, 1])).reshape(3, -1).T
            corners = box.center + (signs * box.half_extents) @ box.rotation.T
            assert np.all(corners > lo) and np.all(corners < hi)
        solids = boxes + [s.shape for s in scene.surfaces if s.category == "frame"]
        for pane in scene.panes:
            grid = np.linspace(-1, 1, 11)
            u, v = np.meshgrid(grid, grid)
            points = (pane.rect.center + (u.ravel() * pane.rect.half_u)[:, None] * pane.rect.axis_u
                      + (v.ravel() * pane.rect.half_v)[:, None] * pane.rect.axis_v)
            for box in solids:
                local = (points - box.center) @ box.rotation
                inside = np.all(np.abs(local) < box.half_extents - 1e-7, axis=1)
                assert not inside.any(), f"pane {pane.id} passes through a box"


def test_configured_furniture_ranges_reach_the_scene():
    changes = ["furniture.kinds=table", "furniture.count=6", "furniture.table_width_m=1.37",
               "furniture.table_height_m=[0.9, 0.9]"]
    config = load_family(DEFAULT, changes)
    tops = [s.shape for index in range(4) for s in build_scene(config, scene_rng(3, index)).surfaces
            if s.category == "furniture" and s.name.endswith("_top")]
    assert len(tops) >= 4
    assert all(top.half_extents[0] == pytest.approx(1.37 / 2) for top in tops)
    assert all(top.center[1] + top.half_extents[1] == pytest.approx(0.9) for top in tops)
    # Fields added later count in a run's identity only where they differ from their defaults.
    assert "table_width_m" in config_identity(config)["furniture"]
    assert "table_width_m" not in config_identity(load_family(DEFAULT))["furniture"]


@pytest.mark.parametrize("change, key", [("furniture.table_width_m=[0.1, 1.0]", "furniture.table_width_m"),
                                         ("furniture.wall_probability=1.5", "furniture.wall_probability"),
                                         ("furniture.free_headings_deg=[]", "free_headings_deg")])
def test_furniture_fields_out_of_bounds_are_one_line_errors(change, key):
    with pytest.raises(UserError) as caught:
        load_family(DEFAULT, [change])
    message = str(caught.value)
    assert key in message and "\n" not in message


def test_scene_info_is_plain_json(scenes):
    import json

    for scene in scenes[:10]:
        text = json.dumps(scene.info, allow_nan=False)
        assert json.loads(text) == scene.info
        for key in ("camera_height_mode", "num_panes", "lighting", "room_size_m", "num_furniture"):
            assert key in scene.info


def test_fallback_view_when_no_draw_is_accepted(config):
    camera = dataclasses.replace(config.camera, min_glass_fraction=1.0, max_attempts=3)
    impossible = dataclasses.replace(config, camera=camera)
    fallbacks = 0
    for index in range(8):
        scene = build_scene(impossible, scene_rng(4, index))
        if not scene.info["camera_fallback"]:
            # Not quite impossible: a camera right behind a partition sees nothing but glass.
            assert (compute_labels(scene, WIDTH, HEIGHT).instances > 0).all()
            continue
        fallbacks += 1
        lo, hi = room_bounds(scene)
        assert np.all(scene.camera.origin > lo) and np.all(scene.camera.origin < hi)
        assert pane_hits(scene).mean() > 0.05
        for surface in scene.surfaces:
            if surface.category == "furniture":
                box = surface.shape
                local = box.rotation.T @ (scene.camera.origin - box.center)
                assert np.any(np.abs(local) > box.half_extents)
    assert fallbacks >= 6


def test_image_fraction_agrees_with_counting_pixel_rays(scenes):
    """The builder's polygon clipping against the pixel-ray count of each pane (no occlusion)."""
    from synthglass.scene.viewpoint import image_fraction

    width, height = 160, 128
    for scene in scenes[:10]:
        world_to_camera = scene.camera.world_to_camera()
        K = scene.camera.intrinsics(width, height)
        rotation, origin = world_to_camera[:3, :3], scene.camera.origin
        rays = geometry.pixel_rays(K, width, height) @ rotation
        for pane in scene.panes:
            rect = pane.rect
            with np.errstate(divide="ignore", invalid="ignore"):
                t = ((rect.center - origin) @ rect.normal) / (rays @ rect.normal)
            local = origin + t[..., None] * rays - rect.center
            u, v = np.abs(local @ rect.axis_u), np.abs(local @ rect.axis_v)
            inside = (u <= rect.half_u) & (v <= rect.half_v)
            counted = float((inside & (t > 0)).mean())
            clipped = image_fraction(rect.corners(), world_to_camera, K, width, height)
            # Pixels along the outline may fall either way: half an image perimeter's worth at most.
            assert abs(counted - clipped) <= (width + height) / (width * height), (counted, clipped)


def segment_hits_box(start, end, box: Box) -> bool:
    """Whether the segment start->end passes through `box`: the slab test, one axis at a time."""
    local_start = box.rotation.T @ (np.asarray(start, dtype=np.float64) - box.center)
    local_dir = box.rotation.T @ (np.asarray(end, dtype=np.float64) - np.asarray(start, dtype=np.float64))
    t_min, t_max = 0.0, 1.0
    for axis in range(3):
        if abs(local_dir[axis]) < 1e-15:
            if abs(local_start[axis]) > box.half_extents[axis]:
                return False
            continue
        t0 = (-box.half_extents[axis] - local_start[axis]) / local_dir[axis]
        t1 = (box.half_extents[axis] - local_start[axis]) / local_dir[axis]
        t_min = max(t_min, min(t0, t1))
        t_max = min(t_max, max(t0, t1))
        if t_min > t_max:
            return False
    return True


def test_vectorised_visibility_helpers_agree_with_the_scalar_ones(scenes):
    """BoxArray and the builders' batched rect sets (their fast paths) against a per-box slab test,
    sampling's per-box point test and the labels' rect sets."""
    from synthglass.scene.raycast import RectSet, intersect_rays
    from synthglass.scene.sampling import BoxArray, point_in_box
    from synthglass.scene.visibility import nearest_hits

    rng = np.random.default_rng(0)
    scene = scenes[0]
    boxes = [s.shape for s in scene.surfaces if isinstance(s.shape, Box)]
    array = BoxArray.of(boxes)
    lo, hi = room_bounds(scene)
    for _ in range(200):
        a, b = rng.uniform(lo, hi), rng.uniform(lo, hi)
        assert np.array_equal(array.crossed_by(a, b), [segment_hits_box(a, b, box) for box in boxes])
        assert np.array_equal(array.contain(a, 0.05), [point_in_box(a, box, 0.05) for box in boxes])
    shapes = [s.shape for s in scene.surfaces]
    origins = rng.uniform(lo, hi, (300, 3))
    directions = rng.normal(size=(300, 3))
    batched = RectSet.batched(shapes)
    t, index = nearest_hits(batched, origins, directions)
    expected = intersect_rays(RectSet.from_shapes(shapes), origins, directions, t_min=1e-6)
    assert np.allclose(t[np.isfinite(t)], expected.t[np.isfinite(t)], rtol=1e-9, atol=1e-9)
    assert np.array_equal(np.isfinite(t), np.isfinite(expected.t))
    hit = index >= 0
    assert np.array_equal(batched.primitive[index[hit]], expected.primitive[hit])
    assert np.array_equal(batched.face[index[hit]], expected.face[hit])


def test_builders_group_panes_into_planes_as_the_labels_do(scenes):
    """The builders' plane grouping (the camera's multi-plane test, from the camera's origin) against
    the labels' plane ids."""
    from synthglass.scene.visibility import plane_indices

    for scene in scenes[:10]:
        indices = plane_indices(scene.panes, scene.camera.origin)
        plane_ids = [entry["plane_id"] for entry in compute_labels(scene, WIDTH, HEIGHT).planes]
        pairs = set(zip(indices.tolist(), plane_ids))
        assert len(pairs) == len(set(indices.tolist())) == len(set(plane_ids))
        assert scene.info["num_planes"] == len(set(plane_ids))
