"""Scene families: each builds and renders, shows its hard case, and every randomisation knob, when
off, removes its effect. Expected values come from geometry and the family files, not the builders."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from synthglass.cli import main
from synthglass.family_config import KNOBS, Choice, IntRange, Range, load_family, with_knob_off
from synthglass.labels.compute import compute_labels
from synthglass.render.sensor import sensor_active
from synthglass.scene import AreaLight, SkyLight, SunLight, build_scene, scene_rng
from synthglass.scene.raycast import RectSet, cast_pixel_rays
from synthglass.scene.materials import NEUTRAL_GREYS
from tests.test_scene import coplanar_overlaps, flatten, same

SCENES = Path(__file__).resolve().parents[1] / "synthglass" / "families"
FAMILIES = sorted(p.stem for p in SCENES.glob("*.yaml") if p.stem != "mix")
WIDTH, HEIGHT = 80, 64
SEEDS = range(3)


@pytest.fixture(scope="module")
def configs():
    return {name: load_family(SCENES / f"{name}.yaml") for name in FAMILIES}


@pytest.fixture(scope="module")
def scenes(configs):
    return {name: [build_scene(configs[name], scene_rng(21, i)) for i in SEEDS] for name in FAMILIES}


def world_plane(pane) -> tuple[np.ndarray, float]:
    """A pane's mid-plane (unit normal with a positive first non-zero component, offset n . x)."""
    normal = pane.rect.normal
    normal = normal if next(c for c in normal if abs(c) > 1e-9) > 0 else -normal
    return normal, float(normal @ pane.rect.center)


def panes_crossed(scene, width=WIDTH, height=HEIGHT) -> np.ndarray:
    """(H, W) number of panes each pixel-centre ray crosses before the first opaque surface, by the
    project's exact ray caster (each pane cast alone)."""
    world_to_camera = scene.camera.world_to_camera()
    K = scene.camera.intrinsics(width, height)
    surfaces = RectSet.from_shapes([s.shape for s in scene.surfaces]).transformed(world_to_camera)
    opaque = cast_pixel_rays(surfaces, K, width, height).t
    count = np.zeros((height, width), dtype=np.int64)
    for pane in scene.panes:
        shape = pane.rect if pane.thickness == 0 else pane.box()
        t = cast_pixel_rays(RectSet.from_shapes([shape]).transformed(world_to_camera), K, width, height).t
        count += t < opaque
    return count


# ----------------------------------------------------------------------------- every family


@pytest.mark.parametrize("name", FAMILIES)
def test_family_builds_deterministically_with_glass_in_view(configs, scenes, name):
    for scene in scenes[name]:
        assert scene.family == name
        assert [p.id for p in scene.panes] == list(range(1, len(scene.panes) + 1))
        labels = compute_labels(scene, WIDTH, HEIGHT)
        assert (labels.instances > 0).mean() > 0.01, scene.info
        assert np.isfinite(scene.exposure_ev) and -12 <= scene.exposure_ev <= 12
        assert not scene.info["camera_fallback"]
    assert coplanar_overlaps(scenes[name][0]) == []
    again = list(flatten(build_scene(configs[name], scene_rng(21, 0))))
    first = list(flatten(scenes[name][0]))
    assert [path for path, _ in again] == [path for path, _ in first]
    assert all(same(a, b) for (_, a), (_, b) in zip(first, again))


@pytest.mark.parametrize("name", FAMILIES)
def test_family_renders_a_tiny_sample(mitsuba_variant, scenes, name):
    from synthglass.render.mitsuba import render_scene

    scene = scenes[name][0]
    rendered = render_scene(scene, WIDTH, HEIGHT, 2, 6, seed=1)
    labels = compute_labels(scene, WIDTH, HEIGHT)
    assert rendered["rgb"].shape == (HEIGHT, WIDTH, 3)
    assert (labels.instances > 0).sum() > 0.01 * WIDTH * HEIGHT
    # Neither black nor blown out (the exposure meter at work): a median grey level in between.
    median = float(np.median(rendered["rgb"]))
    assert 4 <= median <= 250, (name, median, scene.lighting)


