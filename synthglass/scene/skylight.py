"""Skylights and glass ceilings: horizontal (or shallow-pitched) glass above the camera.

Openings are cut into a room's ceiling (`split_wall` in ceiling coordinates: s = x, "y" = z); each
opening has a light well (four walls up to the glass) and a framed grid of panes at its top, flat
(normal straight down: the theta1 = +-pi/2 pole case for a level camera) or, for a lantern, two
slopes meeting at a ridge with stepped gables. `ceiling_glazing` is shared with the atrium roof.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from synthglass.family_schema import Choice, Family, FamilyConfig, IntRange, PanesConfig, Range
from synthglass.scene.glazing import Glazing
from synthglass.scene.lighting import LampArea
from synthglass.scene.room import (
    GlassElement, Wall, WallSlots, build_elements, glazed_grid, room_walls, split_wall,
)
from synthglass.scene.sampling import CLEARANCE
from synthglass.scene.site import finish_scene, room_shell, room_site, start_scene
from synthglass.scene.types import Box, Rect, Scene, Surface
from synthglass.typed_config import section, setting


@dataclass(frozen=True)
class SkylightConfig:
    """Horizontal or shallow-pitched glass above the camera: skylights, glass ceilings, lanterns."""

    kind: Choice = setting(
        Choice.of(grid=0.4, glass_ceiling=0.3, lantern=0.3),
        "grid: separate skylight openings in the ceiling; glass_ceiling: most of the ceiling glazed; "
        "lantern: a pitched two-slope roof light over one opening",
        options=("grid", "glass_ceiling", "lantern"))
    openings: IntRange = setting(IntRange(1, 4), "skylight openings of a grid", 1, 50)
    opening_size_m: Range = setting(Range(1.0, 3.0), "side of a skylight opening", 0.3, 50.0)
    well_depth_m: Range = setting(Range(0.1, 0.6), "depth of the shaft between ceiling and glass", 0.0, 5.0)
    panes_per_side: IntRange = setting(IntRange(1, 3), "panes along each side of an opening", 1, 20)
    lantern_pitch_deg: Range = setting(Range(5.0, 30.0), "slope of a lantern's glass", 1.0, 60.0)
    glass_ceiling_margin_m: Range = setting(
        Range(0.5, 1.5), "solid ceiling between a glass ceiling and the walls (along x and along z, "
        "drawn separately)", 0.1, 20.0, added_later=True)
    outer_wall_elements: Choice = setting(
        Choice.of(window_band=0.8, door=0.2), "kinds of glass element in the room's outer walls, drawn "
        "until panes.count is used up", options=("window_band", "door"), added_later=True)


@dataclass(frozen=True)
class SkylightFamilyConfig(FamilyConfig):
    """A family of builder skylight."""

    sections: ClassVar[tuple[str, ...]] = ("room", "skylight")

    skylight: SkylightConfig = section(SkylightConfig, "layout of builder skylight")


_X, _Y, _Z = np.eye(3)


def ceiling_pieces(width: float, depth: float, height: float, openings) -> list[Rect]:
    """The ceiling of [0, width] x [0, depth] at `height` minus (x0, x1, z0, z1) openings, facing
    down."""
    pieces = split_wall(width, depth, openings)
    return [Rect([(a + b) / 2, height, (c + d) / 2], _X, _Z, (b - a) / 2, (d - c) / 2) for a, b, c,
            d in pieces]


def _well(opening, y0: float, y1: float) -> list[Rect]:
    """The four walls of a light well from y0 up to y1 around an (x0, x1, z0, z1) opening."""
    x0, x1, z0, z1 = opening
    ym, hy = (y0 + y1) / 2, (y1 - y0) / 2
    return [Rect([(x0 + x1) / 2, ym, z0], _X, _Y, (x1 - x0) / 2, hy), Rect([(x0 + x1) / 2, ym, z1], _X, _Y,
                                                                           (x1 - x0) / 2, hy),
            Rect([x0, ym, (z0 + z1) / 2], _Z, _Y, (z1 - z0) / 2, hy), Rect([x1, ym, (z0 + z1) / 2], _Z, _Y,
                                                                           (z1 - z0) / 2, hy)]


def _grid_size(config: PanesConfig, rng, extent: float, per_side: int) -> int:
    return max(per_side, int(np.ceil(extent / 2.0)))


def flat_glazing(glazing: Glazing, config: PanesConfig, rng: np.random.Generator, opening, y: float,
                 per_side: int, name: str) -> GlassElement:
    """A framed grid of horizontal panes over an (x0, x1, z0, z1) opening at height y, its frames
    kept CLEARANCE inside the well's walls; the panes face down (camera below)."""
    x0, x1, z0, z1 = opening
    frame, mullion, depth = (config.frame_width_m.sample(rng), config.mullion_width_m.sample(rng),
                             min(config.frame_depth_m.sample(rng), 0.1))
    wall = Wall(name, np.array([x0 + CLEARANCE, y, z0 + CLEARANCE]), _X, x1 - x0 - 2 * CLEARANCE,
                z1 - z0 - 2 * CLEARANCE, up=_Z)  # inward = x cross z = -y: down into the room
    columns = _grid_size(config, rng, x1 - x0, per_side)
    rows = _grid_size(config, rng, z1 - z0, per_side)
    panes, frames = glazed_grid(glazing, "skylight", wall, 0.0, wall.length, 0.0, wall.height, columns, rows,
                                frame, mullion, depth)
    return GlassElement("skylight", wall, panes, frames, (frame, wall.length - frame, frame,
                                                          wall.height - frame),
                        None, (1,), True)


