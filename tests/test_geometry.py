"""Round trips and hand-checked values for every convention in synthglass.geometry."""

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from synthglass import geometry
from synthglass.family_schema import REAL_FOV_X_DEG

finite = st.floats(-10.0, 10.0, allow_nan=False, allow_infinity=False)
angle1 = st.floats(-np.pi / 2, np.pi / 2, allow_nan=False)
angle2 = st.floats(-np.pi / 2, np.pi / 2, allow_nan=False)
vectors = st.tuples(finite, finite, finite).map(np.array).filter(lambda v: np.linalg.norm(v) > 1e-3)


# ----------------------------------------------------------------------------- canonical form


@given(vectors, finite)
def test_canonical_plane_is_unit_and_describes_the_same_plane(normal, offset):
    n, d = geometry.canonical_plane(normal, offset)
    assert np.isclose(np.linalg.norm(n), 1.0)
    assert n[2] <= 0.0
    # Same zero set: a point on the input plane lies on the output plane.
    point = -offset * normal / (normal @ normal)
    assert abs(n @ point + d) < 1e-9 * max(1.0, abs(offset))


@given(vectors, finite)
def test_canonical_plane_is_idempotent_and_sign_invariant(normal, offset):
    n, d = geometry.canonical_plane(normal, offset)
    n2, d2 = geometry.canonical_plane(-normal, -offset)
    n3, d3 = geometry.canonical_plane(n, d)
    np.testing.assert_allclose(n, n2, atol=1e-12)
    np.testing.assert_allclose(d, d2, atol=1e-12)
    np.testing.assert_allclose(n, n3, atol=1e-12)
    np.testing.assert_allclose(d, d3, atol=1e-12)


def test_canonical_ties_follow_the_conventions():
    # n_z < 0 wins regardless of d.
    n, d = geometry.canonical_plane([0.0, 0.0, 2.0], 4.0)
    assert n.tolist() == [0.0, 0.0, -1.0] and d == -2.0
    # n_z = 0: d > 0 (a corridor partition to the camera's right, x = 2: n = (-1, 0, 0), d = 2).
    n, d = geometry.canonical_plane([1.0, 0.0, 0.0], -2.0)
    assert n.tolist() == [-1.0, 0.0, 0.0] and d == 2.0
    # n_z = d = 0: n_x > 0, then n_y > 0.
    n, d = geometry.canonical_plane([-3.0, 0.0, 0.0], 0.0)
    assert n.tolist() == [1.0, 0.0, 0.0] and d == 0.0
    n, d = geometry.canonical_plane([0.0, -1.0, 0.0], 0.0)
    assert n.tolist() == [0.0, 1.0, 0.0] and d == 0.0
    # -0.0 never survives (it would move atan2 to the other branch).
    n, _ = geometry.canonical_plane([-0.0, 0.0, -1.0], 1.0)
    assert all(np.copysign(1.0, c) > 0 for c in n[:2])


def test_canonical_plane_rejects_zero_normal():
    with pytest.raises(ValueError):
        geometry.canonical_plane([0.0, 0.0, 0.0], 1.0)


# ----------------------------------------------------------------------------- angles


@given(angle1, angle2)
def test_angles_normal_round_trip(theta1, theta2):
    assume(abs(abs(theta1) - np.pi / 2) > 1e-6)  # the pole is tested separately
    normal = geometry.normal_from_angles(theta1, theta2)
    assert np.isclose(np.linalg.norm(normal), 1.0)
    back1, back2 = geometry.angles_from_normal(normal)
    assert np.isclose(back1, theta1, atol=1e-9)
    assert np.isclose(back2, theta2, atol=1e-9)


@given(vectors, finite)
def test_normal_angles_round_trip_for_canonical_planes(normal, offset):
    n, _ = geometry.canonical_plane(normal, offset)
    theta1, theta2 = geometry.angles_from_normal(n)
    assert -np.pi / 2 <= theta1 <= np.pi / 2
    assert -np.pi / 2 - 1e-12 <= theta2 <= np.pi / 2 + 1e-12 or abs(n[2]) < 1e-12
    # Near the pole asin(n_y) keeps only half of the digits of the small components:
    # an error up to sqrt(2 ulp(1)) = 1.5e-8 (e.g. n = (0, 3, 6e-8) comes back 5e-9 off).
    np.testing.assert_allclose(geometry.normal_from_angles(theta1, theta2), n, atol=3e-8)