def test_the_mix_covers_the_real_datasets_range(configs):
    mix = load_family(SCENES / "mix.yaml")
    # Every member is a packaged family; which families the mix holds, and their weights, is the
    # mix file's choice (a new family enters the mix by a line there, not by being packaged).
    assert {member.config.family for member in mix.mix} <= set(FAMILIES)
    weights = np.array([m.weight for m in mix.mix])
    night = np.array([m.config.lighting.mode.to_yaml().get("night", 0.0)
                      / sum(m.config.lighting.mode.to_yaml().values()) for m in mix.mix])
    assert 0.35 <= float(weights @ night / weights.sum()) <= 0.45  # the real dataset: 21 of 50 at night
    lows = [m.config.camera.distance_to_glass_m.lo for m in mix.mix]
    assert min(lows) <= 0.07 + 1e-9  # the real dataset's closest glass is 0.07 m away


def visible_planes(scene, width=WIDTH, height=HEIGHT) -> int:
    """Planes per image as `synthglass stats` counts them: plane ids of panes with visible pixels."""
    labels = compute_labels(scene, width, height)
    return len({entry["plane_id"] for entry in labels.planes if entry["pixels"] > 0})


def test_the_mix_shows_one_to_many_planes_per_image():
    mix = load_family(SCENES / "mix.yaml")
    counts = [visible_planes(build_scene(mix, scene_rng(11, i))) for i in range(30)]
    # The real dataset: 1 to 10 planes per image; single-plane views must not dominate.
    assert min(counts) >= 1
    assert counts.count(1) <= 0.5 * len(counts)
    assert max(counts) >= 6


def test_multi_plane_views_show_the_planes_they_demand(configs):
    config = configs["meeting_room"]
    camera = dataclasses.replace(config.camera, multi_plane_probability=1.0, multi_plane_min=IntRange(3, 3))
    demanding = dataclasses.replace(config, camera=camera)
    demanded = 0
    for index in range(6):
        scene = build_scene(demanding, scene_rng(21, index))
        wanted, seen = scene.info["camera_planes_wanted"], scene.info["camera_planes_seen"]
        assert 1 <= wanted <= 3 and (scene.info["camera_fallback"] or seen >= wanted)
        if wanted >= 2:
            demanded += 1
            assert visible_planes(scene, 160, 128) >= wanted, scene.info
    assert demanded >= 4
    # A scene with one plane is never asked for two.
    single = dataclasses.replace(configs["default"], camera=camera,
                                 panes=dataclasses.replace(configs["default"].panes, count=IntRange(1, 1)))
    for index in range(3):
        assert build_scene(single, scene_rng(21, index)).info["camera_planes_wanted"] == 1


def test_planes_demanded_fall_from_the_wanted_count_to_two_then_one():
    from synthglass.scene.viewpoint import _planes_demanded

    demands = [_planes_demanded(4, attempt, 30) for attempt in range(1, 36)]
    assert demands[0] == 4 and demands[29] == 2 and demands[30:] == [1] * 5
    assert all(a >= b for a, b in zip(demands, demands[1:])) and set(demands) == {4, 3, 2, 1}
    assert [_planes_demanded(1, attempt, 30) for attempt in (1, 30)] == [1, 1]


# ----------------------------------------------------------------------------- the hard cases


def test_curtain_wall_facets_are_distinct_planes_a_few_degrees_apart(configs, scenes):
    spec = configs["curtain_wall"].curtain_wall
    for scene in scenes["curtain_wall"]:
        facets = [e for e in scene.info["elements"] if e["kind"] == "curtain_wall"]
        panes = {p.id: p for p in scene.panes}
        normals = [panes[facet["panes"][0]].rect.normal for facet in facets]
        labels = compute_labels(scene, WIDTH, HEIGHT)
        plane_of = {entry["id"]: entry["plane_id"] for entry in labels.planes}
        for a, b, fa, fb in zip(normals[:-1], normals[1:], facets[:-1], facets[1:]):
            angle = np.degrees(np.arccos(np.clip(a @ b, -1.0, 1.0)))
            assert 0.5 <= angle <= spec.facet_angle_deg.hi + 1e-6, angle
            assert plane_of[fa["panes"][0]] != plane_of[fb["panes"][0]]
        for facet in facets:  # rows of one facet share its plane
            assert len({plane_of[i] for i in facet["panes"]}) == 1


