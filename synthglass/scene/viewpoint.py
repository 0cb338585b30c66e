"""Camera placement: aim at a pane from a handheld or robot height until glass is in view.

Each attempt draws a glass element, a pane, a side, a height band, a distance to the glass, an
oblique angle and yaw/pitch/roll. Wall-like glass (a normal within 60 degrees of horizontal) is
approached horizontally along its normal; ceiling-like glass (skylights) is looked up at from the
floor below it. A pose is kept when the camera stands in one of the site's `Area`s, clear of panes,
frames, blockers and furniture, sees the aim point unobstructed, the panes cover at least
`min_glass_fraction` of the image, and a ray-cast grid confirms that much glass really is the first
thing seen (plus the builder's own `accept` test). All draws come from the one generator.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from synthglass import geometry
from synthglass.config import CameraConfig, Range
from synthglass.scene.furniture import FurnitureItem
from synthglass.scene.room import GlassElement
from synthglass.scene.sampling import UP, Area, BoxArray, bernoulli, point_in_box
from synthglass.scene.types import Box, Camera, Rect
from synthglass.scene.visibility import GlassView, Rects, glass_view

# Image width the coverage test uses; fractions do not depend on it.
_CHECK_WIDTH = 160
_AREA_MARGIN = 0.05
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


def _span(area: Area, point: np.ndarray, direction: np.ndarray) -> tuple[float, float]:
    """(t_in, t_out) of the horizontal ray point + t direction inside `area` (t_in > t_out: never)."""
    t_in, t_out = 0.0, np.inf
    for axis, low, high in ((0, area.x0, area.x1), (2, area.z0, area.z1)):
        if abs(direction[axis]) < 1e-9:
            if not low <= point[axis] <= high:
                return 1.0, 0.0
            continue
        a, b = (low - point[axis]) / direction[axis], (high - point[axis]) / direction[axis]
        t_in, t_out = max(t_in, min(a, b)), min(t_out, max(a, b))
    return t_in, t_out


# A camera may stand this far beyond its glass before it reaches an area (a street behind a kerb).
_MAX_APPROACH = 3.0


def walk_span(areas: list[Area], point: np.ndarray, direction: np.ndarray) -> tuple[float, float]:
    """(nearest, farthest) distance from `point` along horizontal `direction` at which a camera
    stands in one area: the area that reaches farthest among those entered within _MAX_APPROACH
    ((0, 0) if none)."""
    best = (0.0, 0.0)
    for area in areas:
        t_in, t_out = _span(area, point, direction)
        if t_in < t_out and t_in <= _MAX_APPROACH and t_out > best[1]:
            best = (t_in, t_out)
    return best


def free_distance(areas: list[Area], point: np.ndarray, direction: np.ndarray) -> float:
    """The longest horizontal walk from `point` along `direction` inside one area (0 if none)."""
    return walk_span(areas, point, direction)[1]


def look(origin: np.ndarray, heading: float, pitch: float, roll: float, fov: float) -> Camera:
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
    area: Area | None


class _Checker:
    """The acceptance tests of a candidate camera."""

    def __init__(self, config: CameraConfig, areas, elements, items, blockers, rects, accept):
        self.config = config
        self.image = (_CHECK_WIDTH, max(1, round(_CHECK_WIDTH / config.aspect_ratio)))
        self.areas, self.items = areas, items
        self.panes = [pane for element in elements for pane in element.panes]
        self.frames = [box for element in elements for box in element.frames]
        self.blocker_boxes = [shape for shape in blockers if isinstance(shape, Box)]
        self.blocker_rects = [rect for element in elements for rect in element.solids]
        self.blocker_rects += [shape for shape in blockers if isinstance(shape, Rect)]
        self.rects, self.accept = rects, accept
        # Pane arrays for the vectorised clearance test and corners for the coverage test.
        self.pane_center = np.array([p.rect.center for p in self.panes]).reshape(-1, 3)
        self.pane_axes = np.array([[p.rect.axis_u, p.rect.axis_v,
                                    p.rect.normal] for p in self.panes]).reshape(-1, 3, 3)
        self.pane_reach = np.array([[p.rect.half_u + 0.05, p.rect.half_v + 0.05, 0.04 + p.thickness / 2]
                                    for p in self.panes]).reshape(-1, 3)
        self.pane_corners = np.array([p.rect.corners() for p in self.panes]).reshape(-1, 4, 3)
        self.solid_boxes = BoxArray.of(self.frames + self.blocker_boxes)
        self.item_boxes = BoxArray.of([item.bounds for item in items])

    def areas_at(self, point: np.ndarray, height: float) -> list[Area]:
        """Areas whose floor can hold a camera at `height` above it at point's x, z."""
        return [area for area in self.areas if area.contains_xz(point, _AREA_MARGIN)
                and area.floor_y + height < area.ceiling_y - 0.1]

    def clear(self, point: np.ndarray) -> bool:
        # Not in or right against a pane.
        local = np.einsum("pij,pj->pi", self.pane_axes, point - self.pane_center)
        if np.any(np.all(np.abs(local) < self.pane_reach, axis=1)):
            return False
        if self.solid_boxes.contain(point, 0.03).any():
            return False
        return not self.item_boxes.contain(point, 0.1).any()

    def blocked(self, start: np.ndarray, end: np.ndarray) -> list[int]:
        """Indices of furniture items on the segment; -1 when frames or solid structure block it."""
        if self.solid_boxes.crossed_by(start, end).any():
            return [-1]
        if any(_segment_hits_rect(start, end, rect) for rect in self.blocker_rects):
            return [-1]
        return [int(i) for i in np.flatnonzero(self.item_boxes.crossed_by(start, end))]

    def covers(self, camera: Camera, fraction: float) -> bool:
        """Whether the panes together cover at least `fraction` of the image (occlusion and overlaps
        ignored: a cheap upper bound before the ray-cast test)."""
        world_to_camera = camera.world_to_camera()
        K = camera.intrinsics(*self.image)
        depth = np.einsum("pcj,j->pc", self.pane_corners, world_to_camera[2, :3]) + world_to_camera[2, 3]
        total = 0.0
        for k in np.flatnonzero(depth.max(axis=1) > _NEAR):  # panes not wholly behind the camera
            total += image_fraction(self.pane_corners[k], world_to_camera, K, *self.image)
            if total >= fraction:
                return True
        return False

    def view(self, camera: Camera) -> GlassView | None:
        if self.rects is None:
            return None
        return glass_view(camera, *self.rects)


