"""Furniture and distractors made of boxes (tables, chairs, shelves, cabinets, people, plants,
people-sized crates, and in the street benches, bins and cars), placed on the site's floors.

An item is built in its own frame (x across, y up from the floor, z towards its front), then
turned about y and moved onto one `Area`. Items never overlap each other, frames, door swings, a
partition or the site's obstacles, and stand `CLEARANCE` above their floor so that no box face lies
in the floor's plane. Cars go on roadways only (and nothing else does), shelves and cabinets
indoors only.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from synthglass.family_schema import FurnitureConfig, Range, weighted_index
from synthglass.scene.materials import Palette
from synthglass.scene.room import GlassElement
from synthglass.scene.sampling import CLEARANCE, Area, aabb_box, bernoulli, yaw_rotation
from synthglass.scene.types import Box, Material, Surface

_Part = tuple[str, np.ndarray, np.ndarray, Material]  # name, local lo, local hi, material


@dataclass(eq=False)
class FurnitureItem:
    """A placed item: its surfaces and the oriented box that bounds them (for clearance tests)."""

    kind: str
    surfaces: list[Surface]
    bounds: Box


def _part(name: str, lo, hi, material: Material) -> _Part:
    return name, np.asarray(lo, dtype=np.float64), np.asarray(hi, dtype=np.float64), material


def _table(c: FurnitureConfig, rng, palette: Palette, max_height: float) -> list[_Part]:
    w, d, h = c.table_width_m.sample(rng), c.table_depth_m.sample(rng), c.table_height_m.sample(rng)
    top_material = palette.wood if bernoulli(rng, c.table_wood_probability) else palette.plastic[0]
    return [_part("top", [-w / 2, h - 0.03, -d / 2], [w / 2, h, d / 2], top_material),
            *_legs(w / 2, d / 2, 0.06, 0.05, h - 0.03, palette.metal)]


def _legs(half_x: float, half_z: float, inset: float, thickness: float, top: float,
          material: Material) -> list[_Part]:
    """Four square legs from the floor to `top`, `inset` in from the corners of a footprint."""
    legs = []
    for i, (x, z) in enumerate([(-1, -1), (1, -1), (1, 1), (-1, 1)]):
        cx, cz, r = x * (half_x - inset), z * (half_z - inset), thickness / 2
        legs.append(_part(f"leg{i}", [cx - r, CLEARANCE, cz - r], [cx + r, top, cz + r], material))
    return legs


def _chair(c: FurnitureConfig, rng, palette: Palette, max_height: float) -> list[_Part]:
    w, seat = c.chair_width_m.sample(rng), c.chair_seat_height_m.sample(rng)
    back_top = seat + c.chair_back_height_m.sample(rng)
    material = palette.plastic[int(rng.integers(len(palette.plastic)))]
    return [_part("seat", [-w / 2, seat - 0.04, -w / 2], [w / 2, seat, w / 2], material),
            _part("back", [-w / 2, seat, -w / 2], [w / 2, back_top, -w / 2 + 0.04], material),
            *_legs(w / 2, w / 2, 0.03, 0.03, seat - 0.04, palette.metal)]


def _shelf(c: FurnitureConfig, rng, palette: Palette, max_height: float) -> list[_Part]:
    """A bookcase: sides, top, back, boards, and books standing on the boards."""
    w, d = c.shelf_width_m.sample(rng), c.shelf_depth_m.sample(rng)
    h = min(c.shelf_height_m.sample(rng), max_height)
    t = 0.02
    x0, x1, z0, z1 = -w / 2, w / 2, -d / 2, d / 2
    body = palette.wood if bernoulli(rng, c.shelf_wood_probability) else palette.plastic[1]
    parts = [_part("side0", [x0, CLEARANCE, z0], [x0 + t, h - t, z1], body),
             _part("side1", [x1 - t, CLEARANCE, z0], [x1, h - t, z1], body),
             _part("top", [x0, h - t, z0], [x1, h, z1], body),
             _part("back", [x0 + t, CLEARANCE, z0], [x1 - t, h - t, z0 + 0.01], body)]
    levels = max(2, int((h - t) // 0.38))
    spacing = (h - t - CLEARANCE) / levels
    for level in range(levels):
        y = CLEARANCE + level * spacing
        parts.append(_part(f"board{level}", [x0 + t, y, z0 + 0.01], [x1 - t, y + t, z1], body))
        x = x0 + t + c.shelf_first_book_inset_m.sample(rng)
        for book in range(c.shelf_books_per_board.sample(rng)):
            bw, bh = c.book_width_m.sample(rng), c.book_height_m.sample(rng)
            bd = min(c.book_depth_m.sample(rng), d - 0.04)
            if x + bw > x1 - t - 0.01 or t + bh > spacing - 0.01:
                break
            color = palette.fabric[int(rng.integers(len(palette.fabric)))]
            lo, hi = [x, y + t, z0 + 0.02], [x + bw, y + t + bh, z0 + 0.02 + bd]
            parts.append(_part(f"book{level}_{book}", lo, hi, color))
            x += bw + c.shelf_book_gap_m.sample(rng)
    return parts


def _cabinet(c: FurnitureConfig, rng, palette: Palette, max_height: float) -> list[_Part]:
    w, d = c.cabinet_width_m.sample(rng), c.cabinet_depth_m.sample(rng)
    h = min(c.cabinet_height_m.sample(rng), max_height)
    plastic = palette.plastic[int(rng.integers(len(palette.plastic)))]
    material = plastic if bernoulli(rng, c.cabinet_plastic_probability) else palette.wood
    return [_part("body", [-w / 2, CLEARANCE, -d / 2], [w / 2, h, d / 2], material)]


def _person(c: FurnitureConfig, rng, palette: Palette, max_height: float) -> list[_Part]:
    """A standing person: two legs, a torso and a head."""
    height = c.person_height_m.sample(rng)
    legs, torso = 0.47 * height, 0.35 * height
    half_w, half_d = c.person_half_width_m.sample(rng), c.person_half_depth_m.sample(rng)
    trousers, shirt = (palette.fabric[int(i)] for i in rng.integers(len(palette.fabric), size=2))
    skin_tone = np.array([0.6, 0.38, 0.28]) * c.person_skin_brightness.sample(rng)
    skin = palette.fabric[0] if palette.neutral else Material(base_color=tuple(float(v) for v in skin_tone),
                                                               name="skin")
    leg_z = (-half_d + 0.03, half_d - 0.03)
    return [_part("leg0", [-half_w + 0.04, CLEARANCE, leg_z[0]], [-0.02, legs, leg_z[1]], trousers),
            _part("leg1", [0.02, CLEARANCE, leg_z[0]], [half_w - 0.04, legs, leg_z[1]], trousers),
            _part("torso", [-half_w, legs, -half_d], [half_w, legs + torso, half_d], shirt),
            _part("head", [-0.09, legs + torso, -0.1], [0.09, height, 0.1], skin)]


def _plant(c: FurnitureConfig, rng, palette: Palette, max_height: float) -> list[_Part]:
    pot, pot_h = c.plant_pot_width_m.sample(rng), c.plant_pot_height_m.sample(rng)
    crown = pot * c.plant_crown_width_ratio.sample(rng)
    crown_h = min(c.plant_crown_height_m.sample(rng), max_height - pot_h)
    top = pot_h + crown_h
    return [_part("pot", [-pot / 2, CLEARANCE, -pot / 2], [pot / 2, pot_h, pot / 2], palette.plastic[2]),
            _part("crown", [-crown / 2, pot_h, -crown / 2], [crown / 2, top, crown / 2], palette.foliage)]


def _bench(c: FurnitureConfig, rng, palette: Palette, max_height: float) -> list[_Part]:
    w, d, seat = c.bench_width_m.sample(rng), c.bench_depth_m.sample(rng), c.bench_seat_height_m.sample(rng)
    parts = [_part("seat", [-w / 2, seat - 0.05, -d / 2], [w / 2, seat, d / 2], palette.wood),
             _part("back", [-w / 2, seat + 0.1, -d / 2], [w / 2, seat + 0.45, -d / 2 + 0.05], palette.wood)]
    for i, x in enumerate((-w / 2 + 0.1, w / 2 - 0.14)):
        parts.append(_part(f"frame{i}", [x, CLEARANCE, -d / 2], [x + 0.04, seat - 0.05, d / 2],
                           palette.metal))
    return parts


def _bin(c: FurnitureConfig, rng, palette: Palette, max_height: float) -> list[_Part]:
    side, h = c.bin_width_m.sample(rng), c.bin_height_m.sample(rng)
    material = palette.plastic[int(rng.integers(len(palette.plastic)))]
    return [_part("body", [-side / 2, CLEARANCE, -side / 2], [side / 2, h, side / 2], material)]


def _car(c: FurnitureConfig, rng, palette: Palette, max_height: float) -> list[_Part]:
    """A parked car: body, cabin (dark windows) and four wheels; length along local z."""
    w, length, body_h = c.car_width_m.sample(rng), c.car_length_m.sample(rng), c.car_body_height_m.sample(rng)
    paint = Material(base_color=tuple(float(v) for v in c.car_paint_color.sample(rng, 3)), kind="plastic",
                     roughness=0.15, name="car_paint")
    tyre = Material(base_color=(0.02, 0.02, 0.02), name="tyre")
    cabin = Material(base_color=(0.03, 0.035, 0.04), kind="plastic", roughness=0.05, name="car_windows")
    if palette.neutral:
        paint = tyre = cabin = palette.plastic[0]
    parts = [_part("body", [-w / 2, 0.3, -length / 2], [w / 2, body_h, length / 2], paint),
             _part("cabin", [-w / 2 + 0.1, body_h, -length / 4], [w / 2 - 0.1, body_h + 0.5, length / 4],
                   cabin)]
    for i, (x, z) in enumerate([(-1, -1), (1, -1), (1, 1), (-1, 1)]):
        cx, cz = x * (w / 2 - 0.12), z * (length / 2 - 0.7)
        parts.append(_part(f"wheel{i}", [cx - 0.1, CLEARANCE, cz - 0.32], [cx + 0.1, 0.62, cz + 0.32], tyre))
    return parts


def _crate(c: FurnitureConfig, rng, palette: Palette, max_height: float) -> list[_Part]:
    """A people-sized box (a stand-in for a person, a sign or a stack of goods)."""
    w, d, h = c.crate_width_m.sample(rng), c.crate_depth_m.sample(rng), c.crate_height_m.sample(rng)
    material = palette.fabric[int(rng.integers(len(palette.fabric)))]
    return [_part("body", [-w / 2, CLEARANCE, -d / 2], [w / 2, h, d / 2], material)]


INDOOR_ONLY = ("shelf", "cabinet")
ROADWAY_ONLY = ("car",)


_BUILDERS = {"table": _table, "chair": _chair, "shelf": _shelf, "cabinet": _cabinet, "person": _person,
             "plant": _plant, "bench": _bench, "bin": _bin, "car": _car, "crate": _crate}


def _make_parts(config: FurnitureConfig, kind: str, rng, palette: Palette, room_height: float) -> list[_Part]:
    return _BUILDERS[kind](config, rng, palette, room_height - 0.3)


def _footprint(box: Box) -> np.ndarray:
    """(4, 2) xz corners of a box turned about y only."""
    u, w = box.rotation[[0, 2], 0] * box.half_extents[0], box.rotation[[0, 2], 2] * box.half_extents[2]
    c = box.center[[0, 2]]
    return np.stack([c - u - w, c + u - w, c + u + w, c - u + w])


def _polygons_overlap(a: np.ndarray, b: np.ndarray) -> bool:
    """Separating-axis test of two convex quadrilaterals (4, 2)."""
    for polygon in (a, b):
        edges = np.roll(polygon, -1, axis=0) - polygon
        for normal in np.stack([-edges[:, 1], edges[:, 0]], axis=1):
            pa, pb = a @ normal, b @ normal
            if pa.max() <= pb.min() or pb.max() <= pa.min():
                return False
    return True


def boxes_overlap(a: Box, b: Box) -> bool:
    """Overlap of two boxes turned about y only (footprints and height intervals)."""
    if a.center[1] + a.half_extents[1] <= b.center[1] - b.half_extents[1]:
        return False
    if b.center[1] + b.half_extents[1] <= a.center[1] - a.half_extents[1]:
        return False
    return _polygons_overlap(_footprint(a), _footprint(b))


class _Obstacles:
    """Boxes turned about y, with their world bounds kept as arrays for a fast first rejection."""

    def __init__(self, boxes: list[Box]):
        self.boxes: list[Box] = []
        self.lo = np.empty((0, 3))
        self.hi = np.empty((0, 3))
        for box in boxes:
            self.add(box)

    def add(self, box: Box) -> None:
        extent = np.abs(box.rotation) @ box.half_extents
        self.boxes.append(box)
        self.lo = np.vstack([self.lo, box.center - extent])
        self.hi = np.vstack([self.hi, box.center + extent])

    def hit(self, box: Box) -> bool:
        extent = np.abs(box.rotation) @ box.half_extents
        near = np.all((self.lo < box.center + extent) & (box.center - extent < self.hi), axis=1)
        return any(boxes_overlap(box, self.boxes[i]) for i in np.flatnonzero(near))


def _edges(area: Area):
    """The four edges of an area as (start point, unit direction along, unit inward, length)."""
    x0, x1, z0, z1, y = area.x0, area.x1, area.z0, area.z1, area.floor_y
    return [(np.array([x0, y, z0]), np.array([1.0, 0, 0]), np.array([0, 0, 1.0]), x1 - x0),
            (np.array([x1, y, z0]), np.array([0, 0, 1.0]), np.array([-1.0, 0, 0]), z1 - z0),
            (np.array([x1, y, z1]), np.array([-1.0, 0, 0]), np.array([0, 0, -1.0]), x1 - x0),
            (np.array([x0, y, z1]), np.array([0, 0, -1.0]), np.array([1.0, 0, 0]), z1 - z0)]


def _radians(degrees: Range) -> Range:
    return Range(degrees.lo / 180 * np.pi, degrees.hi / 180 * np.pi)


def _item_pose(config: FurnitureConfig, rng, mode: str, half: np.ndarray, areas: list[Area],
               elements: list[GlassElement]) -> tuple[np.ndarray, float, Area] | None:
    """(x, z) of the item's local origin, its yaw and its area for a placement mode (None: no spot)."""
    if mode == "glass":  # just in front of some vertical glass, on a side the camera may view it from
        upright = [e for e in elements if abs(e.wall.up[1]) > 0.99]
        if not upright:
            return None
        element = upright[int(rng.integers(len(upright)))]
        side = element.sides[int(rng.integers(len(element.sides)))]
        s0, s1 = element.glass[:2]
        gap = max(half[0], half[2]) + config.near_glass_gap_m.sample(rng)
        position = element.wall.point(rng.uniform(s0, s1), 0.0, side * gap)
        here = [a for a in areas if a.contains_xz(position) and abs(a.floor_y - element.floor_y) < 0.5]
        if not here:
            return None
        return position[[0, 2]], float(_radians(config.near_glass_yaw_deg).sample(rng)), here[0]
    sizes = np.array([area.size for area in areas])
    area = areas[weighted_index(rng, sizes)]
    if mode == "wall":  # back against an edge of the area, facing into it
        start, along, inward, length = _edges(area)[int(rng.integers(4))]
        if length <= 2 * half[0]:
            return None
        position = start + rng.uniform(half[0], length - half[0]) * along + (half[2] + 0.01) * inward
        return position[[0, 2]], float(np.arctan2(inward[0], inward[2])), area
    heading = rng.choice(np.asarray(config.free_headings_deg) / 180) * np.pi
    yaw = float(heading + config.free_yaw_jitter_rad.sample(rng))
    return np.array([rng.uniform(area.x0, area.x1), rng.uniform(area.z0, area.z1)]), yaw, area