def test_glass_behind_glass_families_have_rays_crossing_two_panes(scenes):
    for scene in scenes["layered"]:
        crossed = panes_crossed(scene)
        assert (crossed >= 2).mean() >= 0.01, scene.info


def test_skylights_are_horizontal_or_shallow_and_give_the_pole_case(configs, scenes):
    pitch = configs["skylight"].skylight.lantern_pitch_deg.hi
    for scene in scenes["skylight"]:
        skylights = [p for p in scene.panes if p.kind == "skylight"]
        assert skylights
        assert all(abs(p.rect.normal[1]) >= np.cos(np.radians(pitch)) - 1e-9 for p in skylights)
        assert all(p.rect.normal[1] < 0 for p in skylights)  # they face down, at the camera below
    # A level camera under a flat skylight sees its plane at theta1 = +-pi/2 (the pole case).
    config = configs["skylight"]
    # Far off to the side (oblique 70-75 deg), so that the skylight shows at the top of the image.
    level = dataclasses.replace(config.camera, pitch_handheld_deg=Range(0.0, 0.0), pitch_robot_deg=Range(0.0,
                                                                                                         0.0),
                                roll_deg=Range(0.0, 0.0), yaw_jitter_deg=Range(0.0, 0.0),
                                oblique_angle_deg=Range(70.0, 75.0), min_glass_fraction=0.005)
    flat = dataclasses.replace(config, skylight=dataclasses.replace(config.skylight,
                                                                    kind=Choice.of(grid=1.0)),
                               camera=level, panes=dataclasses.replace(config.panes, count=IntRange(1, 1)))
    poles = []
    for index in range(6):
        scene = build_scene(flat, scene_rng(4, index))
        if scene.info["camera_fallback"]:  # the fallback looks straight at the glass, not level
            continue
        labels = compute_labels(scene, WIDTH, HEIGHT)
        poles += [entry for entry in labels.planes if entry["kind"] == "skylight" and entry["pixels"] > 0]
    assert poles and all(abs(abs(entry["theta"][0]) - np.pi / 2) < 1e-6 for entry in poles)


def test_stair_balustrades_lean_outwards(configs, scenes):
    stair = configs["stair"].stair
    least = np.sin(np.radians(stair.tilt_deg.lo)) * np.cos(np.radians(stair.incline_deg.hi))
    for scene in scenes["stair"]:
        inclined = [p for p in scene.panes if p.kind == "balustrade" and abs(p.rect.axis_u[1]) > 0.1]
        assert inclined
        for pane in inclined:
            assert least - 1e-9 <= abs(pane.rect.normal[1]) < 0.5  # tilted, yet wall-like


def test_atrium_balustrades_above_one_edge_share_a_plane(configs):
    checked = 0
    for index in range(12):
        scene = build_scene(configs["atrium"], scene_rng(8, index))
        if scene.info["levels"] < 3:
            continue
        planes = {}
        for element in scene.info["elements"]:
            if element["kind"] == "balustrade":
                edge = element["wall"].rsplit("_", 1)[1]
                normal, offset = world_plane(scene.panes[element["panes"][0] - 1])
                planes.setdefault(edge, set()).add(tuple(np.round(np.append(normal, offset), 9)))
        assert len(planes) == 4 and all(len(plane) == 1 for plane in planes.values())
        checked += 1
        if checked == 2:
            break
    assert checked == 2


def test_meeting_rooms_have_glass_walls_at_right_angles(scenes):
    found = 0
    for scene in scenes["meeting_room"]:
        normals = [p.rect.normal for p in scene.panes if p.kind in ("partition", "door")]
        found += any(abs(a @ b) < 1e-9 for a in normals for b in normals)
    assert found >= 2


def test_corridor_glass_runs_along_the_corridor(scenes):
    for scene in scenes["corridor"]:
        sides = [p for p in scene.panes if p.kind in ("partition", "door") and abs(p.rect.normal[0]) > 0.99]
        assert sides  # planes x = const: parallel to the corridor's axis (+z)


