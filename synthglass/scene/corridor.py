"""A corridor with glass partitions and doors: rooms behind glazed walls along one or both sides.

The corridor runs along +z: x in [0, width], z in [0, length]. Rooms of depth `room_depth_m` lie
behind its side walls (x < 0 and x > width), one per bay; a bay's corridor wall is a glazed wall
(`room.glazed_wall`, often with a door) or solid; a glazed one may stand back from the wall line
(`setback_m`: a niche, its own plane, parallel to its neighbours). Cross walls separate the rooms
(and close the niches' sides); their outer walls may have windows; glass doors may close the
corridor's far end. Looking along the corridor, the side glass is nearly parallel to the optical
axis (n_z close to 0) and runs far (large depths).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from synthglass.family_schema import Family, FamilyConfig, IntRange, Range, probability
from synthglass.scene.lighting import LampArea
from synthglass.scene.room import (
    GlassElement, Wall, WallSlots, door_leaves, glazed_wall, split_wall, window_band,
)
from synthglass.scene.sampling import Area, bernoulli
from synthglass.scene.site import Site, finish_scene, start_scene
from synthglass.scene.types import Rect, Scene, Surface
from synthglass.typed_config import section, setting


@dataclass(frozen=True)
class CorridorConfig:
    """A corridor along +z with rooms behind glass partitions on one or both sides."""

    length_m: Range = setting(Range(10.0, 35.0), "corridor length", 4.0, 200.0)
    width_m: Range = setting(Range(1.8, 3.2), "corridor width", 1.0, 20.0)
    height_m: Range = setting(Range(2.6, 3.2), "floor to ceiling", 2.0, 20.0)
    glazed_sides: IntRange = setting(IntRange(1, 2), "sides of the corridor with glazed rooms", 1, 2)
    room_depth_m: Range = setting(Range(3.0, 5.5), "depth of a room behind the corridor wall", 1.5, 50.0)
    bay_width_m: Range = setting(Range(2.5, 5.0), "width of one room along the corridor", 1.5, 50.0)
    glazed_bay_probability: float = probability(0.8, "a room's corridor wall is glazed")
    setback_probability: float = probability(
        0.0, "a glazed room front stands back from the corridor's wall line (a niche: its own plane, "
        "parallel to its neighbours')")
    setback_m: Range = setting(Range(0.15, 0.6), "how far a set-back room front stands behind the wall line",
                            0.01, 5.0)
    end_doors_probability: float = probability(0.6, "glass doors close the corridor's far end")
    window_probability: float = probability(0.5, "a room has a window in its outer wall")
    camera_in_room_probability: float = probability(
        0.3, "the camera views a glazed room front from the room behind it (else from the corridor)",
        added_later=True)


@dataclass(frozen=True)
class CorridorFamilyConfig(FamilyConfig):
    """A family of builder corridor."""

    sections: ClassVar[tuple[str, ...]] = ("corridor",)

    corridor: CorridorConfig = section(CorridorConfig, "layout of builder corridor")

    def lowest_ceilings(self) -> list[tuple[str, Range, float]]:
        return [("corridor.height_m", self.corridor.height_m, 0.0)]


_X, _Y, _Z = np.eye(3)


def _bays(rng: np.random.Generator, length: float, width_range) -> list[tuple[float, float]]:
    """Consecutive (z0, z1) bays covering [0, length]; the last one takes what is left."""
    bays, z = [], 0.0
    while length - z > 1.5 * width_range.lo:
        step = min(width_range.sample(rng), length - z)
        if length - z - step < width_range.lo:
            step = length - z
        bays.append((z, z + step))
        z += step
    if z < length:
        bays.append((z, length))
    return bays


def build_corridor_scene(config: CorridorFamilyConfig, rng: np.random.Generator) -> Scene:
    streams, palette, glazing = start_scene(config, rng)
    layout, spec = streams.layout, config.corridor
    length, width = spec.length_m.sample(layout), spec.width_m.sample(layout)
    height = spec.height_m.sample(layout)
    room_depth = spec.room_depth_m.sample(layout)
    sides = [-1, 1] if spec.glazed_sides.sample(layout) == 2 else [int(layout.choice([-1, 1]))]
    total_budget = config.panes.count.sample(layout)
    elements: list[GlassElement] = []
    shell: list[tuple[str, Rect, object]] = []
    areas = [Area(0.0, width, 0.0, length, 0.0, height)]
    lamps = [LampArea(0.0, width, 0.0, length, height)]
    blockers: list[Rect] = []
    x_min, x_max = 0.0, width
    for side in sides:
        plane_x = 0.0 if side < 0 else width
        bays = _bays(layout, length, spec.bay_width_m)
        budget = max(1, total_budget // len(sides))  # each glazed side gets its share of the panes
        outer_x = plane_x + side * room_depth
        x_min, x_max = min(x_min, outer_x), max(x_max, outer_x)
        # The corridor wall: along +z at x = 0 (inward -x) or along -z at x = width (inward +x),
        # so that side +1 of every element is the room side.
        for number, (z0, z1) in enumerate(bays):
            if side < 0:
                wall = Wall(f"corridor_left{number}", [plane_x, 0.0, z0], _Z, z1 - z0, height)
            else:
                wall = Wall(f"corridor_right{number}", [plane_x, 0.0, z1], -_Z, z1 - z0, height)
            element = None
            if budget > 0 and bernoulli(layout, spec.glazed_bay_probability):
                if spec.setback_probability > 0 and bernoulli(layout, spec.setback_probability):
                    # A niche: the cross walls at the bay's ends close its sides.
                    setback = min(spec.setback_m.sample(layout), room_depth / 3)
                    wall = Wall(wall.name, wall.origin + setback * wall.inward, wall.along, wall.length,
                                height)
                glazing.new_element()
                element = glazed_wall(layout, config.panes, wall, height, glazing, budget)
            if element is not None:
                in_room = spec.camera_in_room_probability
                element.side_weights = (in_room, 1.0 - in_room)
                elements.append(element)
                budget -= len(element.panes)
                blockers += element.solids
            else:
                rect = wall.rect(0.0, wall.length, 0.0, height)
                shell.append((f"{wall.name}_solid", rect, palette.walls))
                blockers.append(rect)
            lo, hi = sorted((plane_x, outer_x))
            areas.append(Area(lo, hi, z0, z1, 0.0, height))
            lamps.append(LampArea(lo, hi, z0, z1, height))
            if number > 0:  # the cross wall between this room and the previous one
                cross = Rect([(lo + hi) / 2, height / 2, z0], _X, _Y, (hi - lo) / 2, height / 2)
                shell.append((f"cross{side}_{number}", cross, palette.walls))
                blockers.append(cross)
        # The rooms' outer wall, with windows kept within single rooms.
        if side < 0:
            outer = Wall("outer_left", [outer_x, 0.0, length], -_Z, length, height)
        else:
            outer = Wall("outer_right", [outer_x, 0.0, 0.0], _Z, length, height)
        slots = WallSlots([outer])
        for z0, _ in bays[1:]:  # keep windows off the cross walls
            s = length - z0 if side < 0 else z0
            slots.reserve(outer, s - 0.3, s + 0.3)
        openings = []
        for _ in bays:
            if bernoulli(layout, spec.window_probability):
                glazing.new_element()
                window = window_band(layout, config.panes, outer, slots, glazing, 4, height)
                if window is not None:
                    window.target = False  # seen in passing; the camera aims at the corridor's glass
                    elements.append(window)
                    openings.append(window.opening)
        shell += [(f"{outer.name}{i}", outer.rect(*piece), palette.walls)
                  for i, piece in enumerate(split_wall(length, height, openings))]

    # End walls: the far one (z = length, facing -z) may hold glass doors in the corridor's width.
    far = Wall("far_end", [x_max, 0.0, length], -_X, x_max - x_min, height)
    near = Wall("near_end", [x_min, 0.0, 0.0], _X, x_max - x_min, height)
    openings = []
    if bernoulli(layout, spec.end_doors_probability):
        glazing.new_element()
        leaves = config.panes.door_leaves.sample(layout)
        frame = config.panes.frame_width_m.hi
        leaf_width = min(config.panes.door_width_m.sample(layout),
                         (width - 0.2 - (leaves + 1) * frame) / leaves)
        door_height = min(config.panes.door_height_m.sample(layout), height - 0.3)
        # Centred in the corridor's stretch of the far wall, s in [x_max - width, x_max].
        s0 = x_max - width + (width - leaves * leaf_width - (leaves + 1) * frame) / 2
        panes, frames, (s0, s1, frame, kick) = door_leaves(layout, config.panes, far, s0, leaves, leaf_width,
                                                           door_height, glazing, (1, -1))
        elements.append(GlassElement("door", far, panes, frames, (s0 + frame, s1 - frame, kick, door_height),
                                     (s0, s1, 0.0, door_height + frame), (1,), True))
        openings.append((s0, s1, 0.0, door_height + frame))
    shell += [(f"far_end{i}", far.rect(*p), palette.walls) for i, p in enumerate(split_wall(far.length,
                                                                                            height,
                                                                                            openings))]
    shell.append(("near_end0", near.rect(0.0, near.length, 0.0, height), palette.walls))
    floor = Rect([(x_min + x_max) / 2, 0.0, length / 2], _Z, _X, length / 2, (x_max - x_min) / 2)
    ceiling = Rect([(x_min + x_max) / 2, height, length / 2], _X, _Z, (x_max - x_min) / 2, length / 2)
    surfaces = [Surface("floor0", floor, palette.floor, "shell"), Surface("ceiling0", ceiling,
                                                                          palette.ceiling, "shell")]
    surfaces += [Surface(name, rect, material, "shell") for name, rect, material in shell]
    ground_y = -config.exterior.ground_below_floor_m.sample(streams.exterior)
    site = Site(surfaces, elements, areas, lamps, (x_min, x_max, 0.0, length), ground_y, blockers=blockers,
                info={"corridor_size_m": [float(width), float(length), float(height)],
                      "glazed_sides": len(sides), "ground_below_floor_m": float(-ground_y)})
    return finish_scene(config, streams, palette, glazing, site)


FAMILY = Family("corridor", CorridorFamilyConfig, build_corridor_scene)
