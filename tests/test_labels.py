"""Exact labels of a hand-built scene, checked against closed-form answers.

The scene (world frame, y up; the camera at (0, 1.5, 0) looks along +z, so camera x = -world x,
camera y = 1.5 - world y, camera z = world z):
- a floor y = 0 and a back wall z = 6;
- pane 1: a thin sheet at z = 2 with an opaque decal 1 mm in front of it;
- pane 2: a thick slab turned 50 degrees about the vertical, so that one of its edges shows
  (glass too: any face of a slab is);
- panes 3 and 4: two thin sheets in the plane z = 4.5 (coplanar, one plane id);
- pane 5: a sheet behind the camera (listed, 0 pixels).
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from synthglass import geometry
from synthglass.labels.centerness import centerness_map
from synthglass.labels.compute import compute_labels
from synthglass.scene.types import Camera, Material, Pane, Rect, Scene, Surface

WIDTH, HEIGHT, FOV_X = 80, 64, 60.0
CAMERA_HEIGHT = 1.5
WALL_Z = 6.0
SLAB_ANGLE = math.radians(50.0)
SLAB_CENTER = np.array([-1.0, 1.4, 3.0])
SLAB_THICKNESS = 0.2
SLAB_HALF = 0.5
X, Y, Z = np.eye(3)


def build_scene() -> Scene:
    camera = Camera(origin=[0, CAMERA_HEIGHT, 0], target=[0, CAMERA_HEIGHT, 1], up=[0, 1, 0], fov_x_deg=FOV_X)
    surfaces = [
        Surface("floor", Rect([0, 0, 4], X, -Z, 6, 6), Material()),
        Surface("wall", Rect([0, 2, WALL_Z], X, Y, 8, 4), Material()),
        Surface("sticker", Rect([0.9, 1.6, 2 - 0.001], X, Y, 0.1, 0.1), Material(), category="decal"),
    ]
    slab_u = np.array([math.cos(SLAB_ANGLE), 0, math.sin(SLAB_ANGLE)])
    panes = [
        Pane(1, "window", Rect([0.9, 1.6, 2], X, Y, 0.4, 0.35)),
        Pane(2, "partition", Rect(SLAB_CENTER, slab_u, Y, SLAB_HALF, SLAB_HALF), thickness=SLAB_THICKNESS),
        Pane(3, "window", Rect([-0.3, 2.6, 4.5], X, Y, 0.3, 0.3)),
        Pane(4, "window", Rect([0.5, 2.6, 4.5], Y, X, 0.3, 0.3)),  # normal -z, opposite to pane 3
        Pane(5, "window", Rect([0, 1.5, -2], X, Y, 0.5, 0.5)),
    ]
    return Scene(family="test", camera=camera, panes=panes, surfaces=surfaces, lights=[])


@pytest.fixture(scope="module")
def labels():
    return compute_labels(build_scene(), WIDTH, HEIGHT)


@pytest.fixture(scope="module")
def rays():
    """Camera-frame pixel rays r = K^-1 [u, v, 1], r_z = 1, with K from the conventions."""
    return geometry.pixel_rays(geometry.intrinsics_from_fov(WIDTH, HEIGHT, FOV_X), WIDTH, HEIGHT)


def hits_axis_aligned_rect(rays, z, center_x, center_y, half_x, half_y):
    """Camera-frame pixel rays meeting the rect |x - cx| <= hx, |y - cy| <= hy in the plane z."""
    return (np.abs(rays[..., 0] * z - center_x) <= half_x) & (np.abs(rays[..., 1] * z - center_y) <= half_y)


def slab_entry(rays):
    """Which slab face each pixel ray enters through (slab method on the oriented box), from the
    box's own description: -1 = missed, 0/1 = an edge (local x, y), 2 = a broad face. Also a mask
    of rays whose entry is a near-tie between two faces (excluded from exact checks), and the
    entry's z-depth (the ray parameter: r_z = 1)."""
    # World-frame rays: origin (0, 1.5, 0), direction (-r_x, -r_y, r_z).
    directions = rays * np.array([-1.0, -1.0, 1.0])
    cos, sin = math.cos(SLAB_ANGLE), math.sin(SLAB_ANGLE)
    axes = np.array([[cos, 0, sin], [0, 1, 0], [-sin, 0, cos]])  # rows: local u, v, normal
    half = np.array([SLAB_HALF, SLAB_HALF, SLAB_THICKNESS / 2])
    origin_local = axes @ (np.array([0, CAMERA_HEIGHT, 0]) - SLAB_CENTER)
    direction_local = directions @ axes.T
    with np.errstate(divide="ignore"):
        t1 = (-half - origin_local) / direction_local
        t2 = (half - origin_local) / direction_local
    t_near, t_far = np.minimum(t1, t2), np.maximum(t1, t2)
    entry = np.argmax(t_near, axis=-1)
    ordered = np.sort(t_near, axis=-1)
    hit = (ordered[..., 2] <= t_far.min(axis=-1)) & (ordered[..., 2] > 0)
    tie = np.abs(ordered[..., 2] - ordered[..., 1]) < 1e-9
    tie |= np.abs(ordered[..., 2] - t_far.min(axis=-1)) < 1e-9
    return np.where(hit, entry, -1), tie, ordered[..., 2]