def test_corridor_niches_stand_back_from_the_wall_line_on_their_own_planes(configs):
    config = configs["corridor"]
    spec = dataclasses.replace(config.corridor, setback_probability=1.0)
    config = dataclasses.replace(config, corridor=spec)
    for index in range(3):
        scene = build_scene(config, scene_rng(21, index))
        width = scene.info["corridor_size_m"][0]
        fronts = [p for p in scene.panes if p.kind in ("partition", "door") and abs(p.rect.normal[0]) > 0.99]
        assert fronts
        for pane in fronts:
            x = pane.rect.center[0]
            back = -x if x < width / 2 else x - width  # behind the wall line x = 0 or x = width
            assert spec.setback_m.lo - 1e-9 <= back <= spec.setback_m.hi + 1e-9, (x, width)
        labels = compute_labels(scene, WIDTH, HEIGHT)
        plane_of = {entry["id"]: entry["plane_id"] for entry in labels.planes}
        # Fronts at different setbacks never share a plane id.
        by_plane = {}
        for pane in fronts:
            by_plane.setdefault(plane_of[pane.id], set()).add(round(float(pane.rect.center[0]), 9))
        assert all(len(xs) == 1 for xs in by_plane.values())


def test_shopfront_cameras_stand_outside_and_inside(configs):
    config = configs["shopfront"]
    environments = {build_scene(config, scene_rng(9, i)).environment for i in range(8)}
    assert environments == {"indoor", "outdoor"}


# ----------------------------------------------------------------------------- knobs


@pytest.mark.parametrize("name", ["default", "shopfront", "atrium", "layered"])
def test_every_knob_off_removes_its_effect(configs, scenes, name):
    config, reference = configs[name], scenes[name][0]
    for knob in KNOBS:
        off = with_knob_off(config, knob)
        scene = build_scene(off, scene_rng(21, 0))
        if knob == "materials":
            greys = {value for value in NEUTRAL_GREYS.values()}
            assert all(s.material.texture is None for s in scene.surfaces)
            assert all(s.material.kind == "diffuse" and len(set(s.material.base_color)) == 1
                       and s.material.base_color[0] in greys for s in scene.surfaces)
        elif knob == "exterior":
            assert not any(s.category == "exterior" for s in scene.surfaces)
            assert all(light.image is None for light in scene.lights if isinstance(light, SkyLight))
        elif knob == "distractors":
            assert not any(s.category == "furniture" for s in scene.surfaces)
        elif knob == "lighting":
            assert scene.lighting == "day"
            sun = next(light for light in scene.lights if isinstance(light, SunLight))
            assert np.degrees(np.arcsin(-sun.direction[1])) == pytest.approx(45.0)
            lamps = [light for light in scene.lights if isinstance(light, AreaLight)]
            luminance = [float(np.dot(light.radiance, [0.2126, 0.7152, 0.0722])) for light in lamps]
            assert lamps and luminance == pytest.approx([10.0] * len(lamps))
        elif knob == "sensor":
            assert not sensor_active(off.sensor)
        if knob in ("materials", "lighting", "exterior", "sensor"):
            # The same geometry and camera: each knob draws from its own stream.
            centers = [p.rect.center.tolist() for p in scene.panes]
            assert centers == [p.rect.center.tolist() for p in reference.panes]
            assert np.array_equal(scene.camera.origin, reference.camera.origin)


def test_camera_knob_off_fixes_the_pose_at_the_ranges_midpoints(configs):
    config = configs["default"]
    off = with_knob_off(config, "camera")
    camera = config.camera
    poses = set()
    for index in range(6):
        info = build_scene(off, scene_rng(3, index)).info
        if info["camera_fallback"]:
            continue
        assert info["camera_height_mode"] == "handheld"
        height, pitch = camera.height_handheld_m, camera.pitch_handheld_deg
        assert info["camera_height_m"] == pytest.approx((height.lo + height.hi) / 2)
        assert info["camera_pitch_deg"] == pytest.approx((pitch.lo + pitch.hi) / 2)
        assert info["camera_roll_deg"] == pytest.approx(0.0)
        assert info["oblique_angle_deg"] == pytest.approx(0.0)
        assert info["camera_planes_wanted"] == 1  # square on: no turn towards a second plane
        poses.add(round(info["distance_to_glass_m"], 9))
    assert poses == {round((camera.distance_to_glass_m.lo + camera.distance_to_glass_m.hi) / 2, 9)}


