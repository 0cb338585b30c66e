"""Scene builders: a registry of functions (FamilyConfig, Generator) -> Scene, by builder name.

`build_scene` is the one entry point: it resolves a `mix` family to one of its members (drawn
with the same generator) and calls the member's builder. The same config and generator state
always give the same Scene.

Every builder lays out its geometry (a `site.Site`) and hands it to `site.finish_scene` for the
shared steps. Builders: room (default, office), corridor, shopfront, atrium, stair, curtain_wall,
meeting_room (glass_boxes.py), layered, skylight, one module each.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from synthglass.family_config import FamilyConfig
from synthglass.scene import atrium, corridor, curtain_wall, glass_boxes, layered, shopfront, skylight, stair
from synthglass.scene.room import build_elements, room_walls
from synthglass.scene.site import finish_scene, room_shell, room_site, start_scene
from synthglass.scene.types import Scene

Builder = Callable[[FamilyConfig, np.random.Generator], Scene]


def build_room_scene(config: FamilyConfig, rng: np.random.Generator) -> Scene:
    """The default family: one indoor room with windows, glass doors and a partition, furniture,
    scenery outside, day or night lighting, and a camera aimed at the glass."""
    streams, palette, glazing = start_scene(config, rng)
    layout = streams.layout
    width, depth, height = config.room.sample(layout)
    walls = room_walls(width, depth, height)
    elements = build_elements(layout, glazing, width, depth, height, walls)
    surfaces = room_shell(width, depth, height, walls, elements, palette)
    site = room_site(width, depth, height, elements, surfaces, config, streams.exterior)
    return finish_scene(config, streams, palette, glazing, site, "room")


# Every name in config.BUILDER_NAMES (the names a family file may use) has its function here.
BUILDERS: dict[str, Builder] = {
    "room": build_room_scene,
    "corridor": corridor.build_corridor_scene,
    "shopfront": shopfront.build_shopfront_scene,
    "atrium": atrium.build_atrium_scene,
    "stair": stair.build_stair_scene,
    "curtain_wall": curtain_wall.build_curtain_wall_scene,
    "meeting_room": glass_boxes.build_meeting_room_scene,
    "layered": layered.build_layered_scene,
    "skylight": skylight.build_skylight_scene,
}


def build_scene(config: FamilyConfig, rng: np.random.Generator) -> Scene:
    """Sample one Scene of `config`'s family (a mix first draws one member by weight)."""
    if config.builder == "mix":
        weights = np.array([member.weight for member in config.mix])
        index = int(np.searchsorted(np.cumsum(weights), rng.random() * weights.sum(), side="right"))
        member = config.mix[min(index, len(config.mix) - 1)]
        scene = build_scene(member.config, rng)
        scene.info["mix_member"] = member.file
        return scene
    return BUILDERS[config.builder](config, rng)