def test_angle_values_by_hand():
    # Facing the camera.
    assert geometry.angles_from_normal([0.0, 0.0, -1.0]) == (0.0, 0.0)
    np.testing.assert_allclose(geometry.normal_from_angles(0.0, 0.0), [0.0, 0.0, -1.0])
    # Turned 30 degrees about y towards +x: n = (sin 30, 0, -cos 30).
    t1, t2 = geometry.angles_from_normal([0.5, 0.0, -np.sqrt(3) / 2])
    assert np.isclose(t1, 0.0) and np.isclose(t2, np.pi / 6)
    # Floor-like plane seen from above: n_y = -1 is the pole, theta2 = 0 by definition.
    t1, t2 = geometry.angles_from_normal([0.0, -1.0, 0.0])
    assert np.isclose(t1, -np.pi / 2) and t2 == 0.0
    np.testing.assert_allclose(geometry.normal_from_angles(np.pi / 2, 0.0), [0.0, 1.0, 0.0], atol=1e-15)


@given(angle1, angle2, st.booleans())
def test_flip_angles_match_mirrored_normals(theta1, theta2, horizontal):
    assume(abs(abs(theta1) - np.pi / 2) > 1e-6)
    normal = geometry.normal_from_angles(theta1, theta2)
    mirrored = normal * (np.array([-1.0, 1.0, 1.0]) if horizontal else np.array([1.0, -1.0, 1.0]))
    expected = geometry.angles_from_normal(mirrored)
    np.testing.assert_allclose(geometry.flip_angles(theta1, theta2, horizontal), expected, atol=1e-9)


# ----------------------------------------------------------------------------- intrinsics


def fov_x_deg_from_intrinsics(K, width: int) -> float:
    """Horizontal field of view, in degrees, of an image of `width` pixels with intrinsics K."""
    return float(np.degrees(2.0 * np.arctan(width / (2.0 * np.asarray(K)[0, 0]))))


def test_intrinsics_from_fov_by_hand():
    K = geometry.intrinsics_from_fov(640, 480, 90.0)
    np.testing.assert_allclose(K, [[320.0, 0.0, 319.5], [0.0, 320.0, 239.5], [0.0, 0.0, 1.0]])
    assert np.isclose(fov_x_deg_from_intrinsics(K, 640), 90.0)


def test_real_camera_focal_length():
    # 6 mm lens, 4.8 um pixels: fx = 1250 px at 1280 px width, fov_x ~ 54 deg.
    fov = fov_x_deg_from_intrinsics([[6e-3 / 4.8e-6]], 1280)
    assert 53.5 < fov < 54.5 and np.isclose(fov, REAL_FOV_X_DEG)


@given(st.integers(16, 2000), st.integers(16, 2000), st.floats(20, 120), st.integers(16, 2000), st.integers(16, 2000))
def test_resize_equals_rendering_at_the_target_size(width, height, fov, new_width, new_height):
    K = geometry.intrinsics_from_fov(width, height, fov)
    scaled = geometry.scale_intrinsics(K, new_width / width, new_width / width)
    native = geometry.intrinsics_from_fov(new_width, round(height * new_width / width), fov)
    assert np.isclose(scaled[0, 0], native[0, 0]) and np.isclose(scaled[0, 2], native[0, 2])
    # Pixel edges map to pixel edges: the left edge of pixel 0 (u = -0.5) stays at -0.5.
    scaled = geometry.scale_intrinsics(K, new_width / width, new_height / height)
    left_edge_ray = (-0.5 - K[0, 2]) / K[0, 0]
    assert np.isclose(scaled[0, 0] * left_edge_ray + scaled[0, 2], -0.5)
    top_edge_ray = (-0.5 - K[1, 2]) / K[1, 1]
    assert np.isclose(scaled[1, 1] * top_edge_ray + scaled[1, 2], -0.5)


