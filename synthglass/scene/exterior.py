"""Scenery outside the site: the ground, buildings around it and trees, all category "exterior"."""

from __future__ import annotations

import numpy as np

from synthglass.family_schema import ExteriorConfig
from synthglass.scene.furniture import boxes_overlap
from synthglass.scene.materials import Palette
from synthglass.scene.sampling import CLEARANCE, yaw_rotation
from synthglass.scene.types import Box, Material, Rect, Surface

_GROUND_HALF_SIZE = 400.0


def tree(config: ExteriorConfig, rng: np.random.Generator, base: np.ndarray, height: float,
         foliage: Material, bark: Material, name: str) -> list[Surface]:
    """A tree of boxes standing at `base` (its ground point): a trunk and one or two crowns."""
    trunk_half = config.tree_trunk_width_m.sample(rng) / 2
    trunk_top = height * config.tree_trunk_fraction.sample(rng)
    surfaces = [Surface(f"{name}_trunk", Box(base + [0.0, CLEARANCE + trunk_top / 2, 0.0], np.eye(3),
                                             [trunk_half, trunk_top / 2, trunk_half]), bark, "exterior")]
    crown = height - trunk_top
    width = crown * config.tree_crown_width_fraction.sample(rng)
    lower = Box(base + [0.0, trunk_top + crown * 0.3, 0.0], yaw_rotation(rng.uniform(0, np.pi)),
                [width / 2, crown * 0.3, width / 2])
    upper = Box(base + [0.0, trunk_top + crown * 0.78, 0.0], yaw_rotation(rng.uniform(0, np.pi)),
                [width * 0.33, crown * 0.18 - CLEARANCE, width * 0.33])
    surfaces.append(Surface(f"{name}_crown0", lower, foliage, "exterior"))
    surfaces.append(Surface(f"{name}_crown1", upper, foliage, "exterior"))
    return surfaces


def build_exterior(config: ExteriorConfig, rng: np.random.Generator, palette: Palette,
                   footprint: tuple[float, float, float, float], ground_y: float,
                   with_ground: bool = True, keepouts: list[Box] = ()) -> list[Surface]:
    """Ground (unless the site has its own), buildings on a ring around `footprint` (x0, x1, z0,
    z1) facing it, and trees between, nothing overlapping the site, `keepouts` or each other."""
    if not config.enabled:
        return []
    x0, x1, z0, z1 = footprint
    center = np.array([(x0 + x1) / 2, 0.0, (z0 + z1) / 2])
    surfaces = []
    if with_ground:
        ground = Rect(center + [0.0, ground_y, 0.0], [0, 0, 1], [1, 0, 0], _GROUND_HALF_SIZE,
                      _GROUND_HALF_SIZE)
        surfaces.append(Surface("ground", ground, palette.ground, "exterior"))
    radius = np.hypot(x1 - x0, z1 - z0) / 2
    # The site, grown by a metre, so that no building swallows it.
    placed: list[Box] = [Box(center, np.eye(3), [(x1 - x0) / 2 + 1.0, 1e4, (z1 - z0) / 2 + 1.0])]
    placed += list(keepouts)
    for number in range(config.buildings.sample(rng)):
        half_height = config.building_height_m.sample(rng) / 2
        half = np.array([config.building_width_m.sample(rng) / 2, half_height,
                         config.building_depth_m.sample(rng) / 2])
        angle = rng.uniform(-np.pi, np.pi)
        distance = radius + config.building_distance_m.sample(rng) + half[2]
        direction = np.array([np.sin(angle), 0.0, np.cos(angle)])
        yaw = angle + np.pi + config.building_turn_rad.sample(rng)  # its local +z (front) faces the site
        box = Box(center + distance * direction + [0.0, ground_y + CLEARANCE + half[1], 0.0],
                  yaw_rotation(yaw), half)
        if any(boxes_overlap(box, other) for other in placed):
            continue
        placed.append(box)
        material = palette.facades[number % len(palette.facades)]
        surfaces.append(Surface(f"building{number}", box, material, "exterior"))
    for number in range(config.trees.sample(rng)):
        height = config.tree_height_m.sample(rng)
        angle = rng.uniform(-np.pi, np.pi)
        distance = radius + config.tree_distance_m.sample(rng)
        base = center + distance * np.array([np.sin(angle), 0.0, np.cos(angle)]) + [0.0, ground_y, 0.0]
        bounds = Box(base + [0.0, height / 2, 0.0], np.eye(3), [height * 0.45, height / 2, height * 0.45])
        if any(boxes_overlap(bounds, other) for other in placed):
            continue
        placed.append(bounds)
        surfaces += tree(config, rng, base, height, palette.foliage, palette.wood, f"tree{number}")
    return surfaces