@pytest.mark.parametrize("name", ["default", "shopfront"])
@pytest.mark.parametrize("knob", ["materials", "lighting", "exterior"])
def test_a_knob_off_draws_none_of_its_sections_ranges(configs, name, knob):
    """Fixing every range of the knob's section at its top changes nothing while the knob is off."""
    off = with_knob_off(configs[name], knob)
    section = getattr(off, knob)
    fixed = {}
    for field in dataclasses.fields(section):
        value = getattr(section, field.name)
        # The ground's height is still drawn and recorded (info), but with no ground nothing shows it.
        if isinstance(value, (Range, IntRange)) and field.name != "ground_below_floor_m":
            fixed[field.name] = type(value)(value.hi, value.hi)
    changed = dataclasses.replace(off, **{knob: dataclasses.replace(section, **fixed)})
    for index in range(2):
        first = list(flatten(build_scene(off, scene_rng(8, index))))
        second = list(flatten(build_scene(changed, scene_rng(8, index))))
        assert [path for path, _ in first] == [path for path, _ in second]
        assert [path for (path, a), (_, b) in zip(first, second) if not same(a, b)] == []


def test_lighting_knob_off_lights_every_upper_storey_room_of_a_shopfront(configs):
    config = configs["shopfront"]
    config = dataclasses.replace(config, shopfront=dataclasses.replace(config.shopfront,
                                                                       storeys_above=IntRange(2, 2)))

    def lamps(config, probability):
        config = dataclasses.replace(config, shopfront=dataclasses.replace(
            config.shopfront, lit_flat_probability=probability))
        return sum(isinstance(light, AreaLight) for light in build_scene(config, scene_rng(6, 0)).lights)

    night = dataclasses.replace(config, lighting=dataclasses.replace(config.lighting,
                                                                     mode=Choice.of(night=1.0)))
    assert lamps(night, 0.0) < lamps(night, 1.0)
    off = with_knob_off(config, "lighting")
    assert lamps(off, 0.0) == lamps(off, 0.5) == lamps(off, 1.0)


def test_configured_street_sizes_reach_the_shopfront(configs):
    config = configs["shopfront"]
    exterior = dataclasses.replace(config.exterior, street_lamp_height_m=Range(5.0, 5.0),
                                   opposite_building_height_m=Range(12.0, 12.0),
                                   opposite_building_depth_m=Range(10.0, 10.0))
    shopfront = dataclasses.replace(config.shopfront, far_sidewalk_m=Range(3.0, 3.0))
    fixed = dataclasses.replace(config, exterior=exterior, shopfront=shopfront)
    for index in range(3):
        scene = build_scene(fixed, scene_rng(2, index))
        shapes = {s.name: s.shape for s in scene.surfaces}
        posts = [box for name, box in shapes.items() if name.startswith("lamp_post") and name.endswith("_0")]
        opposite = [box for name, box in shapes.items() if name.startswith("opposite")]
        assert posts and all(box.center[1] + box.half_extents[1] == pytest.approx(5.0) for box in posts)
        assert opposite and all(box.center[1] + box.half_extents[1] == pytest.approx(12.0)
                                and box.half_extents[2] == pytest.approx(5.0) for box in opposite)
        assert shapes["far_kerb"].center[2] == pytest.approx(-scene.info["street_width_m"] + 3.0)


def test_lighting_knob_off_gives_one_lighting_for_every_scene(configs):
    off = with_knob_off(configs["office"], "lighting")
    suns, skies = set(), set()
    for index in range(4):
        scene = build_scene(off, scene_rng(5, index))
        sun = next(light for light in scene.lights if isinstance(light, SunLight))
        suns.add(tuple(np.round(sun.direction, 12)) + tuple(np.round(sun.irradiance, 12)))
        skies.add(next(light for light in scene.lights if isinstance(light, SkyLight)).radiance)
    assert len(suns) == 1 and skies == {(1.0, 1.0, 1.0)}


# ----------------------------------------------------------------------------- pane appearance


