"""Scenery behind outer glass: the ground below the room's floor and buildings around the room."""

from __future__ import annotations

import numpy as np

from synthglass.config import ExteriorConfig
from synthglass.scene.furniture import boxes_overlap
from synthglass.scene.materials import Palette
from synthglass.scene.sampling import CLEARANCE, yaw_rotation
from synthglass.scene.types import Box, Rect, Surface

_GROUND_HALF_SIZE = 400.0


def build_exterior(config: ExteriorConfig, rng: np.random.Generator, palette: Palette, width: float,
                   depth: float) -> tuple[list[Surface], float]:
    """Ground and building surfaces (category "exterior") and the ground's height (y < 0).

    Buildings stand on a ring around the room, facing it, never overlapping each other.
    """
    ground_y = -config.ground_below_floor_m.sample(rng)
    if not config.enabled:
        return [], ground_y
    center = np.array([width / 2, 0.0, depth / 2])
    ground = Rect(center + [0.0, ground_y, 0.0], [0, 0, 1], [1, 0, 0], _GROUND_HALF_SIZE, _GROUND_HALF_SIZE)
    surfaces = [Surface("ground", ground, palette.ground, "exterior")]
    room_radius = np.hypot(width, depth) / 2
    # The room, grown by a metre, so that no building swallows it.
    placed: list[Box] = [Box(center, np.eye(3), [width / 2 + 1.0, 1e4, depth / 2 + 1.0])]
    for number in range(config.buildings.sample(rng)):
        half_height = config.building_height_m.sample(rng) / 2
        half = np.array([rng.uniform(4.0, 15.0), half_height, rng.uniform(4.0, 10.0)])
        angle = rng.uniform(-np.pi, np.pi)
        distance = room_radius + config.building_distance_m.sample(rng) + half[2]
        direction = np.array([np.sin(angle), 0.0, np.cos(angle)])
        yaw = angle + np.pi + rng.uniform(-0.3, 0.3)  # its local +z (front) faces the room
        box = Box(center + distance * direction + [0.0, ground_y + CLEARANCE + half[1], 0.0],
                  yaw_rotation(yaw), half)
        if any(boxes_overlap(box, other) for other in placed):
            continue
        placed.append(box)
        material = palette.facades[number % len(palette.facades)]
        surfaces.append(Surface(f"building{number}", box, material, "exterior"))
    return surfaces, ground_y
