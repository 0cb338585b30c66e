"""The room family (`builder: room`, the default): one indoor room with windows, glass doors and a
partition, furniture, scenery outside, day or night lighting, and a camera aimed at the glass.

Its config is FamilyConfig itself (layout section `room`, declared with the common sections
because the meeting_room, layered and skylight families read it too).
"""

from __future__ import annotations

import numpy as np

from synthglass.family_schema import Family, FamilyConfig
from synthglass.scene.room import build_elements, room_walls
from synthglass.scene.site import finish_scene, room_shell, room_site, start_scene
from synthglass.scene.types import Scene


def build_room_scene(config: FamilyConfig, rng: np.random.Generator) -> Scene:
    streams, palette, glazing = start_scene(config, rng)
    layout = streams.layout
    width, depth, height = config.room.sample(layout)
    walls = room_walls(width, depth, height)
    elements = build_elements(layout, glazing, width, depth, height, walls)
    surfaces = room_shell(width, depth, height, walls, elements, palette)
    site = room_site(width, depth, height, elements, surfaces, config, streams.exterior)
    return finish_scene(config, streams, palette, glazing, site)


FAMILY = Family("room", FamilyConfig, build_room_scene)