def place_furniture(config: FurnitureConfig, rng: np.random.Generator, palette: Palette, areas: list[Area],
                    elements: list[GlassElement], obstacles: list[Box] = ()) -> list[FurnitureItem]:
    """Up to `config.count` items, each tried at a few poses; items that do not fit are dropped."""
    if not config.enabled or not areas:
        return []
    boxes = [box for element in elements for box in element.frames + element.keepouts] + list(obstacles)
    placed = _Obstacles(boxes)
    items: list[FurnitureItem] = []
    for number in range(config.count.sample(rng)):
        kind = config.kinds.sample(rng)
        allowed = [a for a in areas if (kind in ROADWAY_ONLY) == a.roadway
                   and not (kind in INDOOR_ONLY and a.outdoor)]
        if not allowed:
            continue
        parts = _make_parts(config, kind, rng, palette, min(a.ceiling_y - a.floor_y for a in allowed))
        lo = np.min([p[1] for p in parts], axis=0)
        hi = np.max([p[2] for p in parts], axis=0)
        # Centre the item so that its footprint is symmetric about the local origin.
        shift = np.array([(lo[0] + hi[0]) / 2, 0.0, (lo[2] + hi[2]) / 2])
        half = (hi - lo) / 2
        if bernoulli(rng, config.near_glass_probability):
            mode = "glass"
        else:
            at_wall = kind in ("shelf", "cabinet") or bernoulli(rng, config.wall_probability)
            mode = "wall" if at_wall else "free"
        for _ in range(8):
            pose = _item_pose(config, rng, mode, half, allowed, elements)
            if pose is None:
                continue
            xz, yaw, area = pose
            rotation = yaw_rotation(yaw)
            center = np.array([xz[0], area.floor_y + (lo[1] + hi[1]) / 2, xz[1]])
            bounds = Box(center, rotation, half)
            corners = _footprint(bounds)
            inside = (np.all(corners > np.array([area.x0, area.z0]) + 0.005)
                      and np.all(corners < np.array([area.x1, area.z1]) - 0.005))
            if inside and not placed.hit(bounds):
                break
        else:
            continue
        surfaces = []
        base = np.array([xz[0], area.floor_y, xz[1]])
        for name, part_lo, part_hi, material in parts:
            local = aabb_box(part_lo - shift, part_hi - shift)
            world_center = base + rotation @ local.center
            surfaces.append(Surface(f"{kind}{number}_{name}", Box(world_center, rotation, local.half_extents),
                                    material, "furniture"))
        items.append(FurnitureItem(kind, surfaces, bounds))
        placed.add(bounds)
    return items