def _pick(rng: np.random.Generator, weights) -> int:
    """An index drawn with probability proportional to `weights` (one draw)."""
    cumulative = np.cumsum(np.asarray(weights, dtype=np.float64))
    index = int(np.searchsorted(cumulative, rng.random() * cumulative[-1], side="right"))
    return min(index, len(cumulative) - 1)


def place_camera(config: CameraConfig, rng: np.random.Generator, areas: list[Area],
                 elements: list[GlassElement], items: list[FurnitureItem], blockers=(),
                 rects: tuple[Rects, Rects] | None = None,
                 accept: Callable[[GlassView], bool] | None = None) -> Placement:
    """Draw camera poses (at most `config.max_attempts`); fall back to a square-on view.

    rects: (opaque, panes) of the whole scene for the ray-cast visibility test (None: skip it);
    blockers: Boxes and Rects of solid structure that can hide the aim point.
    """
    check = _Checker(config, areas, elements, items, list(blockers), rects, accept)
    targets = [element for element in elements if element.target] or elements
    fov = config.fov_x_deg.sample(rng)
    for attempt in range(1, config.max_attempts + 1):
        element = targets[int(rng.integers(len(targets)))]
        pane = element.panes[int(rng.integers(len(element.panes)))]
        side = element.sides[_pick(rng, element.side_weights or [1.0] * len(element.sides))]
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
        if abs(normal[1]) < 0.5:  # wall-like glass: step back along the horizontal normal
            away = np.array([normal[0], 0.0, normal[2]]) / np.hypot(normal[0], normal[2])
            enter, leave = walk_span(areas, aim, away)
            nearest = max(config.distance_to_glass_m.lo, enter + _AREA_MARGIN)
            farthest = min(config.distance_to_glass_m.hi, leave - 0.1)
            if farthest < nearest:
                continue
            distance = Range(nearest, farthest).sample(rng)
            origin = aim + distance * away + distance * np.tan(oblique) * np.cross(UP, away)
            candidates = check.areas_at(origin, camera_height)
        else:  # ceiling-like glass: stand below it (or above a glass floor), off to one side
            turn = rng.uniform(-np.pi, np.pi)
            candidates = check.areas_at(aim, camera_height)
            origin = aim.copy()
        if not candidates:
            continue
        area = candidates[int(rng.integers(len(candidates)))]
        origin[1] = area.floor_y + camera_height
        if abs(normal[1]) >= 0.5:
            gap = abs(aim[1] - origin[1])
            origin += gap * np.tan(oblique) * np.array([np.sin(turn), 0.0, np.cos(turn)])
            if not area.contains_xz(origin, _AREA_MARGIN) or (aim[1] - origin[1]) * normal[1] > 0:
                continue
        if not check.clear(origin):
            continue
        to_aim = aim - origin
        heading = np.arctan2(to_aim[0], to_aim[2])
        if bernoulli(rng, config.along_glass_probability):  # parallel to the glass, towards the aim
            along = element.wall.along if element.wall.along @ to_aim >= 0 else -element.wall.along
            heading = np.arctan2(along[0], along[2])
        camera = look(origin, heading + yaw_jitter, pitch, roll, fov)
        if check.blocked(origin, _sight_end(origin, aim, rect.normal)):
            continue
        if not check.covers(camera, config.min_glass_fraction):
            continue
        view = check.view(camera)
        if view is not None and (view.glass < config.min_glass_fraction
                                 or (accept is not None and not accept(view))):
            continue
        distance = float(abs((origin - rect.center) @ rect.normal))
        info = dict(camera_height_mode=mode, camera_height_m=float(camera_height),
                    camera_pitch_deg=float(np.degrees(pitch)), camera_roll_deg=float(np.degrees(roll)),
                    distance_to_glass_m=distance, oblique_angle_deg=float(np.degrees(oblique)),
                    target_element=element.kind, target_pane_id=pane.id, camera_attempts=attempt,
                    camera_fallback=False, fov_x_deg=float(fov), camera_outside=bool(area.outdoor))
        return Placement(camera, info, [], area)
    return _fallback(config, check, targets, fov)


