"""Scene builders: the registry of families (builder name -> `family_schema.Family`) and
`build_scene`, the one entry point from a family config and a generator to a Scene.

A family is declared in its own module of this package (its layout section, its FamilyConfig
subclass, its builder function and a module-level `FAMILY = Family(name, config class, builder)`);
`discover_families` imports every module of the package in the order of their names and registers
each `FAMILY` it finds, so a new family needs no edit here. A module without `FAMILY` (a shared
part: site, room, raycast, ...) is skipped. `build_scene` resolves a `mix` family to one of its
members (drawn with the same generator) and calls the member's builder. The same config and
generator state always give the same Scene.

Every builder lays out its geometry (a `site.Site`) and hands it to `site.finish_scene` for the
shared steps.
"""

from __future__ import annotations

import importlib
import pkgutil

import numpy as np

from synthglass.family_schema import Family, FamilyConfig
from synthglass.scene.types import Scene


def discover_families(package: str) -> dict[str, Family]:
    """{builder name: Family} of every module of `package` that declares `FAMILY`, in the order of
    the modules' names. Raises TypeError for a `FAMILY` that is no Family and ValueError for a
    builder name that two modules declare."""
    found: dict[str, Family] = {}
    declared_in: dict[str, str] = {}
    for module_info in sorted(pkgutil.iter_modules(importlib.import_module(package).__path__),
                              key=lambda info: info.name):
        name = f"{package}.{module_info.name}"
        if name == __name__:
            continue
        family = getattr(importlib.import_module(name), "FAMILY", None)
        if family is None:
            continue
        if not isinstance(family, Family):
            raise TypeError(f"{name}.FAMILY is a {type(family).__name__}, expected a family_schema.Family")
        if family.name in found:
            raise ValueError(f"builder {family.name!r} is declared twice: by {declared_in[family.name]} "
                             f"and by {name}")
        found[family.name] = family
        declared_in[family.name] = name
    return found


# Every builder a family file may name, in the order error messages list them.
FAMILIES: dict[str, Family] = discover_families(__package__)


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