@given(st.integers(16, 300), st.integers(16, 300), st.floats(30, 100), st.booleans())
@settings(max_examples=30)
def test_flip_intrinsics_mirror_the_pixel_rays(width, height, fov, horizontal):
    K = geometry.intrinsics_from_fov(width, height, fov)
    K = geometry.scale_intrinsics(K, 1.0, 1.1)  # break symmetry of fx, fy
    K[0, 2] += 3.25  # off-centre principal point
    rays = geometry.pixel_rays(K, width, height)
    flipped = geometry.pixel_rays(geometry.flip_intrinsics(K, width, height, horizontal), width, height)
    if horizontal:
        expected = rays[:, ::-1] * np.array([-1.0, 1.0, 1.0])
    else:
        expected = rays[::-1, :] * np.array([1.0, -1.0, 1.0])
    np.testing.assert_allclose(flipped, expected, atol=1e-12)


# ----------------------------------------------------------------------------- depth


def test_depth_from_plane_by_hand():
    K = geometry.intrinsics_from_fov(4, 2, 90.0)  # f = 2, c = (1.5, 0.5)
    rays = geometry.pixel_rays(K, 4, 2)
    # Wall facing the camera at z = 3: n = (0, 0, -1), d = 3.
    np.testing.assert_allclose(geometry.depth_from_plane([0.0, 0.0, -1.0], 3.0, rays), 3.0)
    # Plane x = 1 (n = (-1, 0, 0), d = 1): pixel u = 3 has ray x = (3 - 1.5)/2 = 0.75, so z = 1/0.75.
    z = geometry.depth_from_plane([-1.0, 0.0, 0.0], 1.0, rays)
    assert np.isclose(z[0, 3], 1 / 0.75)
    # The pixel ray r has r_z = 1, so z is the scale along r.
    assert np.allclose(rays[..., 2], 1.0)


@given(angle1, angle2, st.floats(0.07, 20.0))
@settings(max_examples=50)
def test_depth_from_plane_points_lie_on_the_plane(theta1, theta2, distance):
    normal = geometry.normal_from_angles(theta1, theta2)
    offset = distance  # n_z <= 0 and d > 0: the plane crosses the optical axis in front.
    assume(normal[2] < -0.2)
    K = geometry.intrinsics_from_fov(16, 12, 54.0)
    rays = geometry.pixel_rays(K, 16, 12)
    z = geometry.depth_from_plane(normal, offset, rays)
    points = rays * z[..., None]
    np.testing.assert_allclose(points @ normal + offset, 0.0, atol=1e-9 * distance)
    # Reprojecting the points gives the pixel grid back.
    u, v = np.meshgrid(np.arange(16.0), np.arange(12.0))
    np.testing.assert_allclose(geometry.project_points(K, points), np.stack([u, v], -1), atol=1e-9)


# ----------------------------------------------------------------------------- plane fit


@given(angle1, angle2, st.floats(0.1, 15.0), st.integers(0, 2**32 - 1))
@settings(max_examples=50)
def test_fit_plane_recovers_the_plane(theta1, theta2, distance, seed):
    rng = np.random.default_rng(seed)
    normal, offset = geometry.canonical_plane(geometry.normal_from_angles(theta1, theta2), distance)
    tangent = np.cross(normal, [0.3, 0.5, 0.8])
    tangent /= np.linalg.norm(tangent)
    bitangent = np.cross(normal, tangent)
    coefficients = rng.uniform(-2, 2, size=(40, 2))
    points = -offset * normal + coefficients[:, :1] * tangent + coefficients[:, 1:] * bitangent
    n, d = geometry.fit_plane(points)
    np.testing.assert_allclose(n, normal, atol=1e-7)
    assert np.isclose(d, offset, atol=1e-7)


def test_fit_plane_through_the_origin_falls_back_to_svd():
    # The plane x = z through the camera centre: eq. 3 has no solution (d = 0).
    rng = np.random.default_rng(0)
    a, b = rng.uniform(-1, 1, size=(2, 30))
    points = np.stack([a, b, a], axis=1)
    n, d = geometry.fit_plane(points)
    assert abs(d) < 1e-12
    np.testing.assert_allclose(np.abs(n), [np.sqrt(0.5), 0.0, np.sqrt(0.5)], atol=1e-12)
    assert n[2] <= 0