def test_frosted_bands_and_stickers_are_labelled_as_conventions_say(configs):
    config = configs["meeting_room"]
    panes = dataclasses.replace(config.panes, frosted_band_probability=1.0, sticker_probability=1.0,
                                sticker_count=IntRange(3, 3))
    config = dataclasses.replace(config, panes=panes)
    decal_pixels = 0
    for index in range(4):
        scene = build_scene(config, scene_rng(2, index))
        labels = compute_labels(scene, 160, 128)
        plane_of = {entry["id"]: entry["plane_id"] for entry in labels.planes}
        frosted = [p for p in scene.panes if p.glass.roughness >= panes.frosted_roughness.lo]
        assert frosted
        for pane in frosted:  # a band is its own pane, in the plane of the clear parts beside it
            mates = [p for p in scene.panes if plane_of[p.id] == plane_of[pane.id] and p is not pane]
            assert any(p.glass.roughness < panes.frosted_roughness.lo for p in mates)
        decals = [s for s in scene.surfaces if s.category == "decal"]
        assert decals
        for decal in decals:  # 1 to 3 mm off a pane's face, over that pane
            gaps = []
            for pane in scene.panes:
                local = decal.shape.center - pane.rect.center
                rect = pane.rect
                if abs(local @ rect.axis_u) < rect.half_u and abs(local @ rect.axis_v) < rect.half_v:
                    gaps.append(abs(local @ pane.rect.normal) - pane.thickness / 2)
            assert any(0.001 - 1e-9 <= gap <= 0.003 + 1e-9 for gap in gaps)
        # Where a sticker is the first surface a ray meets, the pixel is not glass.
        world_to_camera = scene.camera.world_to_camera()
        K = scene.camera.intrinsics(160, 128)
        surfaces = RectSet.from_shapes([s.shape for s in scene.surfaces]).transformed(world_to_camera)
        opaque = cast_pixel_rays(surfaces, K, 160, 128)
        glass_t = np.full((128, 160), np.inf)
        for pane in scene.panes:
            shape = pane.rect if pane.thickness == 0 else pane.box()
            glass_t = np.minimum(glass_t,
                                 cast_pixel_rays(RectSet.from_shapes([shape]).transformed(world_to_camera),
                                                          K, 160, 128).t)
        decal_ids = [i for i, s in enumerate(scene.surfaces) if s.category == "decal"]
        on_decal = np.isin(opaque.primitive, decal_ids) & (opaque.t < glass_t)
        assert np.all(labels.instances[on_decal] == 0)
        decal_pixels += int(on_decal.sum())
    assert decal_pixels > 0


def test_slab_families_use_closed_slabs_only_indoors(configs, scenes):
    for name in ("layered", "atrium", "stair"):
        slabs = [p for scene in scenes[name] for p in scene.panes if p.thickness > 0]
        assert slabs, name
        assert all(0.005 <= p.thickness <= 0.025 for p in slabs)
    for name in ("skylight", "curtain_wall", "shopfront"):  # sunlit glass stays thin
        assert all(p.thickness == 0 for scene in scenes[name] for p in scene.panes)


# ----------------------------------------------------------------------------- configured layouts


def built(name: str, overrides: list[str], count: int = 3) -> list:
    config = load_family(SCENES / f"{name}.yaml", overrides)
    return [build_scene(config, scene_rng(8, index)) for index in range(count)]


def surfaces_named(scene, prefix: str) -> dict:
    return {s.name: s.shape for s in scene.surfaces if s.name.startswith(prefix)}


def test_a_configured_glass_ceiling_margin_reaches_the_well():
    for scene in built("skylight", ["skylight.kind=glass_ceiling", "skylight.glass_ceiling_margin_m=0.8"]):
        width, depth, _ = scene.info["room_size_m"]
        wells = surfaces_named(scene, "well")  # the walls at z0, z1, x0 and x1 of the one opening
        assert [wells[f"well{i}"].center[k] for i, k in ((0, 2), (1, 2), (2, 0), (3, 0))] == pytest.approx(
            [0.8, depth - 0.8, 0.8, width - 0.8])