def lantern(glazing: Glazing, config: PanesConfig, rng: np.random.Generator, opening, y: float, pitch: float,
            per_side: int, name: str) -> tuple[list[GlassElement], list[Rect]]:
    """Two glass slopes rising at `pitch` from the long (x) sides of an opening to a ridge beam, and
    stepped gables closing the ends (strips whose tops stay under the slopes): (elements, gables)."""
    x0, x1, z0, z1 = opening
    ridge_z, half_span = (z0 + z1) / 2, (z1 - z0) / 2
    ridge_half = 0.05
    # Each slope stops short of the ridge beam, so the two never come near each other.
    slope = (half_span - ridge_half - CLEARANCE) / np.cos(pitch)
    frame, mullion, depth = config.frame_width_m.sample(rng), config.mullion_width_m.sample(rng), 0.06
    columns = _grid_size(config, rng, x1 - x0, per_side)
    elements = []
    for sign, start_z in ((1.0, z0 + CLEARANCE), (-1.0, z1 - CLEARANCE)):
        up = np.array([0.0, np.sin(pitch), sign * np.cos(pitch)])  # up the slope, towards the ridge
        along = _X if sign > 0 else -_X  # so that inward = along x up faces down into the room
        origin = np.array([x0 + CLEARANCE if sign > 0 else x1 - CLEARANCE, y, start_z])
        wall = Wall(f"{name}_slope{int(sign > 0)}", origin, along, x1 - x0 - 2 * CLEARANCE, slope, up=up)
        panes, frames = glazed_grid(glazing, "skylight", wall, 0.0, wall.length, 0.0, wall.height, columns, 1,
                                    frame, mullion, depth)
        elements.append(GlassElement("skylight", wall, panes, frames,
                                     (frame, wall.length - frame, frame, wall.height - frame), None, (1,),
                                     True))
    rise = half_span * np.tan(pitch)
    beam = Box(np.array([(x0 + x1) / 2, y + rise - 0.04, ridge_z]), np.eye(3),
               [(x1 - x0) / 2 - 2 * CLEARANCE, 0.06, ridge_half])  # ends clear of the rails' ends
    elements[0].frames.append(beam)
    gables = []
    steps = 6
    for x in (x0, x1):  # in the planes of the well's end walls, CLEARANCE off the slopes' frames
        for k in range(steps - 1):
            bottom, top = y + rise * k / steps, y + rise * (k + 1) / steps
            half = half_span * (1 - (k + 1) / steps)
            gables.append(Rect([x, (bottom + top) / 2, ridge_z], _Z, _Y, half, (top - bottom) / 2))
    return elements, gables