def test_fit_plane_rejects_collinear_points():
    with pytest.raises(ValueError):
        geometry.fit_plane(np.array([[0, 0, 1.0], [1, 1, 2.0], [2, 2, 3.0]]))


# ----------------------------------------------------------------------------- frames


@given(vectors, vectors)
def test_look_at_matches_the_conventions(origin, offset):
    assume(abs(offset[1]) < 0.95 * np.linalg.norm(offset))  # not looking straight up or down
    target = origin + offset
    transform = geometry.look_at_world_to_camera(origin, target, [0.0, 1.0, 0.0])
    rotation = transform[:3, :3]
    np.testing.assert_allclose(rotation @ rotation.T, np.eye(3), atol=1e-12)
    assert np.isclose(np.linalg.det(rotation), 1.0)
    # The target lies on the +z axis; world up points to image-up (-y).
    target_camera = geometry.transform_points(transform, target)
    np.testing.assert_allclose(target_camera[:2], 0.0, atol=1e-9)
    assert target_camera[2] > 0
    assert (rotation @ np.array([0.0, 1.0, 0.0]))[1] < 0
    np.testing.assert_allclose(geometry.transform_points(transform, origin), 0.0, atol=1e-9)


@given(vectors, finite, vectors, vectors)
def test_transform_plane_keeps_points_on_the_plane(normal, offset, origin, direction):
    assume(abs(direction[1]) < 0.95 * np.linalg.norm(direction))
    normal = normal / np.linalg.norm(normal)
    transform = geometry.look_at_world_to_camera(origin, origin + direction, [0.0, 1.0, 0.0])
    point = -offset * normal
    n, d = geometry.transform_plane(transform, normal, offset)
    assert abs(n @ geometry.transform_points(transform, point) + d) < 1e-8 * (1 + abs(offset) + np.abs(origin).sum())


# ----------------------------------------------------------------------------- polygons


def test_clip_polygon_by_hand():
    square = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 2.0], [0.0, 2.0]])
    # x <= 1: the left half, vertices in order, the two cut points inserted where the edges cross.
    left = geometry.clip_polygon(square, [-1.0, 0.0], 1.0)
    np.testing.assert_allclose(left, [[0, 0], [1, 0], [1, 2], [0, 2]])
    assert geometry.clip_polygon(square, [1.0, 0.0], -5.0).shape == (0, 2)  # x >= 5: nothing left
    np.testing.assert_array_equal(geometry.clip_polygon(square, [1.0, 0.0], 1.0), square)  # all kept


@settings(max_examples=50)
@given(st.floats(0.1, 3.0), finite, st.floats(-np.pi, np.pi), st.floats(-1.5, 1.5))
def test_clip_polygon_keeps_the_part_in_the_half_space(half, offset, angle, height):
    """A 3D square clipped by z >= height: every vertex kept satisfies it, and the clipped area is
    the share of the square's z range above height."""
    assume(abs(np.sin(angle)) > 1e-3)  # (a square almost at constant z has no well-defined share)
    tilt = np.array([np.cos(angle), 0.0, np.sin(angle)])
    square = np.array([offset * np.ones(3) + half * (a * tilt + b * np.array([0.0, 1.0, 0.0]))
                       for a, b in ((-1, -1), (1, -1), (1, 1), (-1, 1))])
    clipped = geometry.clip_polygon(square, [0.0, 0.0, 1.0], -height)
    assert np.all(clipped[:, 2] >= height - 1e-12)
    if len(clipped) >= 3:
        cross = sum(np.cross(clipped[i], clipped[(i + 1) % len(clipped)]) for i in range(len(clipped)))
        area = 0.5 * np.linalg.norm(cross)
        low, high = square[:, 2].min(), square[:, 2].max()
        share = np.clip((high - height) / (high - low), 0.0, 1.0)
        assert np.isclose(area, share * 4.0 * half**2, rtol=1e-6, atol=1e-9)
