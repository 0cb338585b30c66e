"""Camera placement: aim at a pane from a handheld or robot height until glass is in view.

Each attempt draws a glass element, a pane, a side, a height band, a distance to the glass, an
oblique angle and yaw/pitch/roll. Wall-like glass (a normal within 60 degrees of horizontal) is
approached horizontally along its normal; ceiling-like glass (skylights) is looked up at from the
floor below it. A pose is kept when the camera stands in one of the site's `Area`s, clear of panes,
frames, blockers and furniture, sees the aim point unobstructed, the panes cover at least
`min_glass_fraction` of the image, and a ray-cast grid confirms that much glass really is the first
thing seen (plus the builder's own `accept` test). All draws come from the one generator.

A scene may demand a view of several glass planes (`multi_plane_probability`, corner and oblique
views). Its first `multi_plane_attempts` draws pair the aim point on wall-like glass with a point
on a pane of another plane (nearer panes likelier, both facing a side a camera may take) and step
back from the middle of that chord, far enough for both points to fit in the view; under ceiling
glass they turn the optical axis towards such a pane instead. Those draws are kept only when
enough distinct planes are the first hit of some ray of the grid: `multi_plane_min` at first, one
fewer after each equal share of the draws down to two; later draws accept one plane again.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from synthglass import geometry
from synthglass.family_schema import CameraConfig, Range, weighted_index
from synthglass.scene.furniture import FurnitureItem
from synthglass.scene.raycast import RectSet, intersect_rays
from synthglass.scene.room import GlassElement
from synthglass.scene.sampling import UP, Area, BoxArray, bernoulli, point_in_box
from synthglass.scene.types import Box, Camera, Rect
from synthglass.scene.visibility import T_MIN, GlassView, glass_view, nearest_hits, plane_indices

# Image width the coverage test uses; fractions do not depend on it.
_CHECK_WIDTH = 160
_AREA_MARGIN = 0.05
_NEAR = 1e-3
# A view of two planes keeps its two aim points within this fraction of the horizontal field of view.
_PAIR_SPREAD = 0.9


def image_fraction(corners_world: np.ndarray, world_to_camera: np.ndarray, K: np.ndarray, width: int,
                   height: int) -> float:
    """Fraction of the image a planar polygon (N, 3, world) covers in front of the camera."""
    polygon = geometry.transform_points(world_to_camera, corners_world)
    polygon = geometry.clip_polygon(polygon, np.array([0.0, 0.0, 1.0]), -_NEAR)
    if len(polygon) < 3:
        return 0.0
    uv = geometry.project_points(K, polygon)
    for normal, offset in (((1, 0), 0.5), ((-1, 0), width - 0.5), ((0, 1), 0.5), ((0, -1), height - 0.5)):
        uv = geometry.clip_polygon(uv, np.array(normal, dtype=np.float64), offset)
        if len(uv) < 3:
            return 0.0
    x, y = uv[:, 0], uv[:, 1]
    area = 0.5 * abs(float(x @ np.roll(y, -1) - y @ np.roll(x, -1)))
    return area / (width * height)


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
        self.blocker_set = RectSet.from_rects(self.blocker_rects)
        self.rects, self.accept = rects, accept
        # Pane arrays for the vectorised clearance test and corners for the coverage test.
        self.pane_center = np.array([p.rect.center for p in self.panes]).reshape(-1, 3)
        axes_u = np.array([p.rect.axis_u for p in self.panes]).reshape(-1, 3)
        axes_v = np.array([p.rect.axis_v for p in self.panes]).reshape(-1, 3)
        self.pane_axes = np.stack([axes_u, axes_v, np.cross(axes_u, axes_v)], axis=1)
        self.pane_reach = np.array([[p.rect.half_u + 0.05, p.rect.half_v + 0.05, 0.04 + p.thickness / 2]
                                    for p in self.panes]).reshape(-1, 3)
        self.pane_corners = np.array([p.rect.corners() for p in self.panes]).reshape(-1, 4, 3)
        self.pane_index = {id(pane): index for index, pane in enumerate(self.panes)}
        self.pane_half = np.array([[p.rect.half_u, p.rect.half_v] for p in self.panes]).reshape(-1, 2)
        self.wall_like = np.abs(self.pane_axes[:, 2, 1]) < 0.5
        # The side a camera may take of each pane: its element's inward normal, front (+1) and back (-1).
        self.pane_inward = np.array([e.wall.inward for e in elements for _ in e.panes]).reshape(-1, 3)
        self.pane_front = np.array([1 in e.sides for e in elements for _ in e.panes], dtype=bool)
        self.pane_back = np.array([-1 in e.sides for e in elements for _ in e.panes], dtype=bool)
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
        # The segment is the ray start + t (end - start), 0 < t <= 1.
        if (self.blocker_set.hit_matrix(start, (end - start)[None]) <= 1.0).any():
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

    def planes_from(self, viewpoint: np.ndarray) -> np.ndarray:
        """The plane of each pane seen from `viewpoint` (the owners of the scene's pane rects index
        these panes): the labels' plane ids, less one, for a camera there."""
        return plane_indices(self.panes, viewpoint)

    def view(self, camera: Camera) -> GlassView | None:
        if self.rects is None:
            return None
        return glass_view(camera, *self.rects, plane_of_pane=self.planes_from(camera.origin))

    def other_plane_point(self, rng: np.random.Generator, pane, origin: np.ndarray, aim: np.ndarray,
                          fov_deg: float) -> np.ndarray | None:
        """The centre of a pane on another plane than `pane`'s, less than the field of view away
        from `aim` as `origin` sees them (horizontally), that `origin` sees directly (no opaque
        surface and no glass of a third plane before it); nearer ones likelier: weight
        1 / (1 + distance). None (and no draw) when there is none or no ray-cast test."""
        if self.rects is None:
            return None
        pane_plane = self.planes_from(origin)
        own_plane = pane_plane[self.pane_index[id(pane)]]
        others = np.flatnonzero(pane_plane != own_plane)
        to_aim = aim - origin
        directions = self.pane_center[others] - origin  # the centre is at t = 1
        turn = np.arctan2(directions[:, 0], directions[:, 2]) - np.arctan2(to_aim[0], to_aim[2])
        within = np.abs((turn + np.pi) % (2 * np.pi) - np.pi) < np.radians(fov_deg)
        others, directions = others[within], directions[within]
        if len(others) == 0:
            return None
        opaque, panes = self.rects
        opaque_t, _ = nearest_hits(opaque.in_cone(origin, directions), origin, directions)
        pane_t = panes.hit_matrix(origin, directions, T_MIN)
        other_glass = pane_plane[panes.primitive][None, :] != pane_plane[others][:, None]
        before = np.where(other_glass, pane_t, np.inf).min(axis=1, initial=np.inf)
        seen = others[(opaque_t > 1.0 - 1e-6) & (before > 1.0 - 1e-6)]
        if len(seen) == 0:
            return None
        distance = np.linalg.norm(self.pane_center[seen] - origin, axis=1)
        return self.pane_center[seen[weighted_index(rng, 1.0 / (1.0 + distance))]]

    def pair_point(self, rng: np.random.Generator, pane, aim: np.ndarray, away: np.ndarray, extent: float,
                   spread: float, farthest: float) -> tuple[np.ndarray, np.ndarray] | None:
        """A point on a wall-like pane of another plane than `pane`'s, for a view of both.

        Candidates are the panes whose point nearest to `aim` makes a chord (horizontally) whose
        normal `across`, taken on the side of `away` (the aimed glass's camera side), faces both
        panes on a side a camera may take, and which fits in `spread` degrees of view from at most
        `farthest` metres. One is drawn with weight 1 / (1 + chord length)^2, the point moved up to
        `extent` of its half sizes from that nearest point. Returns (point, across); None when
        there is no candidate or the moved point breaks the rules.
        """
        # Planes as a camera on the aimed glass's side sees them (a slab's plane is its face there).
        pane_plane = self.planes_from(aim + away)
        own_plane = pane_plane[self.pane_index[id(pane)]]
        others = np.flatnonzero((pane_plane != own_plane) & self.wall_like)
        if len(others) == 0:
            return None

        def chords(points: np.ndarray, index: np.ndarray):
            chord = (points - aim) * np.array([1.0, 0.0, 1.0])
            length = np.hypot(chord[:, 0], chord[:, 2])
            across = np.cross(UP, chord / np.maximum(length, 1e-12)[:, None])
            across *= np.where(across @ away < 0, -1.0, 1.0)[:, None]
            facing = np.einsum("ij,ij->i", self.pane_inward[index], across)
            sides_ok = ((facing > 0.1) & self.pane_front[index]) | ((facing < -0.1) & self.pane_back[index])
            ok = (length > 0.05) & (across @ away >= 0.1) & sides_ok
            ok &= 0.5 * length / np.tan(np.radians(0.5 * spread)) <= farthest
            return ok, length, across

        axes, half = self.pane_axes[others], self.pane_half[others]
        local = aim - self.pane_center[others]
        u = np.clip(np.einsum("ij,ij->i", local, axes[:, 0]), -half[:, 0], half[:, 0])
        v = np.clip(np.einsum("ij,ij->i", local, axes[:, 1]), -half[:, 1], half[:, 1])
        nearest = self.pane_center[others] + u[:, None] * axes[:, 0] + v[:, None] * axes[:, 1]
        ok, length, _ = chords(nearest, others)
        if not ok.any():
            return None
        chosen = weighted_index(rng, np.where(ok, 1.0 / (1.0 + length) ** 2, 0.0))
        a, b = rng.uniform(-1.0, 1.0, 2) * extent
        index, (half_u, half_v) = others[chosen], half[chosen]
        u = np.clip(u[chosen] + a * half_u, -half_u, half_u)
        v = np.clip(v[chosen] + b * half_v, -half_v, half_v)
        point = self.pane_center[index] + u * axes[chosen, 0] + v * axes[chosen, 1]
        ok, _, across = chords(point[None, :], np.array([index]))
        return (point, across[0]) if ok[0] else None