def _sight_end(origin: np.ndarray, aim: np.ndarray, normal: np.ndarray, stop: float = 0.1) -> np.ndarray:
    """The point of the sight line origin -> aim that is still `stop` metres off the glass's plane,
    so that a grazing line of sight is not blocked by the frames around the aim itself."""
    gap = abs(float((origin - aim) @ normal))
    return origin + max(0.0, (gap - stop) / gap if gap > 0 else 0.0) * (aim - origin)


def _first_hit(point: np.ndarray, direction: np.ndarray, rects: list[Rect]) -> float:
    """Distance along `direction` from `point` to the nearest of `rects` (inf if none)."""
    nearest = np.inf
    for rect in rects:
        denominator = direction @ rect.normal
        if abs(denominator) < 1e-12:
            continue
        t = ((rect.center - point) @ rect.normal) / denominator
        if 1e-6 < t < nearest:
            local = point + t * direction - rect.center
            if abs(local @ rect.axis_u) <= rect.half_u and abs(local @ rect.axis_v) <= rect.half_v:
                nearest = t
    return nearest


def _fallback(config: CameraConfig, check: _Checker, elements: list[GlassElement], fov: float) -> Placement:
    """Square on to the first pane's centre at up to 1 m (not past other glass or walls), or below
    it for ceiling-like glass; furniture in the way is removed."""
    element = elements[0]
    pane = element.panes[0]
    weights = element.side_weights or [1.0] * len(element.sides)
    side = element.sides[int(np.argmax(weights))]
    normal = side * element.wall.inward
    aim = pane.rect.center
    band = config.height_handheld_m
    height = (band.lo + band.hi) / 2
    if abs(normal[1]) < 0.5:
        away = np.array([normal[0], 0.0, normal[2]]) / np.hypot(normal[0], normal[2])
        others = [p.rect for p in check.panes if p is not pane] + check.blocker_rects
        room = min(free_distance(check.areas, aim, away), 0.5 * _first_hit(aim, away, others))
        distance = float(np.clip(min(1.0, 0.6 * room), 0.05, None))
        origin = aim + distance * away
    else:
        origin = aim.copy()
        distance = None
    areas = check.areas_at(origin, 0.0) or check.areas
    area = min(areas, key=lambda a: abs(a.floor_y + height - aim[1]))
    origin[1] = float(np.clip(area.floor_y + height, area.floor_y + 0.1, area.ceiling_y - 0.15))
    to_aim = aim - origin
    pitch = np.arctan2(to_aim[1], np.hypot(to_aim[0], to_aim[2]))
    heading = np.arctan2(to_aim[0], to_aim[2]) if np.hypot(to_aim[0], to_aim[2]) > 1e-6 else 0.0
    camera = look(origin, heading, min(pitch, np.radians(89.0)), 0.0, fov)
    dropped = [i for i, item in enumerate(check.items) if point_in_box(origin, item.bounds, 0.1)]
    dropped += [i for i in check.blocked(origin, _sight_end(origin, aim, pane.rect.normal)) if i >= 0
                and i not in dropped]
    info = dict(camera_height_mode="handheld", camera_height_m=float(origin[1] - area.floor_y),
                camera_pitch_deg=float(np.degrees(pitch)), camera_roll_deg=0.0,
                distance_to_glass_m=float(abs(to_aim @ pane.rect.normal)) if distance is None else distance,
                oblique_angle_deg=0.0, target_element=element.kind, target_pane_id=pane.id,
                camera_attempts=config.max_attempts, camera_fallback=True, fov_x_deg=float(fov),
                camera_outside=bool(area.outdoor))
    return Placement(camera, info, sorted(dropped), area)