def expected_planes():
    """Canonical camera-frame planes (n, d) of each pane, derived by hand."""
    facing = (np.array([0.0, 0.0, -1.0]), None)
    # The slab's world normal (-sin a, 0, cos a) points away from the camera, so its labelled face
    # is the one at centre - normal * thickness / 2; in the camera frame n = (sin a, 0, cos a),
    # flipped to n_z <= 0.
    world_normal = np.array([-math.sin(SLAB_ANGLE), 0, math.cos(SLAB_ANGLE)])
    face_point = SLAB_CENTER - world_normal * SLAB_THICKNESS / 2
    face_point_camera = np.array([-face_point[0], CAMERA_HEIGHT - face_point[1], face_point[2]])
    slab_normal = -np.array([math.sin(SLAB_ANGLE), 0, math.cos(SLAB_ANGLE)])
    return {
        1: (facing[0], 2.0),
        2: (slab_normal, float(-slab_normal @ face_point_camera)),
        3: (facing[0], 4.5),
        4: (facing[0], 4.5),
        5: (facing[0], -2.0),
    }


def test_arrays_have_the_documented_types(labels):
    for name in ("instances", "plane_ids"):
        assert getattr(labels, name).dtype == np.uint16 and getattr(labels, name).shape == (HEIGHT, WIDTH)
    for name in ("glass_depth", "scene_depth", "centerness"):
        assert getattr(labels, name).dtype == np.float32 and getattr(labels, name).shape == (HEIGHT, WIDTH)
    np.testing.assert_array_equal(labels.K, geometry.intrinsics_from_fov(WIDTH, HEIGHT, FOV_X))
    np.testing.assert_array_equal(labels.world_to_camera, build_scene().camera.world_to_camera())


def test_thin_pane_footprint_and_decal(labels, rays):
    pane = hits_axis_aligned_rect(rays, 2.0, -0.9, -0.1, 0.4, 0.35)
    decal = hits_axis_aligned_rect(rays, 1.999, -0.9, -0.1, 0.1, 0.1)
    assert decal.sum() >= 4 and (pane & ~decal).sum() > 50
    assert np.all(labels.instances[decal] == 0)
    assert np.array_equal(labels.instances == 1, pane & ~decal)


def test_glass_depth_is_the_plane_depth_of_each_pane(labels, rays):
    planes = expected_planes()
    glass = labels.instances > 0
    assert np.all(labels.glass_depth[~glass] == 0)
    labelled = labels.glass_depth > 0
    for pane_id, (normal, offset) in planes.items():
        mask = (labels.instances == pane_id) & labelled
        expected = -offset / (rays[mask] @ normal)
        np.testing.assert_allclose(labels.glass_depth[mask], expected, rtol=1e-6)
    # Only a slab's edge, seen grazing, is glass without a depth label.
    assert np.all(labels.instances[glass & ~labelled] == 2)


def test_planes_are_canonical_and_match_the_hand_derived_ones(labels):
    planes = expected_planes()
    assert [p["id"] for p in labels.planes] == [1, 2, 3, 4, 5]
    for plane in labels.planes:
        normal = np.array(plane["normal"])
        assert normal[2] <= 0 and np.linalg.norm(normal) == pytest.approx(1.0, abs=1e-12)
        expected_normal, expected_offset = planes[plane["id"]]
        np.testing.assert_allclose(normal, expected_normal, atol=1e-12)
        assert plane["d"] == pytest.approx(expected_offset, abs=1e-12)
        np.testing.assert_allclose(geometry.normal_from_angles(*plane["theta"]), normal, atol=1e-12)
    assert labels.planes[0]["theta"] == [0.0, 0.0]
    assert labels.planes[1]["theta"][1] == pytest.approx(-SLAB_ANGLE, abs=1e-12)  # atan2(n_x, -n_z)


