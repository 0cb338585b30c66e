"""Shared fixtures: the Mitsuba variant (process-global, set once) and small hand-built scenes.

The scenes are built from the dataclasses directly (no scene builder) so that render and label
tests know every coordinate. World frame: y up, metres. The camera stands at (0, 1.2, 0) and
looks along +z; Mitsuba's look_at puts world +x on the image's left.
"""

from __future__ import annotations

import numpy as np
import pytest

from synthglass.scene.types import (
    AreaLight, Box, Camera, GlassMaterial, Material, Pane, Rect, Scene, SkyLight, Surface,
)

# Tiny images: 80 x 64 (W x H) at 4 samples per pixel.
TINY_WIDTH = 80
TINY_HEIGHT = 64
TINY_SPP = 4
TINY_MAX_DEPTH = 6

CAMERA_ORIGIN = (0.0, 1.2, 0.0)
PANE_Z = 2.0
PANE_HALF = (0.8, 0.5)
BRIGHT_BOX_CENTER = (0.0, 1.2, 3.5)
BRIGHT_BOX_HALF = 0.3


@pytest.fixture(scope="session")
def mitsuba_variant() -> str:
    """Select the Mitsuba variant for the whole test session (auto: llvm_ad_rgb where it works)."""
    from synthglass.render.variant import select_variant

    return select_variant()


def room_camera(fov_x_deg: float = 60.0) -> Camera:
    return Camera(origin=CAMERA_ORIGIN, target=(0.0, 1.2, 1.0), up=(0.0, 1.0, 0.0), fov_x_deg=fov_x_deg)


def pane_rect(z: float = PANE_Z, x: float = 0.0) -> Rect:
    """The test pane: 1.6 m x 1.0 m at height 1.2 m, facing +z (away from the camera)."""
    return Rect(center=(x, 1.2, z), axis_u=(1.0, 0.0, 0.0), axis_v=(0.0, 1.0, 0.0),
                half_u=PANE_HALF[0], half_v=PANE_HALF[1])


def make_room_scene(
    with_pane: bool = True,
    pane: Pane | None = None,
    occluder: bool = False,
    wall_color=(0.6, 0.6, 0.6),
    sky: SkyLight | None = None,
) -> Scene:
    """A floor, a back wall at z = 5, a bright box behind the pane, a ceiling area light out of
    view and a constant sky. with_pane: a clear thin pane (id 1) at z = 2 in front of the camera;
    occluder: a black opaque rect in the pane's place instead."""
    floor = Surface("floor", Rect((0.0, 0.0, 2.5), (1.0, 0.0, 0.0), (0.0, 0.0, -1.0), 3.0, 3.5),
                    Material(base_color=(0.5, 0.5, 0.5)))
    wall = Surface("back wall", Rect((0.0, 1.5, 5.0), (-1.0, 0.0, 0.0), (0.0, 1.0, 0.0), 3.0, 1.5),
                   Material(base_color=wall_color))
    bright = Surface("bright box", Box(BRIGHT_BOX_CENTER, np.eye(3), np.full(3, BRIGHT_BOX_HALF)),
                     Material(base_color=(0.95, 0.95, 0.95)), category="furniture")
    surfaces = [floor, wall, bright]
    panes = []
    if pane is not None:
        panes.append(pane)
    elif with_pane:
        panes.append(Pane(id=1, kind="window", rect=pane_rect(), glass=GlassMaterial()))
    if occluder:
        surfaces.append(Surface("occluder", pane_rect(), Material(base_color=(0.0, 0.0, 0.0))))
    light = AreaLight(Rect((0.0, 3.0, 1.5), (1.0, 0.0, 0.0), (0.0, 0.0, 1.0), 1.0, 1.0), (6.0, 6.0, 6.0))
    return Scene(
        family="test-room", camera=room_camera(), panes=panes, surfaces=surfaces,
        lights=[light, sky if sky is not None else SkyLight(radiance=(0.3, 0.3, 0.3))],
    )


@pytest.fixture
def room_scene() -> Scene:
    return make_room_scene()