def place_camera(config: CameraConfig, rng: np.random.Generator, areas: list[Area],
                 elements: list[GlassElement], items: list[FurnitureItem], blockers=(),
                 rects: tuple[RectSet, RectSet] | None = None,
                 accept: Callable[[GlassView], bool] | None = None) -> Placement:
    """Draw camera poses (at most `config.max_attempts`); fall back to a square-on view.

    rects: (opaque, panes) of the whole scene for the ray-cast visibility test (None: skip it);
    blockers: Boxes and Rects of solid structure that can hide the aim point.
    """
    check = _Checker(config, areas, elements, items, list(blockers), rects, accept)
    targets = [element for element in elements if element.target] or elements
    fov = config.fov_x_deg.sample(rng)
    # Planes the view must show in its first multi_plane_attempts draws (no draw when never asked).
    wanted = 1
    if config.multi_plane_probability > 0 and bernoulli(rng, config.multi_plane_probability):
        wanted = config.multi_plane_min.sample(rng)
    if rects is None:
        wanted = 1  # no ray-cast test to count planes with
    # At most the planes there are (as seen from the middle of the first area; each view then
    # counts the planes from its own camera).
    first = areas[0]
    middle = np.array([first.x0 + first.x1, first.floor_y + first.ceiling_y, first.z0 + first.z1]) / 2
    wanted = min(wanted, int(len(set(check.planes_from(middle).tolist()))))
    for attempt in range(1, config.max_attempts + 1):
        demand = _planes_demanded(wanted, attempt, config.multi_plane_attempts)
        element = targets[int(rng.integers(len(targets)))]
        pane = element.panes[int(rng.integers(len(element.panes)))]
        side = element.sides[weighted_index(rng, element.side_weights or [1.0] * len(element.sides))]
        mode = config.height_mode.sample(rng)
        handheld = mode == "handheld"
        camera_height = (config.height_handheld_m if handheld else config.height_robot_m).sample(rng)
        pitch = np.radians((config.pitch_handheld_deg if handheld else config.pitch_robot_deg).sample(rng))
        roll = np.radians(config.roll_deg.sample(rng))
        yaw_jitter = np.radians(config.yaw_jitter_deg.sample(rng))
        oblique = np.radians(config.oblique_angle_deg.sample(rng))
        extent = config.aim_extent.sample(rng)
        along_glass = bernoulli(rng, config.along_glass_probability)
        a, b = rng.uniform(-1.0, 1.0, 2) * extent
        rect = pane.rect
        aim = rect.center + a * rect.half_u * rect.axis_u + b * rect.half_v * rect.axis_v
        normal = side * element.wall.inward
        look_at, second = aim, None
        if abs(normal[1]) < 0.5:  # wall-like glass: step back along the horizontal normal
            away = np.array([normal[0], 0.0, normal[2]]) / np.hypot(normal[0], normal[2])
            least = 0.0
            if demand > 1 and not along_glass:  # step back from a chord to another plane's pane
                spread = _PAIR_SPREAD * fov
                pair = check.pair_point(rng, pane, aim, away, extent, spread, config.distance_to_glass_m.hi)
                if pair is not None:  # (else an ordinary view, which may still show several planes)
                    second, away = pair
                    look_at = (aim + second) / 2
                    # Far enough for the chord to span `spread` of the view square on (less obliquely).
                    least = 0.5 * float(np.hypot(*(second - aim)[[0, 2]])) / np.tan(np.radians(0.5 * spread))
            enter, leave = walk_span(areas, look_at, away)
            nearest = max(config.distance_to_glass_m.lo, least, enter + _AREA_MARGIN)
            farthest = min(config.distance_to_glass_m.hi, leave - 0.1)
            if farthest < nearest:
                continue
            distance = Range(nearest, farthest).sample(rng)
            origin = look_at + distance * away + distance * np.tan(oblique) * np.cross(UP, away)
            if second is not None and _horizontal_angle(aim - origin, second - origin) > _PAIR_SPREAD * fov:
                continue  # the two points do not fit side by side in the image
            candidates = check.areas_at(origin, camera_height)
        else:  # ceiling-like glass: stand below it (or above a glass floor), off to one side
            heading_range = config.overhead_offset_heading_deg
            # Drawn in radians, and also where fixed, so that the later draws do not shift.
            turn = rng.uniform(np.radians(heading_range.lo), np.radians(heading_range.hi))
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
        to_look = look_at - origin
        heading = np.arctan2(to_look[0], to_look[2])
        if along_glass:  # parallel to the glass, towards the aim
            along = element.wall.along if element.wall.along @ to_aim >= 0 else -element.wall.along
            heading = np.arctan2(along[0], along[2])
        elif demand > 1 and second is None:  # under ceiling glass: turn towards another plane's pane
            second = check.other_plane_point(rng, pane, origin, aim, fov)
            if second is None:
                continue
            turned = to_aim + config.second_aim_weight.sample(rng) * (second - aim)
            if np.hypot(turned[0], turned[2]) > 1e-6:
                heading = np.arctan2(turned[0], turned[2])
        camera = look(origin, heading + yaw_jitter, pitch, roll, fov)
        if check.blocked(origin, _sight_end(origin, aim, rect.normal)):
            continue
        if not check.covers(camera, config.min_glass_fraction):
            continue
        view = check.view(camera)
        if view is not None and (view.glass < config.min_glass_fraction or view.planes < demand
                                 or (accept is not None and not accept(view))):
            continue
        distance = float(abs((origin - rect.center) @ rect.normal))
        info = dict(camera_height_mode=mode, camera_height_m=float(camera_height),
                    camera_pitch_deg=float(np.degrees(pitch)), camera_roll_deg=float(np.degrees(roll)),
                    distance_to_glass_m=distance, oblique_angle_deg=float(np.degrees(oblique)),
                    target_element=element.kind, target_pane_id=pane.id, camera_attempts=attempt,
                    camera_fallback=False, fov_x_deg=float(fov), camera_outside=bool(area.outdoor),
                    camera_planes_wanted=int(demand),
                    camera_planes_seen=None if view is None else int(view.planes))
        return Placement(camera, info, [], area)
    return _fallback(config, check, targets, fov)