def test_scene_depth_sees_through_glass_to_floor_wall_and_decal(labels, rays):
    decal = hits_axis_aligned_rect(rays, 1.999, -0.9, -0.1, 0.1, 0.1)
    floor_depth = np.where(rays[..., 1] > 0, CAMERA_HEIGHT / np.maximum(rays[..., 1], 1e-12), np.inf)
    expected = np.where(floor_depth < WALL_Z, floor_depth, WALL_Z)
    expected[decal] = 1.999
    np.testing.assert_allclose(labels.scene_depth, expected, rtol=1e-6)
    assert np.all(labels.scene_depth[labels.instances == 1] == WALL_Z)


def test_slab_is_glass_on_every_face_with_its_camera_facing_plane(labels, rays):
    entry, tie, entry_depth = slab_entry(rays)
    face, edge = (entry == 2) & ~tie, (entry >= 0) & (entry < 2) & ~tie
    assert face.sum() > 50 and edge.sum() >= 10
    # Exactly the pixels whose ray enters the slab (ties aside) are pane 2, its edge included.
    assert np.array_equal((labels.instances == 2) & ~tie, face | edge)
    normal, offset = expected_planes()[2]
    plane_depth = -offset / (rays @ normal)
    np.testing.assert_allclose(labels.glass_depth[face], plane_depth[face], rtol=1e-6)
    # On the edge: the plane's depth where the plane lies within the thickness along the ray, else 0.
    gap = np.abs(plane_depth - entry_depth) * np.linalg.norm(rays, axis=-1)
    near = edge & (gap <= SLAB_THICKNESS - 1e-9)
    far = edge & (gap > SLAB_THICKNESS + 1e-9)
    assert near.sum() >= 10
    np.testing.assert_allclose(labels.glass_depth[near], plane_depth[near], rtol=1e-6)
    assert np.all(labels.glass_depth[far] == 0)


def test_coplanar_panes_share_a_plane_id_and_others_do_not(labels):
    plane_of = {p["id"]: p["plane_id"] for p in labels.planes}
    assert plane_of[3] == plane_of[4]
    assert len({plane_of[1], plane_of[2], plane_of[3], plane_of[5]}) == 4
    assert sorted(set(plane_of.values())) == list(range(1, 5))
    for pane_id, plane_id in plane_of.items():
        assert np.all(labels.plane_ids[labels.instances == pane_id] == plane_id)
    assert np.array_equal(labels.plane_ids > 0, labels.instances > 0)
    assert (labels.instances == 3).sum() > 20 and (labels.instances == 4).sum() > 20


def inside_convex_polygon(points, polygon):
    """Points (N, 2) inside or on a convex polygon (M, 2) of either orientation."""
    edges = np.roll(polygon, -1, axis=0) - polygon
    relative = points[:, None, :] - polygon[None, :, :]
    cross = edges[None, :, 0] * relative[..., 1] - edges[None, :, 1] * relative[..., 0]
    return np.all(cross >= -1e-9, axis=1) | np.all(cross <= 1e-9, axis=1)


def test_corners_project_around_each_panes_pixels(labels, rays):
    entry, tie, _ = slab_entry(rays)
    for plane in labels.planes:
        mask = labels.instances == plane["id"]
        if plane["id"] == 2:  # a slab's corners are its labelled face's: its edge lies beside them
            mask &= (entry == 2) & ~tie
        rows, columns = np.nonzero(mask)
        corners = np.array(plane["corners"])
        normal = np.array(plane["normal"])
        np.testing.assert_allclose(corners @ normal + plane["d"], 0.0, atol=1e-12)  # corners on the plane
        if plane["pixels"] == 0:
            continue
        polygon = geometry.project_points(labels.K, corners)
        assert np.all(inside_convex_polygon(np.stack([columns, rows], axis=1).astype(float), polygon))


def test_pixel_counts_and_hidden_pane(labels):
    counts = {p["id"]: p["pixels"] for p in labels.planes}
    for pane_id, count in counts.items():
        assert count == int((labels.instances == pane_id).sum())
    assert counts[5] == 0
    assert all(counts[k] > 0 for k in (1, 2, 3, 4))


