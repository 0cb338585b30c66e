"""Materials of a scene: procedural textures or plain colours, all linear RGB in [0, 1].

With `randomize.materials: false` every surface gets the fixed plain grey of its role
(NEUTRAL_GREYS), diffuse and untextured.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from synthglass.family_schema import MaterialsConfig, Range
from synthglass.scene import textures
from synthglass.scene.types import Material

_FRAME_COLORS = {
    "aluminium": ((0.55, 0.56, 0.58), "metal", 0.35),
    "white": ((0.8, 0.8, 0.78), "plastic", 0.4),
    "black": ((0.03, 0.03, 0.03), "plastic", 0.4),
    "wood": ((0.3, 0.17, 0.08), "diffuse", 0.6),
    "bronze": ((0.22, 0.14, 0.08), "metal", 0.3),
    "grey": ((0.22, 0.23, 0.24), "plastic", 0.4),
}
# Linear grey of each role when materials are not randomised.
NEUTRAL_GREYS = {"floor": 0.35, "walls": 0.6, "ceiling": 0.6, "frames": 0.3, "objects": 0.5,
                 "exterior": 0.4, "decals": 0.2}
_FLOOR_TEXTURE_M = {"wood": 1.1, "tiles": 2.0, "carpet": 0.6, "concrete": 2.5}
_GROUND_TEXTURE_M = {"grass": 3.0, "asphalt": 4.0, "paving": 2.4}


@dataclass(eq=False)
class Palette:
    """The materials one scene uses, shared between surfaces of the same kind."""

    floor: Material
    walls: Material
    ceiling: Material
    frames: Material
    wood: Material
    fabric: list[Material]
    plastic: list[Material]
    metal: Material
    foliage: Material
    ground: Material
    facades: list[Material]
    concrete: Material
    paving: Material
    road: Material
    decals: list[Material]
    neutral: bool = False  # materials not randomised: builders must not invent colours of their own


def _textured(name: str, texture: np.ndarray, size_m: float, use_texture: bool, kind="diffuse",
              roughness=0.5) -> Material:
    return Material(base_color=textures.mean_color(texture), kind=kind, roughness=roughness,
                    texture=texture if use_texture else None, texture_size_m=size_m, name=name)


def _color(rng: np.random.Generator, brightness: Range, chroma: float) -> tuple[float, float, float]:
    """A random colour of brightness in the range and each channel within a fraction `chroma` of it."""
    grey = brightness.sample(rng)
    hue = rng.uniform(-1.0, 1.0, 3) * chroma
    return tuple(float(np.clip(grey * (1.0 + h), 0.0, 1.0)) for h in hue)


def sample_palette(config: MaterialsConfig, rng: np.random.Generator, ground_kind: str) -> Palette:
    size, use = config.texture_px, config.textures
    floor_kind = config.floor.sample(rng)
    floor_texture = {
        "wood": lambda: textures.wood_planks(rng, size, config),
        "tiles": lambda: textures.tiles(rng, size, config),
        "carpet": lambda: textures.carpet(rng, size, config),
        "concrete": lambda: textures.concrete(rng, size, config),
    }[floor_kind]()
    floor = _textured(f"floor_{floor_kind}", floor_texture, _FLOOR_TEXTURE_M[floor_kind], use,
                      "plastic" if floor_kind in ("wood", "tiles") else "diffuse", 0.3)

    albedo = config.wall_albedo.sample(rng)
    shade = config.wall_shade
    wall_color = _color(rng, Range(albedo * shade.lo, albedo * shade.hi), config.wall_chroma)
    wall_kind = config.walls.sample(rng)
    if wall_kind == "brick":
        walls = _textured("wall_brick", textures.brick(rng, size, config), 0.6, use)
    elif wall_kind == "plaster":
        walls = _textured("wall_plaster", textures.plaster(rng, size, wall_color), 1.5, use)
    else:
        walls = Material(base_color=wall_color, name="wall_paint")
    ceiling = _textured("ceiling", textures.plaster(rng, size, (albedo,) * 3), 1.5, use)

    frame_kind = config.frames.sample(rng)
    if frame_kind == "colour":
        color = _color(rng, config.frame_paint_brightness, config.frame_paint_chroma)
        kind, roughness = "plastic", 0.4
    else:
        color, kind, roughness = _FRAME_COLORS[frame_kind]
    frames = Material(base_color=color, kind=kind, roughness=roughness, name=f"frame_{frame_kind}")

    wood = _textured("wood", textures.wood_planks(rng, size, config, boards=3), 0.6, use, "plastic", 0.4)
    fabric = [Material(base_color=_color(rng, config.fabric_brightness, config.fabric_chroma),
                       name=f"fabric{i}") for i in range(4)]
    plastic = [Material(base_color=_color(rng, config.plastic_brightness, config.plastic_chroma),
                        kind="plastic", roughness=0.3, name=f"plastic{i}") for i in range(3)]
    metal = Material(base_color=(0.6, 0.6, 0.62), kind="metal", roughness=0.3, name="metal")
    foliage = _textured("foliage", textures.grass(rng, size), 0.5, use)

    ground_texture = {
        "grass": lambda: textures.grass(rng, size),
        "asphalt": lambda: textures.asphalt(rng, size),
        "paving": lambda: textures.tiles(rng, size, config, count=8, grout=0.01),
    }[ground_kind]()
    ground = _textured(f"ground_{ground_kind}", ground_texture, _GROUND_TEXTURE_M[ground_kind], use)
    facades = [_textured(f"facade{i}", textures.facade(rng, size, config), 14.0, use) for i in range(2)]
    concrete = _textured("concrete", textures.concrete(rng, size, config), 2.5, use)
    paving = _textured("paving", textures.tiles(rng, size, config, count=8, grout=0.01), 2.4, use)
    road = _textured("road", textures.asphalt(rng, size), 4.0, use)
    decals = [Material(base_color=_color(rng, config.decal_brightness, config.decal_chroma), kind="plastic",
                       roughness=0.4, name=f"decal{i}") for i in range(3)]
    return Palette(floor, walls, ceiling, frames, wood, fabric, plastic, metal, foliage, ground, facades,
                   concrete, paving, road, decals)


def neutral_palette() -> Palette:
    """Every role in its fixed NEUTRAL_GREYS grey, diffuse, untextured (draws nothing)."""

    def grey(role: str, name: str) -> Material:
        return Material(base_color=(NEUTRAL_GREYS[role],) * 3, name=f"neutral_{name}")

    objects = grey("objects", "objects")
    exterior = grey("exterior", "exterior")
    # Lists as long as the sampled palette's, so that builders picking from them draw the same numbers.
    return Palette(floor=grey("floor", "floor"), walls=grey("walls", "walls"),
                   ceiling=grey("ceiling", "ceiling"), frames=grey("frames", "frames"), wood=objects,
                   fabric=[objects] * 4, plastic=[objects] * 3, metal=objects, foliage=exterior,
                   ground=exterior,
                   facades=[exterior] * 2, concrete=grey("walls", "concrete"), paving=grey("floor", "paving"),
                   road=exterior, decals=[grey("decals", "decals")] * 3, neutral=True)


def scene_palette(config: MaterialsConfig, randomize: bool, rng: np.random.Generator,
                  ground_kind: str) -> Palette:
    """The sampled palette, or the neutral one when materials are not randomised."""
    return sample_palette(config, rng, ground_kind) if randomize else neutral_palette()
