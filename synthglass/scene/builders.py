"""Scene builders: the registry of families (builder name -> `family_schema.Family`) and
`build_scene`, the one entry point from a family config and a generator to a Scene.

A family is declared in its own module (its layout section, its FamilyConfig subclass, its
builder function and `FAMILY`) and listed once in FAMILIES below. `build_scene` resolves a `mix`
family to one of its members (drawn with the same generator) and calls the member's builder. The
same config and generator state always give the same Scene.

Every builder lays out its geometry (a `site.Site`) and hands it to `site.finish_scene` for the
shared steps.
"""

from __future__ import annotations

import numpy as np

from synthglass.family_schema import Family, FamilyConfig
from synthglass.scene import (
    atrium, corridor, curtain_wall, layered, meeting_room, room_family, shopfront, skylight, stair,
)
from synthglass.scene.types import Scene

# Every builder a family file may name, in the order error messages list them.
FAMILIES: dict[str, Family] = {module.FAMILY.name: module.FAMILY for module in (
    room_family, corridor, shopfront, atrium, stair, curtain_wall, meeting_room, layered, skylight)}


def build_scene_and_config(config: FamilyConfig, rng: np.random.Generator) -> tuple[Scene, FamilyConfig]:
    """One Scene of `config`'s family and the family config whose builder built it: for a mix, the
    member drawn by weight (its file recorded in `scene.info["mix_member"]`), else `config`."""
    if config.builder == "mix":
        # Not family_schema.weighted_index: its total is the cumulative sum's last value, which can differ
        # from weights.sum() in the last bit and then pick the next member for some draws.
        weights = np.array([member.weight for member in config.mix])
        index = int(np.searchsorted(np.cumsum(weights), rng.random() * weights.sum(), side="right"))
        member = config.mix[min(index, len(config.mix) - 1)]
        scene = FAMILIES[member.config.builder].build(member.config, rng)
        scene.info["mix_member"] = member.file
        return scene, member.config
    return FAMILIES[config.builder].build(config, rng), config


def build_scene(config: FamilyConfig, rng: np.random.Generator) -> Scene:
    """Sample one Scene of `config`'s family (a mix first draws one member by weight)."""
    return build_scene_and_config(config, rng)[0]