def test_centerness_is_per_pane_and_zero_off_glass(labels):
    np.testing.assert_array_equal(labels.centerness, centerness_map(labels.instances))
    assert np.all(labels.centerness[labels.instances == 0] == 0)
    for pane_id in (1, 2, 3, 4):
        assert labels.centerness[labels.instances == pane_id].max() > 0.3


def test_planes_are_json_ready_and_labels_deterministic(labels):
    for plane in labels.planes:
        assert list(plane) == ["id", "plane_id", "kind", "normal", "d", "theta", "corners", "pixels"]
        assert type(plane["id"]) is int and type(plane["plane_id"]) is int and type(plane["pixels"]) is int
        values = [plane["d"], *plane["normal"], *plane["theta"], *(x for c in plane["corners"] for x in c)]
        assert all(type(x) is float for x in values)
    again = compute_labels(build_scene(), WIDTH, HEIGHT)
    assert json.dumps(again.planes) == json.dumps(labels.planes)
    for name in ("instances", "plane_ids", "glass_depth", "scene_depth", "centerness"):
        assert getattr(again, name).tobytes() == getattr(labels, name).tobytes()


def test_pane_ids_must_be_one_to_n():
    scene = build_scene()
    scene.panes[0].id = 7
    with pytest.raises(ValueError, match="pane ids"):
        compute_labels(scene, WIDTH, HEIGHT)


def test_scene_without_glass():
    scene = build_scene()
    scene.panes = []
    labels = compute_labels(scene, 16, 12)
    assert labels.planes == [] and not labels.instances.any() and not labels.glass_depth.any()
    assert np.all(labels.scene_depth > 0)


def test_labels_of_a_built_scene_are_consistent():
    """Smoke test on the scene builder's default family (skipped until the builder exists)."""
    builders = pytest.importorskip("synthglass.scene.builders")
    from synthglass.family_config import FamilyConfig

    scene = builders.build_scene(FamilyConfig(), np.random.default_rng(0))
    labels = compute_labels(scene, 64, 48)
    rays = geometry.pixel_rays(labels.K, 64, 48)
    assert [p["id"] for p in labels.planes] == list(range(1, len(scene.panes) + 1))
    for plane in labels.planes:
        mask = labels.instances == plane["id"]
        assert plane["pixels"] == int(mask.sum()) and plane["normal"][2] <= 0
        expected = geometry.depth_from_plane(np.array(plane["normal"]), plane["d"], rays[mask])
        np.testing.assert_allclose(labels.glass_depth[mask], expected, rtol=1e-6)
    assert np.all(labels.glass_depth[labels.instances == 0] == 0)
    assert np.all(labels.centerness[labels.instances == 0] == 0)
    assert np.all(labels.scene_depth >= 0)


def test_slabs_are_coplanar_by_their_camera_facing_faces():
    """One plane key (`plane_indices`): a slab's plane is its camera-facing face's, so a sheet in a
    slab's mid-plane is another plane, and a thicker slab whose near face meets it is the same."""
    from synthglass.scene.visibility import plane_indices

    camera = Camera(origin=[0, 1.5, 0], target=[0, 1.5, 1], up=[0, 1, 0], fov_x_deg=FOV_X)
    panes = [
        Pane(1, "window", Rect([-1.0, 1.5, 3.0], X, Y, 0.4, 0.4), thickness=0.02),
        Pane(2, "window", Rect([0.0, 1.5, 3.0], X, Y, 0.4, 0.4)),  # the first slab's mid-plane
        Pane(3, "window", Rect([1.0, 1.5, 3.01], X, Y, 0.4, 0.4), thickness=0.04),  # near face at z 2.99
    ]
    scene = Scene(family="test", camera=camera, panes=panes, surfaces=[], lights=[])
    labels = compute_labels(scene, WIDTH, HEIGHT)
    plane_of = {entry["id"]: entry["plane_id"] for entry in labels.planes}
    assert plane_of == {1: 1, 2: 2, 3: 1}
    d = {entry["id"]: entry["d"] for entry in labels.planes}
    assert d[1] == pytest.approx(2.99, abs=1e-12) and d[3] == pytest.approx(2.99, abs=1e-12)
    assert d[2] == pytest.approx(3.0, abs=1e-12)
    assert plane_indices(panes, camera.origin).tolist() == [0, 1, 0]
    # Seen from behind, the far faces count: the slabs' faces z 3.01 and 3.03 part.
    assert plane_indices(panes, np.array([0, 1.5, 6.0])).tolist() == [0, 1, 2]
