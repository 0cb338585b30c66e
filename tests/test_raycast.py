"""Ray casting against rects and boxes: hand-built scenes with known answers, and the culled
pixel cast against the every-ray-every-rect cast."""

from __future__ import annotations

import numpy as np
import pytest

from synthglass import geometry
from synthglass.scene.raycast import RectSet, cast_pixel_rays, intersect_rays, pixel_boxes
from synthglass.scene.types import Box, Rect

WIDTH, HEIGHT, FOV_X = 41, 33, 60.0  # odd sizes: the central column and row have r_x = r_y = 0
K = geometry.intrinsics_from_fov(WIDTH, HEIGHT, FOV_X)


def facing_rect(distance: float, half_u: float, half_v: float, center_xy=(0.0, 0.0)) -> Rect:
    """A camera-frame rect in the plane z = distance, facing the camera (normal -z)."""
    return Rect([center_xy[0], center_xy[1], distance], [0, 1, 0], [1, 0, 0], half_u, half_v)


def test_facing_rect_depth_is_its_distance_and_footprint_its_projection():
    rect = facing_rect(3.0, half_u=0.4, half_v=0.7, center_xy=(0.2, -0.1))  # u along y, v along x
    hits = cast_pixel_rays(RectSet.from_rects([rect]), K, WIDTH, HEIGHT)
    focal = K[0, 0]
    columns, rows = np.meshgrid(np.arange(WIDTH), np.arange(HEIGHT))
    x = (columns - K[0, 2]) / focal * 3.0
    y = (rows - K[1, 2]) / focal * 3.0
    expected = (np.abs(x - 0.2) <= 0.7) & (np.abs(y + 0.1) <= 0.4)
    assert 50 < expected.sum() < WIDTH * HEIGHT
    assert np.array_equal(hits.hit, expected)
    np.testing.assert_allclose(hits.t[expected], 3.0, rtol=1e-14)
    assert np.all(np.isinf(hits.t[~expected]))
    assert np.all(hits.rect[~expected] == -1) and np.all(hits.rect[expected] == 0)


