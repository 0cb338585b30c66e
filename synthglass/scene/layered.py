"""Glass behind glass: a room crossed by parallel glazed partitions (doors, double doors) and
glass display cases on plinths (closed slabs on every side and on top).

Labels need nothing special (the first pane a ray meets is the pixel's pane); the builder makes
sure of the hard case by accepting only camera views in which enough rays cross two panes.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from synthglass.family_schema import Choice, Family, FamilyConfig, IntRange, Range
from synthglass.scene.furniture import boxes_overlap
from synthglass.scene.glazing import Glazing
from synthglass.scene.materials import Palette
from synthglass.scene.room import GlassElement, Wall, WallSlots, build_elements, partition, room_walls
from synthglass.scene.sampling import CLEARANCE, yaw_rotation
from synthglass.scene.site import finish_scene, room_shell, room_site, start_scene
from synthglass.scene.types import Box, Scene, Surface
from synthglass.typed_config import section, setting
from synthglass.scene.visibility import GlassView


@dataclass(frozen=True)
class LayeredConfig:
    """Glass behind glass: parallel partitions with doors, display cases."""

    layers: IntRange = setting(IntRange(2, 3), "parallel glazed partitions across the room", 0, 6)
    layer_gap_m: Range = setting(Range(0.8, 3.5), "distance between neighbouring partitions", 0.2, 50.0)
    display_cases: IntRange = setting(IntRange(0, 2), "glass display cases on plinths", 0, 20)
    case_width_m: Range = setting(Range(0.6, 1.6), "display case width", 0.1, 10.0)
    case_depth_m: Range = setting(Range(0.4, 0.8), "display case depth", 0.1, 10.0)
    case_height_m: Range = setting(Range(0.4, 1.0), "height of a case's glass", 0.1, 5.0)
    plinth_height_m: Range = setting(Range(0.6, 1.0), "height of a case's plinth", 0.05, 3.0)
    case_thickness_m: Range = setting(Range(0.006, 0.012), "glass thickness of a case (closed slabs)",
                                   0.0, 0.05)
    case_yaw_jitter_rad: Range = setting(
        Range(-0.4, 0.4), "turn of a display case away from the room's axes, in radians", -1.0, 1.0,
        added_later=True)
    exhibits: IntRange = setting(
        IntRange(1, 3), "small objects side by side on a case's plinth (distractors)", 1, 20,
        added_later=True)
    exhibit_size_m: Range = setting(
        Range(0.06, 0.18), "width and depth of an exhibit, drawn separately (kept within its share of "
        "the plinth)", 0.01, 2.0, added_later=True)
    exhibit_height_m: Range = setting(
        Range(0.1, 0.4), "height of an exhibit (at most 0.8 of the case's glass height)", 0.01, 5.0,
        added_later=True)
    outer_wall_elements: Choice = setting(
        Choice.of(window_band=0.7, door=0.3), "kinds of glass element in the room's outer walls, drawn "
        "until panes.count is used up", options=("window_band", "door"), added_later=True)


@dataclass(frozen=True)
class LayeredFamilyConfig(FamilyConfig):
    """A family of builder layered."""

    sections: ClassVar[tuple[str, ...]] = ("room", "layered")

    layered: LayeredConfig = section(LayeredConfig, "layout of builder layered")


# Least fraction of the camera's view in which a ray crosses two panes.
MIN_LAYERED_FRACTION = 0.03


def display_case(glazing: Glazing, config: LayeredConfig, rng: np.random.Generator, base: np.ndarray,
                 yaw: float, size: tuple[float, float, float, float], number: int
                 ) -> tuple[list[GlassElement], Box, Box]:
    """A glass case on a plinth standing at floor point `base`, turned by `yaw`; size = (width,
    depth, glass height, plinth height). Four vertical slabs (front and back span the width, the
    sides fit between them) and a lid resting on them, each CLEARANCE from its neighbours.

    Returns the faces as elements (the lid is no camera target), the plinth and the interior.
    """
    width, depth, glass_height, plinth = size
    glazing.new_element(slab=True, thickness=config.case_thickness_m.sample(rng))
    t = glazing.thickness
    rotation = yaw_rotation(yaw)
    x_axis, z_axis = rotation[:, 0], rotation[:, 2]
    bottom, top = plinth + CLEARANCE, plinth + glass_height
    # (origin, along, length, s0, s1) of each face; inward = along x up points out of the case.
    faces = [
        (base - width / 2 * x_axis + (depth / 2 - t / 2) * z_axis, x_axis, width, 0.0, width),
        (base + width / 2 * x_axis - (depth / 2 - t / 2) * z_axis, -x_axis, width, 0.0, width),
        (base + (width / 2 - t / 2) * x_axis + depth / 2 * z_axis, -z_axis, depth, t + CLEARANCE,
         depth - t - CLEARANCE),
        (base - (width / 2 - t / 2) * x_axis - depth / 2 * z_axis, z_axis, depth, t + CLEARANCE,
         depth - t - CLEARANCE),
    ]
    elements = []
    for origin, along, length, s0, s1 in faces:
        wall = Wall(f"case{number}", origin, along, length, top)
        pane = glazing.pane("display_case", wall, s0, s1, bottom, top)
        elements.append(GlassElement("display_case", wall, [pane], [], (s0, s1, bottom, top), None, (1,),
                                     False, floor_y=float(base[1])))
    corner = base + [0.0, top + CLEARANCE + t / 2, 0.0] - width / 2 * x_axis - depth / 2 * z_axis
    lid = Wall(f"case{number}_lid", corner, x_axis, width, depth, up=z_axis)
    elements.append(GlassElement("display_case", lid, [glazing.pane("display_case", lid, 0.0, width, 0.0,
                                                                    depth)],
                                 [], (0.0, width, 0.0, depth), None, (1, -1), False, floor_y=float(base[1]),
                                 target=False))
    plinth_box = Box(base + [0.0, (plinth + CLEARANCE) / 2, 0.0], rotation,
                     [width / 2 - CLEARANCE, (plinth - CLEARANCE) / 2, depth / 2 - CLEARANCE])
    # The space inside the glass (a camera may not stand there).
    interior = Box(base + [0.0, (plinth + top) / 2, 0.0], rotation,
                   [width / 2 - t - 0.01, (top - plinth) / 2, depth / 2 - t - 0.01])
    return elements, plinth_box, interior


def exhibits(rng: np.random.Generator, config: LayeredConfig, palette: Palette, plinth: Box,
             glass_height: float, number: int) -> list[Surface]:
    """`config.exhibits` small objects standing side by side on a plinth (category "furniture")."""
    surfaces = []
    top = plinth.center[1] + plinth.half_extents[1]
    count = config.exhibits.sample(rng)
    slot = 2 * plinth.half_extents[0] / count
    for k in range(count):
        half = np.array([min(config.exhibit_size_m.sample(rng) / 2, 0.4 * slot), 0.0,
                         min(config.exhibit_size_m.sample(rng) / 2, 0.8 * plinth.half_extents[2])])
        half[1] = min(config.exhibit_height_m.sample(rng) / 2, 0.4 * glass_height)
        local = np.array([-plinth.half_extents[0] + (k + 0.5) * slot, 0.0, 0.0])
        center = plinth.center + plinth.rotation @ local
        center[1] = top + CLEARANCE + half[1]
        material = palette.plastic[k % len(palette.plastic)]
        surfaces.append(Surface(f"exhibit{number}_{k}", Box(center, plinth.rotation, half), material,
                                "furniture"))
    return surfaces


def _accept(view: GlassView) -> bool:
    return view.layered >= MIN_LAYERED_FRACTION


def build_layered_scene(config: LayeredFamilyConfig, rng: np.random.Generator) -> Scene:
    """A room with parallel glazed partitions and display cases; the camera looks through two."""
    streams, palette, glazing = start_scene(config, rng)
    layout, spec = streams.layout, config.layered
    width, depth, height = config.room.sample(layout)
    walls = room_walls(width, depth, height)
    slots = WallSlots(walls)
    across_x = depth >= width  # partitions cross the longer extent, one behind the other
    extent = depth if across_x else width
    elements: list[GlassElement] = []
    layers = spec.layers.sample(layout)
    gaps = [spec.layer_gap_m.sample(layout) for _ in range(max(layers - 1, 0))]
    position = layout.uniform(1.2, max(1.2, extent - 1.2 - sum(gaps)))
    for index in range(layers):
        if position > extent - 1.0:
            break
        glazing.new_element()
        fraction = position / extent
        element = partition(layout, config.panes, width, depth, height, slots, glazing, 12, across_x,
                            (fraction, fraction))
        if element is not None:
            elements.append(element)
        position += gaps[index] if index < len(gaps) else 0.0
    partitions = list(elements)

    surfaces, volumes, keepouts = [], [], []
    for number in range(spec.display_cases.sample(layout)):
        size = (spec.case_width_m.sample(layout), spec.case_depth_m.sample(layout),
                min(spec.case_height_m.sample(layout), height - 0.6), spec.plinth_height_m.sample(layout))
        reach = np.hypot(size[0], size[1]) / 2 + 0.5  # the case and room to walk around it
        if min(width, depth) < 2 * reach + 0.4:
            continue
        blocked = [keepout for element in partitions for keepout in element.keepouts + element.frames]
        for _ in range(8):
            yaw = float(layout.choice([0.0, np.pi / 2]) + spec.case_yaw_jitter_rad.sample(layout))
            base = np.array([layout.uniform(reach + 0.2, width - reach - 0.2), 0.0,
                             layout.uniform(reach + 0.2, depth - reach - 0.2)])
            footprint = Box(base + [0.0, 1.0, 0.0], yaw_rotation(yaw), [size[0] / 2 + 0.5, 1.0,
                                                                        size[1] / 2 + 0.5])
            if not any(boxes_overlap(footprint, other) for other in blocked + keepouts):
                break
        else:
            continue
        case, plinth, volume = display_case(glazing, spec, layout, base, yaw, size, number)
        elements += case
        volumes.append(volume)
        keepouts.append(footprint)
        surfaces.append(Surface(f"plinth{number}", plinth, palette.wood, "shell"))
        if config.randomize.distractors and config.furniture.enabled:
            surfaces += exhibits(streams.distractors, spec, palette, plinth, size[2], number)

    elements = build_elements(layout, glazing, width, depth, height, walls, spec.outer_wall_elements, slots,
                              elements)
    surfaces = room_shell(width, depth, height, walls, elements, palette) + surfaces
    site = room_site(width, depth, height, elements, surfaces, config, streams.exterior)
    site.obstacles += [Box(k.center, k.rotation, k.half_extents - [0.3, 0.0, 0.3]) for k in keepouts]
    site.blockers += volumes
    if len(partitions) >= 2 or volumes:
        site.accept = _accept
    site.info.update(layers=len(partitions), display_cases=len(volumes))
    return finish_scene(config, streams, palette, glazing, site)


FAMILY = Family("layered", LayeredFamilyConfig, build_layered_scene)
