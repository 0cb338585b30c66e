"""A shop or cafe front in a street, seen from the street (outdoor) or from inside looking out.

World layout: the facade is the plane z = 0 facing the street (z < 0); the shop is x in
[0, shop_width], z in [0, shop_depth] behind it. The facade runs on past the shop (the neighbours)
and up through `storeys_above`, whose windows are backed by shallow rooms. In the street: a
sidewalk (y = 0), a road a kerb lower, the far sidewalk and the buildings opposite, lamp posts and
trees. Shop windows, transom lights and the glass door lie in the facade plane: one plane id, many
panes (the coplanar hard case), as do the upper windows; a recessed entrance adds a door plane
behind the facade and two glass side lights at right angles to it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from synthglass.family_schema import ExteriorConfig, Family, FamilyConfig, IntRange, Range, probability
from synthglass.scene.exterior import tree
from synthglass.scene.lighting import LampArea
from synthglass.scene.materials import Palette
from synthglass.scene.room import GlassElement, Wall, door_leaves, glazed_grid, glazed_wall, split_wall
from synthglass.scene.sampling import CLEARANCE, Area, aabb_box, bernoulli
from synthglass.scene.site import Site, finish_scene, start_scene
from synthglass.scene.types import Box, Material, Rect, Scene, Surface
from synthglass.typed_config import section, setting


@dataclass(frozen=True)
class ShopfrontConfig:
    """A shop or cafe front in a street: facade, shop windows, glass door, the shop behind."""

    shop_width_m: Range = setting(Range(5.0, 12.0), "width of the shop front", 2.0, 100.0)
    shop_depth_m: Range = setting(Range(4.0, 10.0), "depth of the shop behind its front", 2.0, 100.0)
    shop_height_m: Range = setting(Range(3.0, 4.5), "floor to ceiling inside the shop", 2.0, 20.0)
    storeys_above: IntRange = setting(IntRange(0, 4), "storeys of facade above the shop", 0, 50)
    sidewalk_m: Range = setting(Range(2.5, 6.0), "sidewalk width in front of the facade", 1.0, 50.0)
    street_width_m: Range = setting(Range(8.0, 20.0), "distance from the facade to the buildings opposite",
                                 3.0, 200.0)
    window_columns: IntRange = setting(IntRange(1, 4), "shop-window panes beside the door", 1, 20)
    double_door_probability: float = probability(0.5, "the entrance has two door leaves")
    transom_probability: float = probability(0.4, "a row of transom lights runs above the shop windows")
    awning_probability: float = probability(0.3, "an awning (a box) shades the front")
    recess_probability: float = probability(
        0.4, "the entrance is recessed: the door stands behind the facade between glass side lights")
    camera_outside_probability: float = probability(
        0.65, "the camera stands in the street (else inside the shop, looking out)")
    neighbours_m: Range = setting(
        Range(8.0, 20.0), "length of facade (the neighbours' fronts) on either side of the shop", 2.0, 500.0,
        added_later=True)
    storey_height_m: Range = setting(
        Range(2.9, 3.4), "floor to floor height of a storey above the shop", 2.0, 20.0, added_later=True)
    parapet_m: Range = setting(
        Range(0.3, 1.2), "height of the facade above the top storey", 0.0, 20.0, added_later=True)
    fascia_m: Range = setting(
        Range(0.4, 0.9), "height of the fascia between the shop front's glass and the shop's ceiling",
        0.05, 2.0, added_later=True)
    window_sill_m: Range = setting(
        Range(0.2, 0.7), "height of the shop windows' sill above the sidewalk", 0.0, 2.0, added_later=True)
    transom_height_m: Range = setting(
        Range(0.35, 0.6), "height of a row of transom lights", 0.1, 3.0, added_later=True)
    recess_m: Range = setting(
        Range(0.8, 1.6), "how far a recessed entrance's door stands behind the facade", 0.2, 10.0,
        added_later=True)
    upper_window_bay_m: Range = setting(
        Range(2.6, 3.6), "distance between the windows of an upper storey", 0.5, 50.0, added_later=True)
    upper_window_width_m: Range = setting(
        Range(0.9, 1.6), "width of an upper-storey window", 0.2, 20.0, added_later=True)
    upper_window_height_m: Range = setting(
        Range(1.2, 1.7), "height of an upper-storey window (clipped to a metre below the storey's "
        "height)", 0.2, 20.0, added_later=True)
    upper_window_panes: IntRange = setting(
        IntRange(1, 2), "panes side by side in an upper-storey window", 1, 10, added_later=True)
    lit_flat_probability: float = probability(
        0.5, "the room behind an upper-storey window has a ceiling lamp (on at night; with "
        "randomize.lighting false every such room has one)", added_later=True)
    awning_depth_m: Range = setting(
        Range(0.8, 1.6), "how far an awning reaches out over the sidewalk", 0.1, 10.0, added_later=True)
    far_sidewalk_m: Range = setting(
        Range(2.0, 4.0), "width of the sidewalk across the street (at most 6: the street is at least 7 "
        "wider than the near sidewalk)", 0.5, 6.0, added_later=True)


@dataclass(frozen=True)
class ShopfrontFamilyConfig(FamilyConfig):
    """A family of builder shopfront."""

    sections: ClassVar[tuple[str, ...]] = ("shopfront",)

    shopfront: ShopfrontConfig = section(ShopfrontConfig, "layout of builder shopfront")

    def lowest_ceilings(self) -> list[tuple[str, Range, float]]:
        return [("shopfront.shop_height_m", self.shopfront.shop_height_m, 0.0)]


_X, _Y, _Z = np.eye(3)
_KERB = 0.12


def _horizontal(x0, x1, z0, z1, y) -> Rect:
    """An upward-facing rect [x0, x1] x [z0, z1] at height y."""
    return Rect([(x0 + x1) / 2, y, (z0 + z1) / 2], _Z, _X, (z1 - z0) / 2, (x1 - x0) / 2)


def _box_room(x0: float, x1: float, y0: float, y1: float, depth: float, material: Material,
              name: str) -> list[Surface]:
    """A shallow room behind a window: back, sides, floor and ceiling, open towards z = 0."""
    xm, ym, hx, hy = (x0 + x1) / 2, (y0 + y1) / 2, (x1 - x0) / 2, (y1 - y0) / 2
    rects = [Rect([xm, ym, depth], _X, _Y, hx, hy), Rect([x0, ym, depth / 2], _Z, _Y, depth / 2, hy),
             Rect([x1, ym, depth / 2], _Z, _Y, depth / 2, hy), _horizontal(x0, x1, CLEARANCE, depth, y0),
             _horizontal(x0, x1, CLEARANCE, depth, y1)]
    return [Surface(f"{name}_{i}", rect, material, "shell") for i, rect in enumerate(rects)]


def _street(spec: ShopfrontConfig, rng: np.random.Generator, palette: Palette, x_range, sidewalk: float,
            street: float) -> tuple[list[Surface], list[Area]]:
    """Sidewalk, kerb, road and the far sidewalk, with the areas people and cars stand on."""
    x0, x1 = x_range
    far_kerb = -street + spec.far_sidewalk_m.sample(rng)
    surfaces = [
        Surface("sidewalk", _horizontal(x0, x1, -sidewalk, 0.0, 0.0), palette.paving, "shell"),
        Surface("road", _horizontal(x0, x1, far_kerb, -sidewalk, -_KERB), palette.road, "shell"),
        Surface("far_sidewalk", _horizontal(x0, x1, -street - 40.0, far_kerb, 0.0), palette.paving, "shell"),
        Surface("kerb", Rect([(x0 + x1) / 2, -_KERB / 2, -sidewalk], _X, _Y, (x1 - x0) / 2, _KERB / 2),
                palette.concrete, "shell"),
        Surface("far_kerb", Rect([(x0 + x1) / 2, -_KERB / 2, far_kerb], _X, _Y, (x1 - x0) / 2, _KERB / 2),
                palette.concrete, "shell"),
    ]
    areas = [Area(x0 + 2.0, x1 - 2.0, -sidewalk, -0.3, 0.0, 30.0, outdoor=True),
             Area(x0 + 2.0, x1 - 2.0, far_kerb + 0.3, -sidewalk - 0.3, -_KERB, 30.0, outdoor=True,
                  roadway=True)]
    return surfaces, areas


def _street_furniture(config: ExteriorConfig, rng: np.random.Generator, palette: Palette, x_range,
                      sidewalk: float, street: float) -> tuple[list[Surface], list[np.ndarray], list[Box]]:
    """Lamp posts along the kerb, trees between them and the buildings opposite (category
    "exterior"): (surfaces, lamp head points, boxes furniture keeps out of)."""
    x0, x1 = x_range
    surfaces, heads, keepouts = [], [], []
    trees = config.trees.sample(rng)
    spacing = config.street_lamp_spacing_m.sample(rng)
    z = -sidewalk + 0.5
    for k, x in enumerate(np.arange(x0 + rng.uniform(1.0, spacing), x1 - 1.0, spacing)):
        height = config.street_lamp_height_m.sample(rng)
        post = aabb_box([x - 0.06, CLEARANCE, z - 0.06], [x + 0.06, height, z + 0.06])
        arm = aabb_box([x - 0.04, height - 0.08, z + 0.06], [x + 0.04, height, z + 1.2])
        head = aabb_box([x - 0.3, height - 0.2, z + 1.0], [x + 0.3, height - 0.08, z + 1.5])
        surfaces += [Surface(f"lamp_post{k}_{i}", box, palette.metal, "exterior") for i,
                     box in enumerate((post, arm, head))]
        heads.append(np.array([x, height - 0.2, z + 1.25]))
        keepouts.append(aabb_box([x - 0.5, 0.0, z - 0.5], [x + 0.5, height, z + 1.6]))
    for k in range(trees):
        x = rng.uniform(x0 + 2.0, x1 - 2.0)
        bounds = aabb_box([x - 1.5, 0.0, z - 0.6], [x + 1.5, 8.0, z + 0.6])
        if any(np.all(np.abs(bounds.center[[0, 2]] - other.center[[0, 2]]) < bounds.half_extents[[0, 2]]
                      + other.half_extents[[0, 2]]) for other in keepouts):
            continue
        surfaces += tree(config, rng, np.array([x, 0.0, z]), config.street_tree_height_m.sample(rng),
                         palette.foliage, palette.wood, f"street_tree{k}")
        keepouts.append(bounds)
    x = x0
    while x < x1:  # the buildings opposite, side by side
        width = config.opposite_building_width_m.sample(rng)
        height = config.opposite_building_height_m.sample(rng)
        depth = config.opposite_building_depth_m.sample(rng)
        box = aabb_box([x, CLEARANCE, -street - depth], [min(x + width, x1) - 0.01, height, -street])
        surfaces.append(Surface(f"opposite{len(surfaces)}", box,
                                palette.facades[int(rng.integers(len(palette.facades)))],
                                "exterior"))
        x += width
    return surfaces, heads, keepouts


def build_shopfront_scene(config: ShopfrontFamilyConfig, rng: np.random.Generator) -> Scene:
    streams, palette, glazing = start_scene(config, rng)
    layout, spec, panes = streams.layout, config.shopfront, config.panes
    shop_width, shop_depth = spec.shop_width_m.sample(layout), spec.shop_depth_m.sample(layout)
    shop_height = spec.shop_height_m.sample(layout)
    storeys, storey_height = spec.storeys_above.sample(layout), spec.storey_height_m.sample(layout)
    neighbours = spec.neighbours_m.sample(layout)
    x_left, x_right = -neighbours, shop_width + neighbours
    facade_height = shop_height + storeys * storey_height + spec.parapet_m.sample(layout)
    facade = Wall("facade", [x_left, 0.0, 0.0], _X, x_right - x_left, facade_height)  # inward +z: the shop

    # The shop front: piers at both ends, a glass door, shop windows (and transoms) beside it.
    top = shop_height - spec.fascia_m.sample(layout)
    sill = spec.window_sill_m.sample(layout)
    frame, mullion, depth = panes.frame_width_m.sample(layout), panes.mullion_width_m.sample(layout), \
        panes.frame_depth_m.sample(layout)
    transom = bernoulli(layout, spec.transom_probability) and top - sill > 2.2
    transom_y = top - spec.transom_height_m.sample(layout) if transom else top
    leaves = 2 if bernoulli(layout, spec.double_door_probability) else 1
    leaf_width = panes.door_width_m.sample(layout)
    door_height = min(panes.door_height_m.sample(layout), transom_y - frame - 0.05)
    door_total = 2 * panes.frame_width_m.hi + leaves * leaf_width + (leaves - 1) * panes.frame_width_m.hi
    a, b = neighbours + 0.3, neighbours + shop_width - 0.3
    door_s0 = float(layout.choice([a, (a + b - door_total) / 2, b - door_total]))
    elements, openings = [], []
    glazing.new_element(slab=False)  # a sunlit front: thin sheets
    recess = spec.recess_m.sample(layout) if bernoulli(layout, spec.recess_probability) else 0.0
    if recess:  # the door stands in a wall `recess` behind the facade, glass side lights either side
        entrance = Wall("entrance", [x_left + door_s0, 0.0, recess], _X, door_total, top)
        door_panes, door_frames, (e0, e1, door_frame, kick) = door_leaves(
            layout, panes, entrance, 0.0, leaves, leaf_width, door_height, glazing, (1, -1))
        s0, s1 = door_s0, door_s0 + e1
        elements.append(GlassElement("door", entrance, door_panes, door_frames,
                                     (door_frame, e1 - door_frame, kick, door_height), None, (1, -1), True))
        surfaces_recess = [Surface("entrance_head", entrance.rect(0.0, e1,
                                                                  door_height + door_frame + CLEARANCE, top),
                                   palette.walls, "shell"),
                           Surface("entrance_soffit", Rect([x_left + (s0 + s1) / 2, top, recess / 2], _X, _Z,
                                                           (s1 - s0) / 2, recess / 2), palette.ceiling,
                                                           "shell")]
        side_length = recess - panes.frame_depth_m.hi / 2 - 2 * CLEARANCE
        for name, start, along in (("recess_left", [x_left + s0, 0.0, 0.0], _Z),
                                   ("recess_right", [x_left + s1, 0.0, side_length], -_Z)):
            glazing.new_element(slab=False)
            side = glazed_wall(layout, panes, Wall(name, start, along, side_length, top), top, glazing, 3,
                               fill=True, allow_door=False)
            if side is not None:
                elements.append(side)
            else:
                surfaces_recess.append(Surface(name, Wall(name, start, along, side_length, top).rect(
                    0.0, side_length, 0.0, top), palette.walls, "shell"))
        openings.append((s0, s1, 0.0, top))
    else:
        surfaces_recess = []
        door_panes, door_frames, (s0, s1, door_frame, kick) = door_leaves(
            layout, panes, facade, door_s0, leaves, leaf_width, door_height, glazing, (1, -1))
        door_top = door_height + door_frame
        if transom:
            new, holders = glazed_grid(glazing, "window", facade, s0, s1, door_top + CLEARANCE, top, leaves,
                                       1,
                                       door_frame, door_frame, depth)
            door_panes, door_frames = door_panes + new, door_frames + holders
        elements.append(GlassElement("door", facade, door_panes, door_frames,
                                     (s0 + door_frame, s1 - door_frame, kick, top),
                                     (s0, s1, 0.0, top if transom else door_top), (1, -1), True))
        openings.append(elements[-1].opening)
    columns = spec.window_columns.sample(layout)
    spans = [(a, s0 - 0.2), (s1 + 0.2, b)]
    spans = [(p, q) for p, q in spans if q - p > 0.8]
    total = sum(q - p for p, q in spans)
    for p, q in spans:
        glazing.new_element(slab=False)
        count = max(1, round(columns * (q - p) / total))
        window_panes, window_frames = glazed_grid(glazing, "window", facade, p, q, sill, transom_y, count, 1,
                                                  frame,
                                                  mullion, depth)
        if transom:
            new, holders = glazed_grid(glazing, "window", facade, p, q, transom_y + CLEARANCE, top, count, 1,
                                       frame,
                                       mullion, depth)
            window_panes, window_frames = window_panes + new, window_frames + holders
        elements.append(GlassElement("window_band", facade, window_panes, window_frames,
                                     (p + frame, q - frame, sill + frame, top - frame), (p, q, sill, top),
                                     (1, -1), True))
        openings.append((p, q, sill, top))
    outside = spec.camera_outside_probability
    for element in elements:
        element.side_weights = (1.0 - outside, outside)

    # Upper storeys: aligned windows, each backed by a shallow room (some lit at night).
    surfaces, lamp_areas = surfaces_recess, [LampArea(0.0, shop_width, 0.0, shop_depth, shop_height)]
    if storeys:
        bay = spec.upper_window_bay_m.sample(layout)
        window_width = spec.upper_window_width_m.sample(layout)
        window_height = min(spec.upper_window_height_m.sample(layout), storey_height - 1.0)
        # Windows over the shop and a few bays either side (the facade runs on as plain wall).
        centers = np.arange(max(neighbours - 6.0, 1.0) + bay / 2, min(neighbours + shop_width + 6.0,
                                                                      facade.length - 1.0) - bay / 2, bay)
        for storey in range(storeys):
            base = shop_height + storey * storey_height
            glazing.new_element(slab=False)
            for k, center in enumerate(centers):
                w0, w1, y0 = center - window_width / 2, center + window_width / 2, base + 0.9
                new, holders = glazed_grid(glazing, "window", facade, w0, w1, y0, y0 + window_height,
                                           spec.upper_window_panes.sample(layout), 1, 0.05, 0.05, 0.08)
                elements.append(GlassElement("window_band", facade, new, holders, (w0, w1, y0,
                                                                                   y0 + window_height),
                                             (w0, w1, y0, y0 + window_height), (-1,), True))
                openings.append((w0, w1, y0, y0 + window_height))
                x0, x1 = x_left + w0 - 0.3, x_left + w1 + 0.3
                surfaces += _box_room(x0, x1, base + 0.02, base + storey_height - 0.02, 1.5, palette.walls,
                                      f"flat{storey}_{k}")
                # Drawn with the lighting knob off too, so that the layout stream stays as it was.
                if bernoulli(layout, spec.lit_flat_probability) or not config.randomize.lighting:
                    lamp_areas.append(LampArea(x0 + 0.2, x1 - 0.2, 0.2, 1.3, base + storey_height - 0.02))
    surfaces += [Surface(f"facade{i}", facade.rect(*piece), palette.walls, "shell")
                 for i, piece in enumerate(split_wall(facade.length, facade_height, openings))]

    # The shop: floor, ceiling, side and back walls.
    surfaces += [
        Surface("floor0", _horizontal(0.0, shop_width, 0.0, shop_depth, 0.0), palette.floor, "shell"),
        Surface("ceiling0", Rect([shop_width / 2, shop_height, shop_depth / 2], _X, _Z, shop_width / 2,
                                 shop_depth / 2), palette.ceiling, "shell"),
        Surface("shop_back", Rect([shop_width / 2, shop_height / 2, shop_depth], _X, _Y, shop_width / 2,
                                  shop_height / 2), palette.walls, "shell"),
        Surface("shop_left", Rect([0.0, shop_height / 2, shop_depth / 2], _Z, _Y, shop_depth / 2,
                                  shop_height / 2),
                palette.walls, "shell"),
        Surface("shop_right", Rect([shop_width, shop_height / 2, shop_depth / 2], _Z, _Y, shop_depth / 2,
                                   shop_height / 2), palette.walls, "shell"),
    ]
    if bernoulli(layout, spec.awning_probability):
        reach = spec.awning_depth_m.sample(layout)
        awning = aabb_box([-0.2, top + 0.05, -reach], [shop_width + 0.2, top + 0.12, -0.01])
        surfaces.append(Surface("awning", awning, palette.fabric[0], "shell"))

    sidewalk = spec.sidewalk_m.sample(layout)
    street = max(spec.street_width_m.sample(layout), sidewalk + 7.0)  # room for a road and a far sidewalk
    x_range = (x_left, x_right)
    street_surfaces, areas = _street(spec, layout, palette, x_range, sidewalk, street)
    surfaces += street_surfaces
    areas.append(Area(0.0, shop_width, 0.3, shop_depth, 0.0, shop_height))
    heads, keepouts = [], []
    if config.randomize.exterior and config.exterior.enabled:
        scenery, heads, keepouts = _street_furniture(config.exterior, streams.exterior, palette, x_range,
                                                     sidewalk, street)
        surfaces += scenery
    site = Site(surfaces, elements, areas, lamp_areas, (x_left - 5.0, x_right + 5.0, -street - 20.0,
                                                        shop_depth + 5.0),
                -_KERB, own_ground=True, obstacles=keepouts, street_lamp_heads=heads,
                blockers=[s.shape for s in surfaces if s.name.startswith("facade")],
                info={"shop_size_m": [float(shop_width), float(shop_depth), float(shop_height)],
                      "storeys_above": int(storeys), "street_width_m": float(street)})
    return finish_scene(config, streams, palette, glazing, site)


FAMILY = Family("shopfront", ShopfrontFamilyConfig, build_shopfront_scene)