def test_box_is_hit_on_its_front_face():
    box = Box(center=[0.0, 0.0, 4.0], rotation=np.eye(3), half_extents=[0.5, 0.5, 0.5])
    rects = RectSet.from_shapes([facing_rect(10.0, 20, 20), box])
    hits = cast_pixel_rays(rects, K, WIDTH, HEIGHT)
    centre = (HEIGHT // 2, WIDTH // 2)
    assert hits.primitive[centre] == 1
    assert hits.face[centre] == 5  # Box.faces() order: the -z face faces the camera
    assert hits.t[centre] == pytest.approx(3.5, abs=1e-14)
    # Pixels seeing the box see its -z face (at z = 3.5) or, near its silhouette, a side face.
    on_box = hits.primitive == 1
    front = on_box & (hits.face == 5)
    assert front.sum() > 0.8 * on_box.sum()
    np.testing.assert_allclose(hits.t[front], 3.5, rtol=1e-14)
    assert np.all(hits.t[on_box] >= 3.5 - 1e-12) and np.all(hits.t[on_box] <= 4.5 + 1e-12)
    # Everything else sees the backdrop.
    assert np.all(hits.primitive[~on_box] == 0)


def test_rect_parallel_to_the_rays_is_never_hit():
    # The plane x = 0 contains the camera centre: every ray is parallel to it or meets it at t = 0.
    rect = Rect([0.0, 0.0, 2.0], [0, 1, 0], [0, 0, 1], 1.0, 1.5)
    hits = cast_pixel_rays(RectSet.from_rects([rect]), K, WIDTH, HEIGHT)
    assert not hits.hit.any()
    origins = np.zeros((HEIGHT, WIDTH, 3))
    rays = geometry.pixel_rays(K, WIDTH, HEIGHT)
    assert not intersect_rays(RectSet.from_rects([rect]), origins, rays).hit.any()


def test_floor_below_the_camera():
    # A floor y = 1 (y is down in the camera frame): depth 1 / r_y where r_y > 0, nothing above.
    floor = Rect([0.0, 1.0, 5.0], [1, 0, 0], [0, 0, 1], 20.0, 20.0)
    hits = cast_pixel_rays(RectSet.from_rects([floor]), K, WIDTH, HEIGHT)
    r_y = (np.arange(HEIGHT) - K[1, 2]) / K[1, 1]
    below = r_y > 1 / 25.0  # nearer than the floor's far edge z = 25
    assert np.array_equal(hits.hit, np.broadcast_to(below[:, None], hits.hit.shape))
    expected = np.broadcast_to(1 / r_y[below, None], (below.sum(), WIDTH))
    np.testing.assert_allclose(hits.t[below], expected, rtol=1e-13)


def test_rect_behind_the_camera_is_culled_and_not_hit():
    behind = facing_rect(-2.0, 1.0, 1.0)
    rects = RectSet.from_rects([behind])
    assert np.array_equal(pixel_boxes(rects, K, WIDTH, HEIGHT)[0], [0, 0, 0, 0])
    assert not cast_pixel_rays(rects, K, WIDTH, HEIGHT).hit.any()


def test_nearest_of_overlapping_rects_wins_in_any_order():
    near, far = facing_rect(2.0, 0.3, 0.3), facing_rect(5.0, 2.0, 2.0)
    for order in ([near, far], [far, near]):
        hits = cast_pixel_rays(RectSet.from_rects(order), K, WIDTH, HEIGHT)
        centre = (HEIGHT // 2, WIDTH // 2)
        assert hits.t[centre] == pytest.approx(2.0, abs=1e-14)
        assert order[hits.rect[centre]] is near


def test_world_rays_with_origins_and_t_min():
    rects = RectSet.from_shapes([Rect([0, 0, z], [1, 0, 0], [0, 1, 0], 1, 1) for z in (0.0, 3.0)])
    origins = np.array([[0.5, 0.5, -2.0], [0.5, 0.5, -2.0], [0.0, 0.0, 0.0], [5.0, 0.0, -1.0]])
    directions = np.array([[0, 0, 2.0], [0, 0, -1.0], [0, 0, 1.0], [0, 0, 1.0]])
    hits = intersect_rays(rects, origins, directions, t_min=1e-9)
    # t is in units of |d|: the first ray (|d| = 2) meets z = 0 at t = 1.
    np.testing.assert_allclose(hits.t, [1.0, np.inf, 3.0, np.inf])
    assert hits.primitive.tolist() == [0, -1, 1, -1]


def random_rects(rng: np.random.Generator, count: int) -> list[Rect]:
    """Rects scattered around the camera, some behind it, some crossing z = 0, some huge."""
    rects = []
    for _ in range(count):
        center = rng.uniform([-3, -3, -2], [3, 3, 8])
        axis_u, axis_v = np.linalg.qr(rng.normal(size=(3, 3)))[0][:, :2].T
        half = rng.uniform(0.05, 4.0, size=2) * (10.0 if rng.random() < 0.1 else 1.0)
        rects.append(Rect(center, axis_u, axis_v, half[0], half[1]))
    return rects


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_culled_pixel_cast_equals_every_ray_every_rect(seed):
    rng = np.random.default_rng(seed)
    rotations = [np.linalg.qr(rng.normal(size=(3, 3)))[0] for _ in range(5)]
    boxes = [Box(rng.uniform([-2, -2, 1], [2, 2, 6]), r, rng.uniform(0.1, 1, 3)) for r in rotations]
    rects = RectSet.from_shapes(random_rects(rng, 25) + boxes)
    fast = cast_pixel_rays(rects, K, WIDTH, HEIGHT)
    rays = geometry.pixel_rays(K, WIDTH, HEIGHT)
    slow = intersect_rays(rects, np.zeros(3), rays)
    assert fast.hit.sum() > 0.5 * WIDTH * HEIGHT
    # The two casts round differently; compare the nearest t and, away from near-ties, the rect.
    np.testing.assert_allclose(fast.t, slow.t, rtol=1e-9)
    assert np.mean(fast.rect == slow.rect) > 0.999
    # Every rect's hits lie inside its pixel box.
    boxes = pixel_boxes(rects, K, WIDTH, HEIGHT)
    rows, columns = np.nonzero(slow.hit)
    box = boxes[slow.rect[rows, columns]]
    assert np.all((columns >= box[:, 0]) & (columns < box[:, 1]) & (rows >= box[:, 2]) & (rows < box[:, 3]))


def test_transformed_rect_set_matches_transformed_rects():
    rng = np.random.default_rng(3)
    rects = random_rects(rng, 4)
    transform = geometry.look_at_world_to_camera([1.0, 2.0, -3.0], [0.0, 1.0, 2.0], [0.0, 1.0, 0.0])
    moved = RectSet.from_rects(rects).transformed(transform)
    for k, rect in enumerate(rects):
        expected = geometry.transform_points(transform, rect.corners())
        np.testing.assert_allclose(moved.corners()[k], expected, atol=1e-12)


def rule_by_rule(rect: Rect, origin: np.ndarray, direction: np.ndarray, t_min: float) -> tuple[float, float]:
    """(t, margin) of one ray against one rect by the module's rule, written out: t where the ray
    meets the rect's plane, inf unless t > t_min and the hit lies within the half sizes; margin, the
    hit's distance from the rect's outline (in units of the half sizes), tells near-misses apart."""
    denominator = direction @ rect.normal
    if denominator == 0:
        return np.inf, np.inf
    t = ((rect.center - origin) @ rect.normal) / denominator
    local = origin + t * direction - rect.center
    a, b = abs(local @ rect.axis_u) / rect.half_u, abs(local @ rect.axis_v) / rect.half_v
    margin = min(abs(a - 1.0), abs(b - 1.0), abs(t - t_min))
    return (t if t > t_min and a <= 1.0 and b <= 1.0 else np.inf), margin


def test_hit_matrix_follows_the_rule_ray_by_ray():
    rng = np.random.default_rng(4)
    rects = random_rects(rng, 12)
    origins = rng.uniform(-2, 2, (60, 3))
    directions = rng.normal(size=(60, 3))
    t_min = 0.05
    matrix = RectSet.from_rects(rects).hit_matrix(origins, directions, t_min)
    checked = 0
    for i in range(len(origins)):
        for k, rect in enumerate(rects):
            t, margin = rule_by_rule(rect, origins[i], directions[i], t_min)
            if margin < 1e-9:
                continue  # on the outline or at t_min: rounding decides
            checked += 1
            assert (np.isinf(t) and np.isinf(matrix[i, k])) or matrix[i, k] == pytest.approx(t, rel=1e-12)
    assert checked > 0.99 * len(origins) * len(rects)
    assert np.isfinite(matrix).sum() > 20


def test_rays_from_one_origin_match_rays_with_their_own_origins():
    rng = np.random.default_rng(5)
    boxes = [Box(rng.uniform(-3, 3, 3), np.linalg.qr(rng.normal(size=(3, 3)))[0], rng.uniform(0.1, 1, 3))
             for _ in range(4)]
    rects = RectSet.batched(random_rects(rng, 10) + boxes)
    origin = np.array([0.3, -0.2, 0.1])
    directions = rng.normal(size=(1300, 3))  # more than one chunk of rays
    shared = rects.hit_matrix(origin, directions, 1e-6)
    own = rects.hit_matrix(np.broadcast_to(origin, directions.shape), directions, 1e-6)
    assert np.array_equal(np.isfinite(shared), np.isfinite(own)) and np.isfinite(shared).any()
    np.testing.assert_allclose(shared[np.isfinite(shared)], own[np.isfinite(own)], rtol=1e-12)
    hits = intersect_rays(rects, origin, directions, 1e-6)
    np.testing.assert_array_equal(hits.t, shared.min(axis=1))
    assert np.array_equal(hits.rect, np.where(hits.hit, shared.argmin(axis=1), -1))


def test_batched_rect_set_is_from_shapes_in_another_order():
    rng = np.random.default_rng(6)
    boxes = [Box(rng.uniform(-3, 3, 3), np.linalg.qr(rng.normal(size=(3, 3)))[0], rng.uniform(0.1, 1, 3))
             for _ in range(5)]
    shapes = [boxes[0]] + random_rects(rng, 3) + boxes[1:] + random_rects(rng, 2)
    exact, batched = RectSet.from_shapes(shapes), RectSet.batched(shapes)
    assert len(exact) == len(batched) == 5 + 5 * 6
    position = {(int(p), int(f)): k for k, (p, f) in enumerate(zip(exact.primitive, exact.face))}
    order = np.array([position[(int(p), int(f))] for p, f in zip(batched.primitive, batched.face)])
    assert sorted(order.tolist()) == list(range(len(exact)))
    for name in ("centers", "axes_u", "axes_v", "half_u", "half_v", "normals"):
        np.testing.assert_allclose(getattr(batched, name), getattr(exact, name)[order], atol=1e-12)
    with pytest.raises(TypeError):
        RectSet.batched([object()])