def _planes_demanded(wanted: int, attempt: int, attempts: int) -> int:
    """Planes draw `attempt` (from 1) must show: `wanted` at first, one fewer after each equal share
    of the `attempts` draws down to 2 in the last share, then 1."""
    if wanted <= 1 or attempt > attempts:
        return 1
    return wanted - (attempt - 1) * (wanted - 1) // attempts


def _horizontal_angle(a: np.ndarray, b: np.ndarray) -> float:
    """Degrees between the horizontal parts of two directions."""
    turn = np.arctan2(a[0], a[2]) - np.arctan2(b[0], b[2])
    return float(np.degrees(abs((turn + np.pi) % (2 * np.pi) - np.pi)))


def _sight_end(origin: np.ndarray, aim: np.ndarray, normal: np.ndarray, stop: float = 0.1) -> np.ndarray:
    """The point of the sight line origin -> aim that is still `stop` metres off the glass's plane,
    so that a grazing line of sight is not blocked by the frames around the aim itself."""
    gap = abs(float((origin - aim) @ normal))
    return origin + max(0.0, (gap - stop) / gap if gap > 0 else 0.0) * (aim - origin)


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
        others = RectSet.from_rects([p.rect for p in check.panes if p is not pane] + check.blocker_rects)
        nearest_other = float(intersect_rays(others, aim, away, T_MIN).t)  # inf when nothing is hit
        room = min(free_distance(check.areas, aim, away), 0.5 * nearest_other)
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
                camera_outside=bool(area.outdoor), camera_planes_wanted=1, camera_planes_seen=None)
    return Placement(camera, info, sorted(dropped), area)
