"""Scene builders: a registry of functions (FamilyConfig, Generator) -> Scene, by builder name.

`build_scene` is the one entry point: it resolves a `mix` family to one of its members (drawn
with the same generator) and calls the member's builder. The same config and generator state
always give the same Scene.
"""

from __future__ import annotations

from collections import Counter
from typing import Callable

import numpy as np

from synthglass.config import FamilyConfig
from synthglass.scene.exterior import build_exterior
from synthglass.scene.furniture import place_furniture
from synthglass.scene.lighting import estimate_exposure_ev, sample_lights
from synthglass.scene.materials import sample_palette
from synthglass.scene.room import build_elements, frame_surfaces, room_walls, shell_rects
from synthglass.scene.types import Scene, Surface
from synthglass.scene.viewpoint import place_camera

Builder = Callable[[FamilyConfig, np.random.Generator], Scene]


def build_room_scene(config: FamilyConfig, rng: np.random.Generator) -> Scene:
    """The default family: one indoor room with windows, glass doors and a partition, furniture,
    scenery outside, day or night lighting, and a camera aimed at the glass."""
    width, depth, height = (config.room.width_m.sample(rng), config.room.depth_m.sample(rng),
                            config.room.height_m.sample(rng))
    ground_kind = config.exterior.ground.sample(rng)
    palette = sample_palette(config.materials, rng, ground_kind)
    walls = room_walls(width, depth, height)
    elements = build_elements(rng, config.panes, width, depth, height, walls)

    surfaces: list[Surface] = []
    shell_material = {"floor": palette.floor, "ceiling": palette.ceiling}
    for name, rects in shell_rects(width, depth, height, walls, elements).items():
        material = shell_material.get(name, palette.walls)
        surfaces.extend(Surface(f"{name}{i}", rect, material, "shell") for i, rect in enumerate(rects))
    for element in elements:
        surfaces.extend(Surface(f"partition_solid{i}", rect, palette.walls, "shell")
                        for i, rect in enumerate(element.solids))
    surfaces.extend(frame_surfaces(elements, palette.frames))
    exterior, ground_y = build_exterior(config.exterior, rng, palette, width, depth)
    surfaces.extend(exterior)

    items = place_furniture(config.furniture, rng, palette, width, depth, height, walls, elements)
    placement = place_camera(config.camera, rng, (width, depth, height), elements, items)
    items = [item for i, item in enumerate(items) if i not in placement.dropped_items]
    for item in items:
        surfaces.extend(item.surfaces)

    lighting, lights, light_info = sample_lights(config.lighting, rng, width, depth, height, elements)
    exposure = estimate_exposure_ev(config.lighting, rng, lights, elements, width, depth, height,
                                    placement.outside_fraction)
    panes = [pane for element in elements for pane in element.panes]
    info = {
        "builder": "room",
        "room_size_m": [float(width), float(depth), float(height)],
        "num_panes": len(panes),
        "pane_kinds": dict(sorted(Counter(p.kind for p in panes).items())),
        "elements": [{"kind": e.kind, "wall": e.wall.name, "panes": [p.id for p in e.panes],
                      "exterior": e.exterior} for e in elements],
        "num_furniture": len(items),
        "furniture_kinds": dict(sorted(Counter(item.kind for item in items).items())),
        "lighting": lighting,
        **light_info,
        "ground_below_floor_m": float(-ground_y),
        "exterior": config.exterior.enabled,
        "textures": config.materials.textures,
        "outside_fraction": float(placement.outside_fraction),
        "exposure_ev": exposure,
        **placement.info,
    }
    return Scene(family=config.family, camera=placement.camera, panes=panes, surfaces=surfaces,
                 lights=lights, lighting=lighting, environment="indoor", exposure_ev=exposure, info=info)


# Every name in config.BUILDER_NAMES (the names a family file may use) has its function here.
BUILDERS: dict[str, Builder] = {"room": build_room_scene}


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
