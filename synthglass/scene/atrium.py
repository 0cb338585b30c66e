"""A library or atrium hall: walkways on several levels around a central void, lined with glass
balustrades, under a roof that may be glazed over the void.

The hall is x in [0, width], z in [0, depth], `levels` storeys high. Each upper level is a slab of
four boxes around the void; along the void's four edges stand frameless balustrades of closed
glass slabs in a base channel, with a handrail on top. Balustrades of different levels above the
same edge share one vertical plane (coplanar structures across storeys); the camera stands on the
ground floor or on a walkway, often looking up or across the void.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from synthglass.family_schema import Family, FamilyConfig, IntRange, Range, probability
from synthglass.scene.glazing import Glazing
from synthglass.scene.lighting import LampArea
from synthglass.scene.room import GlassElement, Wall, WallSlots, room_walls, split_wall, window_band
from synthglass.scene.sampling import CLEARANCE, Area, aabb_box, bernoulli
from synthglass.scene.site import Site, finish_scene, room_shell, start_scene
from synthglass.scene.skylight import SkylightConfig, ceiling_glazing, ceiling_pieces
from synthglass.scene.types import Box, Scene, Surface
from synthglass.typed_config import section, setting


@dataclass(frozen=True)
class AtriumConfig:
    """A library or atrium hall: levels of walkways around a central void, glass balustrades."""

    levels: IntRange = setting(IntRange(2, 4), "storeys, the ground floor included", 2, 20)
    level_height_m: Range = setting(Range(3.4, 4.5), "floor to floor", 2.5, 20.0)
    hall_width_m: Range = setting(Range(14.0, 26.0), "hall extent along x", 6.0, 200.0)
    hall_depth_m: Range = setting(Range(14.0, 26.0), "hall extent along z", 6.0, 200.0)
    void_fraction: Range = setting(Range(0.35, 0.6), "void size as a fraction of the hall's width and depth",
                                0.1, 0.9)
    slab_thickness_m: Range = setting(Range(0.25, 0.4), "thickness of the walkway slabs", 0.05, 2.0)
    balustrade_height_m: Range = setting(Range(0.95, 1.15), "height of the glass balustrades", 0.3, 3.0)
    balustrade_pane_width_m: Range = setting(Range(0.9, 1.6), "width of one balustrade pane", 0.2, 10.0)
    handrail_probability: float = probability(0.7, "the balustrades carry a handrail on top")
    balustrade_thickness_m: Range = setting(
        Range(0.01, 0.02), "glass thickness of the balustrades (closed slabs)", 0.0, 0.05, added_later=True)
    roof_glazing_probability: float = probability(0.35, "a glass roof covers the void")
    roof_lantern_probability: float = probability(
        0.3, "a glass roof over a void at least as wide (x) as deep is a pitched lantern (else a flat "
        "grid)", added_later=True)
    window_probability: float = probability(0.5, "the ground floor's outer walls have windows")


@dataclass(frozen=True)
class AtriumFamilyConfig(FamilyConfig):
    """A family of builder atrium."""

    sections: ClassVar[tuple[str, ...]] = ("atrium",)

    atrium: AtriumConfig = section(AtriumConfig, "layout of builder atrium")

    def lowest_ceilings(self) -> list[tuple[str, Range, float]]:
        return [("atrium.level_height_m", self.atrium.level_height_m, self.atrium.slab_thickness_m.hi)]


_X, _Z = np.eye(3)[0], np.eye(3)[2]
_CHANNEL = 0.1  # height of the base channel the glass stands in


def balustrade(glazing: Glazing, wall: Wall, pane_width: float, height: float, handrail: bool,
               name: str) -> GlassElement:
    """Frameless slabs side by side along `wall` (from s = 0 to its length) on a base channel,
    with an optional handrail; panes are coplanar and 15 mm apart."""
    t = glazing.thickness
    count = max(1, int(round(wall.length / pane_width)))
    step = wall.length / count
    frames = [wall.box(0.0, wall.length, CLEARANCE, _CHANNEL, -(t / 2 + 0.03), t / 2 + 0.03)]
    panes = []
    for k in range(count):
        new, holders = glazing.glaze("balustrade", wall, k * step + 0.0075, (k + 1) * step - 0.0075,
                                     _CHANNEL + CLEARANCE, height, frameless=True)
        panes += new
        frames += holders
    if handrail:
        frames.append(wall.box(0.0, wall.length, height + CLEARANCE, height + 0.05, -0.03, 0.03))
    keepouts = [wall.box(0.0, wall.length, 0.0, height + 0.1, -0.4, 0.4)]
    return GlassElement("balustrade", wall, panes, frames, (0.0, wall.length, _CHANNEL, height), None, (1,
                                                                                                        -1),
                        False, keepouts=keepouts, floor_y=float(wall.origin[1]))


def build_atrium_scene(config: AtriumFamilyConfig, rng: np.random.Generator) -> Scene:
    streams, palette, glazing = start_scene(config, rng)
    layout, spec = streams.layout, config.atrium
    width, depth = spec.hall_width_m.sample(layout), spec.hall_depth_m.sample(layout)
    levels, level_height = spec.levels.sample(layout), spec.level_height_m.sample(layout)
    slab = spec.slab_thickness_m.sample(layout)
    height = levels * level_height
    fraction = spec.void_fraction.sample(layout)
    void_w, void_d = min(fraction * width, width - 5.0), min(fraction * depth, depth - 5.0)
    vx0 = layout.uniform(2.5, width - 2.5 - void_w)
    vz0 = layout.uniform(2.5, depth - 2.5 - void_d)
    vx1, vz1 = vx0 + void_w, vz0 + void_d
    rail_height = spec.balustrade_height_m.sample(layout)
    pane_width = spec.balustrade_pane_width_m.sample(layout)
    handrail = bernoulli(layout, spec.handrail_probability)
    thickness = spec.balustrade_thickness_m.sample(layout)
    surfaces: list[Surface] = []
    elements: list[GlassElement] = []
    blockers: list[Box] = []
    areas = [Area(0.0, width, 0.0, depth, 0.0, level_height - slab)]
    lamps = []
    c = CLEARANCE
    strips = [(c, width - c, c, vz0), (c, width - c, vz1, depth - c), (c, vx0, vz0, vz1), (vx1, width - c,
                                                                                           vz0, vz1)]
    for level in range(1, levels):
        top = level * level_height
        for k, (x0, x1, z0, z1) in enumerate(strips):
            box = aabb_box([x0, top - slab, z0], [x1, top, z1])
            surfaces.append(Surface(f"slab{level}_{k}", box, palette.concrete, "shell"))
            blockers.append(box)
            ceiling = level_height * (level + 1) - (slab if level + 1 < levels else 0.0)
            areas.append(Area(x0, x1, z0, z1, top, ceiling))
            lamps.append(LampArea(x0, x1, z0, z1, top - slab))  # lamps under each walkway
        # Balustrades on the walkways' edges, set back 5 cm from the void; each wall's inward
        # normal (side +1) points to its walkway.
        glazing.new_element(slab=True, thickness=thickness)
        inset = 0.05
        edges = [Wall(f"rail{level}_s", [vx1 - inset, top, vz0 - inset], -_X, void_w - 2 * inset,
                      rail_height),
                 Wall(f"rail{level}_n", [vx0 + inset, top, vz1 + inset], _X, void_w - 2 * inset, rail_height),
                 Wall(f"rail{level}_w", [vx0 - inset, top, vz0 + inset], _Z, void_d - 2 * inset, rail_height),
                 Wall(f"rail{level}_e", [vx1 + inset, top, vz1 - inset], -_Z, void_d - 2 * inset,
                      rail_height)]
        for wall in edges:
            elements.append(balustrade(glazing, wall, pane_width, rail_height, handrail, wall.name))

    # Roof: solid, or glazed over the void (flat grid or lantern, as skylights are).
    openings = []
    if bernoulli(layout, spec.roof_glazing_probability):
        kind = "lantern" if void_w >= void_d and bernoulli(layout, spec.roof_lantern_probability) else "grid"
        openings = [(vx0, vx1, vz0, vz1)]
        # An atrium file has no skylight section: its roof is laid out by the skylight defaults.
        roof_elements, roof_rects = ceiling_glazing(glazing, SkylightConfig(), config.panes, layout, kind,
                                                    openings, height, "roof")
        elements += roof_elements
        surfaces += [Surface(f"roof_well{i}", rect, palette.ceiling, "shell") for i,
                     rect in enumerate(roof_rects)]
    lamps += [LampArea(a, b, c0, d, height) for a, b, c0, d in split_wall(width, depth, openings)
              if b - a > 0.35 and d - c0 > 0.35]
    # Walls, with windows on the ground floor.
    walls = room_walls(width, depth, height)
    slots = WallSlots(walls)
    for wall in walls:
        if bernoulli(layout, spec.window_probability):
            glazing.new_element(slab=False)
            window = window_band(layout, config.panes, wall, slots, glazing, 6, level_height - slab)
            if window is not None:
                elements.append(window)
    surfaces += [s for s in room_shell(width, depth, height, walls, elements,
                                       palette) if s.name != "ceiling0"]
    surfaces += [Surface(f"ceiling{i}", rect, palette.ceiling, "shell")
                 for i, rect in enumerate(ceiling_pieces(width, depth, height, openings))]
    ground_y = -config.exterior.ground_below_floor_m.sample(streams.exterior)
    site = Site(surfaces, elements, areas, lamps, (0.0, width, 0.0, depth), ground_y, blockers=blockers,
                info={"hall_size_m": [float(width), float(depth), float(height)], "levels": int(levels),
                      "void_m": [float(void_w), float(void_d)], "roof_glazed": bool(openings),
                      "ground_below_floor_m": float(-ground_y)})
    return finish_scene(config, streams, palette, glazing, site)


FAMILY = Family("atrium", AtriumFamilyConfig, build_atrium_scene)
