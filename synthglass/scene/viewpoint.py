"""Camera placement: aim at a pane from a handheld or robot height until glass is in view.

Each attempt draws a pane, a side, a height band, a distance to the glass, an oblique angle and
yaw/pitch/roll; it is kept when the camera is inside the room, clear of furniture and frames,
sees the aim point unobstructed, and glass covers at least `min_glass_fraction` of the image.
All draws come from the one generator, so the result is deterministic.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from synthglass import geometry
from synthglass.config import CameraConfig, Range
from synthglass.scene.furniture import FurnitureItem
from synthglass.scene.room import GlassElement
from synthglass.scene.sampling import UP, point_in_box, segment_hits_box
from synthglass.scene.types import Camera, Pane, Rect

# Image width the coverage test uses; fractions do not depend on it.
_CHECK_WIDTH = 160
_WALL_MARGIN = 0.05
_NEAR = 1e-3


def _clip(points: np.ndarray, normal: np.ndarray, offset: float) -> np.ndarray:
    """Sutherland-Hodgman: the part of polygon `points` (N, D) where normal . p + offset >= 0."""
    kept = []
    count = len(points)
    for i in range(count):
        a, b = points[i], points[(i + 1) % count]
        fa, fb = a @ normal + offset, b @ normal + offset
        if fa >= 0:
            kept.append(a)
        if (fa >= 0) != (fb >= 0):
            kept.append(a + (b - a) * (fa / (fa - fb)))
    return np.array(kept).reshape(-1, points.shape[1])


def image_fraction(corners_world: np.ndarray, world_to_camera: np.ndarray, K: np.ndarray, width: int,
                   height: int) -> float:
    """Fraction of the image a planar polygon (N, 3, world) covers in front of the camera."""
    polygon = geometry.transform_points(world_to_camera, corners_world)
    polygon = _clip(polygon, np.array([0.0, 0.0, 1.0]), -_NEAR)
    if len(polygon) < 3:
        return 0.0
    uv = geometry.project_points(K, polygon)
    for normal, offset in (((1, 0), 0.5), ((-1, 0), width - 0.5), ((0, 1), 0.5), ((0, -1), height - 0.5)):
        uv = _clip(uv, np.array(normal, dtype=np.float64), offset)
        if len(uv) < 3:
            return 0.0
    x, y = uv[:, 0], uv[:, 1]
    area = 0.5 * abs(float(x @ np.roll(y, -1) - y @ np.roll(x, -1)))
    return area / (width * height)


def _segment_hits_rect(start: np.ndarray, end: np.ndarray, rect: Rect) -> bool:
    normal = rect.normal
    fa, fb = (start - rect.center) @ normal, (end - rect.center) @ normal
    if fa * fb > 0 or fa == fb:
        return False
    point = start + (end - start) * (fa / (fa - fb)) - rect.center
    return abs(point @ rect.axis_u) <= rect.half_u and abs(point @ rect.axis_v) <= rect.half_v


def _free_distance(point: np.ndarray, direction: np.ndarray, width: float, depth: float) -> float:
    """How far one can go from `point` along horizontal `direction` before leaving the room."""
    limits = []
    for axis, size in ((0, width), (2, depth)):
        if direction[axis] > 1e-9:
            limits.append((size - point[axis]) / direction[axis])
        elif direction[axis] < -1e-9:
            limits.append(-point[axis] / direction[axis])
    return min(limits) if limits else np.inf


def _look(origin: np.ndarray, heading: float, pitch: float, roll: float, fov: float) -> Camera:
    """A camera at origin, optical axis at yaw `heading` (atan2(x, z)) and elevation `pitch`."""
    forward = np.array([np.cos(pitch) * np.sin(heading), np.sin(pitch), np.cos(pitch) * np.cos(heading)])
    left = np.cross(UP, forward)
    left /= np.linalg.norm(left)
    up = np.cross(forward, left)
    return Camera(origin, origin + forward, np.cos(roll) * up + np.sin(roll) * left, fov)


@dataclass(eq=False)
class Placement:
    camera: Camera
    info: dict
    dropped_items: list[int]  # furniture removed to make room for a fallback view
    outside_fraction: float


class _Checker:
    """The acceptance tests of a candidate camera."""

    def __init__(self, config: CameraConfig, size, panes, exterior_ids, frames, solids, items):
        self.width, self.depth, self.height = size
        self.config = config
        self.image = (_CHECK_WIDTH, max(1, round(_CHECK_WIDTH / config.aspect_ratio)))
        self.panes, self.exterior_ids = panes, exterior_ids
        self.frames, self.solids, self.items = frames, solids, items

    def inside(self, point: np.ndarray) -> bool:
        m = _WALL_MARGIN
        return (m < point[0] < self.width - m and m < point[2] < self.depth - m
                and 0.05 < point[1] < self.height - 0.1)

    def clear(self, point: np.ndarray) -> bool:
        for pane in self.panes:  # not in or right against a pane
            local = point - pane.rect.center
            rect = pane.rect
            if (abs(local @ rect.normal) < 0.04 and abs(local @ rect.axis_u) < rect.half_u + 0.05
                    and abs(local @ rect.axis_v) < rect.half_v + 0.05):
                return False
        if any(point_in_box(point, box, 0.03) for box in self.frames):
            return False
        return not any(point_in_box(point, item.bounds, 0.1) for item in self.items)

    def blocked(self, start: np.ndarray, end: np.ndarray) -> list[int]:
        """Indices of furniture items on the segment; -1 when frames or solid walls block it."""
        if any(segment_hits_box(start, end, box) for box in self.frames):
            return [-1]
        if any(_segment_hits_rect(start, end, rect) for rect in self.solids):
            return [-1]
        return [i for i, item in enumerate(self.items) if segment_hits_box(start, end, item.bounds)]

    def coverage(self, camera: Camera) -> tuple[float, float]:
        """(largest fraction of the image one pane covers, fraction covered by outer glass)."""
        world_to_camera = camera.world_to_camera()
        K = camera.intrinsics(*self.image)
        fractions = [image_fraction(p.rect.corners(), world_to_camera, K, *self.image) for p in self.panes]
        outside = sum(f for f, p in zip(fractions, self.panes) if p.id in self.exterior_ids)
        return max(fractions), min(1.0, outside)


def place_camera(config: CameraConfig, rng: np.random.Generator, size: tuple[float, float, float],
                 elements: list[GlassElement], items: list[FurnitureItem]) -> Placement:
    """Draw camera poses (at most `config.max_attempts`); fall back to a square-on view."""
    width, depth, height = size
    panes = [pane for element in elements for pane in element.panes]
    exterior_ids = {pane.id for element in elements if element.exterior for pane in element.panes}
    frames = [box for element in elements for box in element.frames]
    solids = [rect for element in elements for rect in element.solids]
    check = _Checker(config, size, panes, exterior_ids, frames, solids, items)
    fov = config.fov_x_deg.sample(rng)
    for attempt in range(1, config.max_attempts + 1):
        element = elements[int(rng.integers(len(elements)))]
        pane = element.panes[int(rng.integers(len(element.panes)))]
        side = element.sides[int(rng.integers(len(element.sides)))]
        mode = config.height_mode.sample(rng)
        handheld = mode == "handheld"
        camera_height = (config.height_handheld_m if handheld else config.height_robot_m).sample(rng)
        pitch = np.radians((config.pitch_handheld_deg if handheld else config.pitch_robot_deg).sample(rng))
        roll = np.radians(config.roll_deg.sample(rng))
        yaw_jitter = np.radians(config.yaw_jitter_deg.sample(rng))
        oblique = np.radians(config.oblique_angle_deg.sample(rng))
        extent = config.aim_extent.sample(rng)
        a, b = rng.uniform(-1.0, 1.0, 2) * extent
        rect = pane.rect
        aim = rect.center + a * rect.half_u * rect.axis_u + b * rect.half_v * rect.axis_v
        normal = side * element.wall.inward
        room = _free_distance(aim, normal, width, depth) - 0.1
        distance_range = config.distance_to_glass_m
        if room < distance_range.lo:
            continue
        distance = Range(distance_range.lo, min(distance_range.hi, room)).sample(rng)
        origin = aim + distance * normal + distance * np.tan(oblique) * element.wall.along
        origin[1] = camera_height
        if not (check.inside(origin) and check.clear(origin)):
            continue
        to_aim = aim - origin
        heading = np.arctan2(to_aim[0], to_aim[2]) + yaw_jitter
        camera = _look(origin, heading, pitch, roll, fov)
        if check.blocked(origin, aim - 1e-3 * to_aim):
            continue
        largest, outside = check.coverage(camera)
        if largest < config.min_glass_fraction:
            continue
        info = dict(camera_height_mode=mode, camera_height_m=float(camera_height),
                    camera_pitch_deg=float(np.degrees(pitch)), camera_roll_deg=float(np.degrees(roll)),
                    distance_to_glass_m=float(distance), oblique_angle_deg=float(np.degrees(oblique)),
                    target_element=element.kind, target_pane_id=pane.id, camera_attempts=attempt,
                    camera_fallback=False, fov_x_deg=float(fov))
        return Placement(camera, info, [], outside)
    return _fallback(config, check, elements, fov, size)


def _fallback(config: CameraConfig, check: _Checker, elements: list[GlassElement], fov: float,
              size) -> Placement:
    """Square on to the first pane's centre at up to 1 m, in front of any partition; furniture
    in the way is removed."""
    width, depth, _ = size
    element = elements[0]
    pane: Pane = element.panes[0]
    normal = element.sides[0] * element.wall.inward
    room = _free_distance(pane.rect.center, normal, width, depth)
    for other in elements:  # stay on this side of a partition
        if other.kind == "partition" and other is not element:
            along = normal @ other.wall.inward
            if abs(along) > 1e-9:
                gap = -other.wall.local(pane.rect.center)[2] / along
                if gap > 0:
                    room = min(room, gap)
    distance = float(np.clip(min(1.0, 0.6 * room), 0.05, None))
    band = config.height_handheld_m
    aim = pane.rect.center
    origin = aim + distance * normal
    origin[1] = float(np.clip((band.lo + band.hi) / 2, 0.1, check.height - 0.15))
    to_aim = aim - origin
    pitch = np.arctan2(to_aim[1], np.hypot(to_aim[0], to_aim[2]))
    camera = _look(origin, np.arctan2(to_aim[0], to_aim[2]), pitch, 0.0, fov)
    dropped = [i for i, item in enumerate(check.items) if point_in_box(origin, item.bounds, 0.1)]
    dropped += [i for i in check.blocked(origin, aim - 1e-3 * to_aim) if i >= 0 and i not in dropped]
    _, outside = check.coverage(camera)
    info = dict(camera_height_mode="handheld", camera_height_m=float(origin[1]),
                camera_pitch_deg=float(np.degrees(pitch)), camera_roll_deg=0.0, distance_to_glass_m=distance,
                oblique_angle_deg=0.0, target_element=element.kind, target_pane_id=pane.id,
                camera_attempts=config.max_attempts, camera_fallback=True, fov_x_deg=float(fov))
    return Placement(camera, info, sorted(dropped), outside)
