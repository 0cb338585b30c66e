"""Meeting-room glass boxes standing in an open-plan room: glass walls meeting at right angles.

Each box is four walls on a rectangle; `glass_sides` of them are glazed walls (`room.glazed_wall`,
one with a door), the rest solid. The sides stop short of the corners by half a frame depth, so
that their frames never overlap, and the corner is a post or an open butt joint. A box reaches
the room's ceiling or has its own solid ceiling with its own lamp.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from synthglass.family_schema import Choice, Family, FamilyConfig, IntRange, Range, probability
from synthglass.scene.glazing import Glazing
from synthglass.scene.lighting import LampArea
from synthglass.scene.materials import Palette
from synthglass.scene.room import (
    GlassElement, PartitionStyle, Wall, WallSlots, build_elements, glazed_wall, room_walls,
)
from synthglass.scene.sampling import CLEARANCE, aabb_box, bernoulli
from synthglass.scene.site import finish_scene, room_shell, room_site, start_scene
from synthglass.scene.types import Box, Rect, Scene, Surface
from synthglass.typed_config import section, setting


@dataclass(frozen=True)
class MeetingRoomConfig:
    """Glass boxes (meeting rooms) standing in an open-plan room: perpendicular glass walls."""

    boxes: IntRange = setting(IntRange(1, 2), "glass boxes in the room", 1, 10)
    box_width_m: Range = setting(Range(2.5, 5.0), "box extent along x", 1.0, 50.0)
    box_depth_m: Range = setting(Range(2.5, 4.5), "box extent along z", 1.0, 50.0)
    glass_sides: IntRange = setting(IntRange(2, 4), "glazed sides of a box (the others are solid)", 1, 4)
    corner_post_probability: float = probability(
        0.5, "glass sides meet at a corner post (else butt-jointed glass)")
    own_ceiling_probability: float = probability(
        0.3, "a box has its own solid ceiling below the room's")
    own_ceiling_height_m: Range = setting(
        Range(2.4, 50.0), "height of a box's own ceiling (at most the room's less 0.4 m; a box gets "
        "one only in a room more than 0.5 m higher than lo)", 2.0, 50.0, added_later=True)
    outer_wall_elements: Choice = setting(
        Choice.of(window_band=0.8, door=0.2), "kinds of glass element in the room's outer walls, drawn "
        "until panes.count is used up", options=("window_band", "door"), added_later=True)


@dataclass(frozen=True)
class MeetingRoomFamilyConfig(FamilyConfig):
    """A family of builder meeting_room."""

    sections: ClassVar[tuple[str, ...]] = ("room", "meeting_room")

    meeting_room: MeetingRoomConfig = section(MeetingRoomConfig, "layout of builder meeting_room")


def glass_box(rng: np.random.Generator, config: FamilyConfig, spec: MeetingRoomConfig, glazing: Glazing,
              palette: Palette, x0: float, z0: float, width: float, depth: float, room_height: float,
              number: int) -> tuple[list[GlassElement], list[Surface], list[LampArea], list[Box], list[Box]]:
    """One box on [x0, x0 + width] x [z0, z0 + depth]: (glass elements, solid surfaces, its own
    lamp area if it has a ceiling, boxes furniture keeps out of, boxes the room's lamps avoid)."""
    style = PartitionStyle.sample(rng, config.panes)
    post = bernoulli(rng, spec.corner_post_probability)
    inset = style.frame_depth / 2 + CLEARANCE + (0.02 if post else 0.0)
    lowest, highest = spec.own_ceiling_height_m.lo, spec.own_ceiling_height_m.hi
    own_ceiling = bernoulli(rng, spec.own_ceiling_probability) and room_height > lowest + 0.5
    top = rng.uniform(lowest, min(highest, room_height - 0.4)) if own_ceiling else room_height
    corners = [np.array([x0, 0.0, z0]), np.array([x0 + width, 0.0, z0]),
               np.array([x0 + width, 0.0, z0 + depth]), np.array([x0, 0.0, z0 + depth])]
    glass_sides = spec.glass_sides.sample(rng)
    order = [int(i) for i in rng.permutation(4)]
    glazed = set(order[:glass_sides])
    door_side = order[0]
    elements, surfaces, keepouts = [], [], []
    for side in range(4):
        start, end = corners[side], corners[(side + 1) % 4]
        along = (end - start) / np.linalg.norm(end - start)
        length = float(np.linalg.norm(end - start)) - 2 * inset
        wall = Wall(f"box{number}_{side}", start + inset * along, along, length, top)
        if side in glazed:
            glazing.new_element()
            element = glazed_wall(rng, config.panes, wall, top, glazing, 12, fill=True,
                                  allow_door=side == door_side, style=style)
            if element is not None:
                elements.append(element)
                continue
        surfaces.append(Surface(f"box{number}_wall{side}", wall.rect(0.0, length, 0.0, top - CLEARANCE),
                                palette.walls, "shell"))
        keepouts.append(wall.box(0.0, length, 0.0, top, -0.15, 0.15))
    if post:
        half = inset - CLEARANCE
        for k, corner in enumerate(corners):
            box = aabb_box(corner - [half, -CLEARANCE, half], corner + [half, top - CLEARANCE, half])
            surfaces.append(Surface(f"box{number}_post{k}", box, palette.frames, "frame"))
            keepouts.append(box)
    lamps, lamp_avoid = [], []
    if own_ceiling:
        ceiling = Rect([x0 + width / 2, top, z0 + depth / 2], [1, 0, 0], [0, 0, 1], width / 2, depth / 2)
        surfaces.append(Surface(f"box{number}_ceiling", ceiling, palette.ceiling, "shell"))
        lamps.append(LampArea(x0 + inset + 0.1, x0 + width - inset - 0.1, z0 + inset + 0.1,
                              z0 + depth - inset - 0.1, top))
        lamp_avoid.append(aabb_box([x0 - 0.1, top - 0.05, z0 - 0.1], [x0 + width + 0.1, room_height,
                                                                       z0 + depth + 0.1]))
    return elements, surfaces, lamps, keepouts, lamp_avoid


def build_meeting_room_scene(config: MeetingRoomFamilyConfig, rng: np.random.Generator) -> Scene:
    """An open-plan room with one or two glass boxes, windows in its outer walls."""
    streams, palette, glazing = start_scene(config, rng)
    layout, spec = streams.layout, config.meeting_room
    width, depth, height = config.room.sample(layout)
    walls = room_walls(width, depth, height)
    elements, surfaces, lamp_areas, keepouts, lamp_avoid = [], [], [], [], []
    footprints: list[tuple[float, float, float, float]] = []
    for number in range(spec.boxes.sample(layout)):
        box_width = min(spec.box_width_m.sample(layout), width - 2.4)
        box_depth = min(spec.box_depth_m.sample(layout), depth - 2.4)
        if box_width < 1.5 or box_depth < 1.5:
            continue
        for _ in range(8):  # at least 1.2 m from the walls and a metre from other boxes
            x0, z0 = layout.uniform(1.2, width - 1.2 - box_width), layout.uniform(1.2,
                                                                                  depth - 1.2 - box_depth)
            footprint = (x0 - 1.0, x0 + box_width + 1.0, z0 - 1.0, z0 + box_depth + 1.0)
            if not any(a[0] < b[1] and b[0] < a[1] and a[2] < b[3] and b[2] < a[3]
                       for a in footprints for b in (footprint,)):
                break
        else:
            continue
        footprints.append(footprint)
        box = glass_box(layout, config, spec, glazing, palette, x0, z0, box_width, box_depth, height, number)
        elements += box[0]
        surfaces += box[1]
        lamp_areas += box[2]
        keepouts += box[3]
        lamp_avoid += box[4]
    elements = build_elements(layout, glazing, width, depth, height, walls, spec.outer_wall_elements,
                              WallSlots(walls), elements)
    surfaces = room_shell(width, depth, height, walls, elements, palette) + surfaces
    site = room_site(width, depth, height, elements, surfaces, config, streams.exterior)
    site.lamp_areas = [LampArea(0.0, width, 0.0, depth, height)] + lamp_areas
    site.lamp_avoid = lamp_avoid
    site.obstacles += keepouts
    site.blockers += [s.shape for s in surfaces if s.name.startswith("box") and "_wall" in s.name]
    site.info.update(glass_boxes=len(footprints))
    return finish_scene(config, streams, palette, glazing, site)


FAMILY = Family("meeting_room", MeetingRoomFamilyConfig, build_meeting_room_scene)
