"""Scenes as data: dataclasses (`types`) and the builders that sample them from a family config
(one module per family, each declaring `FAMILY`, found by `builders.FAMILIES`), each from a
sample's `scene_rng`."""

from synthglass.scene.types import (
    AreaLight,
    Box,
    Camera,
    GlassMaterial,
    Light,
    Material,
    Pane,
    PointLight,
    Rect,
    Scene,
    SkyLight,
    SunLight,
    Surface,
)

__all__ = [
    "AreaLight", "Box", "Camera", "GlassMaterial", "Light", "Material", "Pane", "PointLight",
    "Rect", "Scene", "SkyLight", "SunLight", "Surface",
]

from synthglass.scene.builders import FAMILIES, build_scene, build_scene_and_config  # noqa: E402
from synthglass.seeds import scene_rng  # noqa: E402

__all__ += ["FAMILIES", "build_scene", "build_scene_and_config", "scene_rng"]
