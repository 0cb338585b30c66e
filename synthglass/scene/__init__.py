"""Scenes as data: dataclasses (`types`) and the builders that sample them from a family config."""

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

from synthglass.scene.builders import BUILDERS, build_scene  # noqa: E402
from synthglass.scene.sampling import sample_rng  # noqa: E402

__all__ += ["BUILDERS", "build_scene", "sample_rng"]