def test_configured_curtain_wall_transoms_and_facade_reach_the_scene():
    overrides = ["curtain_wall.rows=2", "curtain_wall.transom_height_fraction=0.5",
                 "curtain_wall.facade_above_m=5", "panes.mullion_width_m=0.05"]
    for scene in built("curtain_wall", overrides):
        height = scene.info["room_size_m"][2]
        assert all(rect.half_v == pytest.approx(2.5) for rect in surfaces_named(scene, "facade").values())
        tops = [p.rect.center[1] + p.rect.half_v for p in scene.panes]
        bottoms = [p.rect.center[1] - p.rect.half_v for p in scene.panes]
        assert any(top == pytest.approx(height / 2 - 0.025) for top in tops)
        assert any(bottom == pytest.approx(height / 2 + 0.025) for bottom in bottoms)


def test_a_configured_meeting_room_ceiling_height_reaches_the_boxes():
    overrides = ["room.height_m=3.4", "meeting_room.own_ceiling_probability=1",
                 "meeting_room.own_ceiling_height_m=2.6"]
    ceilings = [rect for scene in built("meeting_room", overrides)
                for name, rect in surfaces_named(scene, "box").items() if name.endswith("_ceiling")]
    assert ceilings and all(rect.center[1] == pytest.approx(2.6) for rect in ceilings)


def test_configured_exhibits_reach_the_display_cases():
    overrides = ["layered.display_cases=1", "layered.exhibits=2", "layered.exhibit_size_m=0.1",
                 "layered.exhibit_height_m=0.2"]
    exhibits = [box for scene in built("layered", overrides, 4)
                for box in surfaces_named(scene, "exhibit").values()]
    assert exhibits and len(exhibits) % 2 == 0
    assert all(box.half_extents == pytest.approx([0.05, 0.1, 0.05]) for box in exhibits)


def test_configured_stair_glass_and_windows_reach_the_scene():
    for scene in built("stair", ["stair.window_probability=0", "stair.balustrade_thickness_m=0.012"]):
        assert {p.kind for p in scene.panes} == {"balustrade"}
        assert all(p.thickness == 0.012 for p in scene.panes)


def test_a_configured_overhead_heading_places_the_camera_under_ceiling_glass():
    overrides = ["camera.aim_extent=0", "camera.oblique_angle_deg=30",
                 "camera.overhead_offset_heading_deg=90", "camera.multi_plane_probability=0",
                 "skylight.kind=glass_ceiling"]
    checked = 0
    for scene in built("skylight", overrides, 6):
        if scene.info["camera_fallback"] or scene.info["target_element"] != "skylight":
            continue
        pane = next(p for p in scene.panes if p.id == scene.info["target_pane_id"])
        offset = scene.camera.origin - pane.rect.center  # towards +x (heading 90), by the oblique angle
        assert offset[2] == pytest.approx(0.0, abs=1e-9)
        assert offset[0] == pytest.approx(-offset[1] * np.tan(np.radians(30.0)))
        checked += 1
    assert checked


# ----------------------------------------------------------------------------- bad files


@pytest.mark.parametrize(
    "text, fragment",
    [
        ("family: f\nbuilder: corridor\ncorridor:\n  lenght_m: 20\n", "corridor.lenght_m"),
        ("family: f\nbuilder: room\nstair:\n  rise_m: 4\n", "stair"),
        ("family: f\nbuilder: curtain_wall\ncurtain_wall:\n  facet_angle_deg: [2, 90]\n",
         "curtain_wall.facet_angle_deg"),
        ("family: f\nrandomize:\n  weather: false\n", "randomize.weather"),
    ],
)
def test_bad_family_files_are_one_line_render_errors(tmp_path, capsys, text, fragment):
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    out = tmp_path / "out"
    status = main(["render", "--n", "1", "--scene", str(path), "--out", str(out), "--width", "32",
                   "--height", "32", "--spp", "1", "--no-progress"])
    err = capsys.readouterr().err
    assert status == 2
    assert "bad.yaml" in err and fragment in err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert not out.exists()


def test_geometry_helpers_agree_with_labels(scenes):
    """The world-frame plane grouping used above matches the labels' camera-frame plane ids."""
    scene = scenes["shopfront"][0]
    labels = compute_labels(scene, WIDTH, HEIGHT)
    ids = {}
    for entry, pane in zip(labels.planes, scene.panes):
        key = tuple(np.round(np.append(*world_plane(pane)), 6))
        ids.setdefault(key, set()).add(entry["plane_id"])
    assert all(len(v) == 1 for v in ids.values())