def ceiling_glazing(glazing: Glazing, spec: SkylightConfig, panes: PanesConfig, rng: np.random.Generator,
                    kind: str, openings, y: float, name: str) -> tuple[list[GlassElement], list[Rect]]:
    """Glazing over each opening of a ceiling at y: flat grids on light wells, or one lantern, laid
    out by `spec` with the panes of `panes`. Returns (elements, well and gable rects)."""
    elements, rects = [], []
    for number, opening in enumerate(openings):
        glazing.new_element(slab=False)  # sunlit from above: thin sheets (slabs block direct sun)
        well = spec.well_depth_m.sample(rng)
        per_side = spec.panes_per_side.sample(rng)
        top = y + max(well, 0.02)
        rects += _well(opening, y, top)
        if kind == "lantern":
            new, gables = lantern(glazing, panes, rng, opening, top,
                                  np.radians(spec.lantern_pitch_deg.sample(rng)),
                                  per_side, f"{name}{number}")
            elements += new
            rects += gables
        else:
            elements.append(flat_glazing(glazing, panes, rng, opening, top, per_side,
                                         f"{name}{number}"))
    return elements, rects


def _openings(rng: np.random.Generator, spec: SkylightConfig, kind: str, width: float, depth: float):
    """Disjoint (x0, x1, z0, z1) ceiling openings at least 0.5 m from the walls and each other."""
    if kind == "glass_ceiling":
        mx, mz = spec.glass_ceiling_margin_m.sample(rng, 2)
        return [(mx, width - mx, mz, depth - mz)]
    count = 1 if kind == "lantern" else spec.openings.sample(rng)
    openings = []
    for _ in range(count * 6):
        if len(openings) == count:
            break
        sx = min(spec.opening_size_m.sample(rng) * (1.6 if kind == "lantern" else 1.0), width - 1.0)
        sz = min(spec.opening_size_m.sample(rng), depth - 1.0, sx)
        x0, z0 = rng.uniform(0.5, width - 0.5 - sx), rng.uniform(0.5, depth - 0.5 - sz)
        candidate = (x0, x0 + sx, z0, z0 + sz)
        if all(candidate[1] + 0.5 < o[0] or o[1] + 0.5 < candidate[0] or candidate[3] + 0.5 < o[2]
               or o[3] + 0.5 < candidate[2] for o in openings):
            openings.append(candidate)
    return openings or [(width / 2 - 0.6, width / 2 + 0.6, depth / 2 - 0.6, depth / 2 + 0.6)]


def build_skylight_scene(config: SkylightFamilyConfig, rng: np.random.Generator) -> Scene:
    """A room whose ceiling has skylights, a glass ceiling or a lantern, and maybe windows."""
    streams, palette, glazing = start_scene(config, rng)
    layout, spec = streams.layout, config.skylight
    width, depth, height = config.room.sample(layout)
    kind = spec.kind.sample(layout)
    openings = _openings(layout, spec, kind, width, depth)
    elements, rects = ceiling_glazing(glazing, spec, config.panes, layout, kind, openings, height, "skylight")
    walls = room_walls(width, depth, height)
    elements = build_elements(layout, glazing, width, depth, height, walls, spec.outer_wall_elements,
                              WallSlots(walls), elements)
    surfaces = [s for s in room_shell(width, depth, height, walls, elements, palette) if s.name != "ceiling0"]
    surfaces += [Surface(f"ceiling{i}", rect, palette.ceiling, "shell")
                 for i, rect in enumerate(ceiling_pieces(width, depth, height, openings))]
    surfaces += [Surface(f"well{i}", rect, palette.ceiling, "shell") for i, rect in enumerate(rects)]
    site = room_site(width, depth, height, elements, surfaces, config, streams.exterior)
    # Lamps on the ceiling around the openings (never under the glass, where they would hide it).
    site.lamp_areas = [LampArea(a, b, c, d, height) for a, b, c, d in split_wall(width, depth, openings)
                       if b - a > 0.35 and d - c > 0.35]
    site.info.update(skylight_kind=kind, skylight_openings=len(openings))
    return finish_scene(config, streams, palette, glazing, site)


FAMILY = Family("skylight", SkylightFamilyConfig, build_skylight_scene)


__all__ = ["FAMILY", "SkylightConfig", "SkylightFamilyConfig", "build_skylight_scene", "ceiling_glazing",
           "ceiling_pieces"]
