"""The steps every builder shares after laying out its geometry: scenery, distractors, camera,
lights, exposure and the scene's info record.

A layout builder returns a `Site` (its surfaces, glass elements, the floors a camera and furniture
may stand on, the ceilings that get lamps); `finish_scene` does the rest, each part from its own
random stream (`sampling.Streams`) and honouring the family's `randomize` knobs.
"""

from __future__ import annotations

import sys
from collections import Counter
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from synthglass.family_schema import FamilyConfig, fixed_camera
from synthglass.scene.exposure import metered_exposure_ev
from synthglass.scene.exterior import build_exterior
from synthglass.scene.furniture import place_furniture
from synthglass.scene.glazing import Glazing
from synthglass.scene.lighting import LampArea, sample_lights, split_at_partitions
from synthglass.scene.materials import Palette, scene_palette
from synthglass.scene.raycast import RectSet
from synthglass.scene.room import GlassElement, frame_surfaces, shell_rects
from synthglass.scene.sampling import Area, Streams, spawn_streams
from synthglass.scene.types import Box, Pane, Rect, Scene, Surface
from synthglass.scene.viewpoint import place_camera
from synthglass.scene.visibility import GlassView, pane_shapes, plane_indices


@dataclass(eq=False)
class Site:
    """A builder's layout: everything but scenery, distractors, camera and lights.

    surfaces: the shell and fixtures (frames of elements and their solid pieces are added by
    `finish_scene`); areas: floors where the camera and furniture may stand; lamp_areas: ceilings
    that get a lamp grid; footprint: (x0, x1, z0, z1) of the built volume, scenery goes around it;
    ground_y: height of the ground outside; own_ground: the site already has its ground (a street);
    obstacles: boxes furniture keeps out of; blockers: solid structure that can hide glass from
    the camera (slabs, walls between areas); lamp_avoid: boxes no ceiling lamp may touch (besides
    frames and obstacles); street_lamp_heads: points under which street lamps hang at night;
    accept: an extra test of the camera's view (e.g. glass behind glass).
    """

    surfaces: list[Surface]
    elements: list[GlassElement]
    areas: list[Area]
    lamp_areas: list[LampArea]
    footprint: tuple[float, float, float, float]
    ground_y: float
    own_ground: bool = False
    obstacles: list[Box] = field(default_factory=list)
    blockers: list[Rect | Box] = field(default_factory=list)
    lamp_avoid: list[Box] = field(default_factory=list)
    street_lamp_heads: list[np.ndarray] = field(default_factory=list)
    accept: Callable[[GlassView], bool] | None = None
    info: dict = field(default_factory=dict)


def start_scene(config: FamilyConfig, rng: np.random.Generator) -> tuple[Streams, Palette, Glazing]:
    """The random streams, palette and glazing (pane ids from 1) every builder starts from."""
    streams = spawn_streams(rng)
    ground_kind = config.exterior.ground.sample(streams.materials)
    palette = scene_palette(config.materials, config.randomize.materials, streams.materials, ground_kind)
    return streams, palette, Glazing(config.panes, streams.layout, palette.decals)


def room_shell(width: float, depth: float, height: float, walls, elements, palette: Palette) -> list[Surface]:
    """Floor, ceiling and walls (split around their openings) of the box room [0, width] x
    [0, height] x [0, depth]; surfaces named floor0, ceiling0, <wall><i>."""
    surfaces = []
    shell_material = {"floor": palette.floor, "ceiling": palette.ceiling}
    for name, rects in shell_rects(width, depth, height, walls, elements).items():
        material = shell_material.get(name, palette.walls)
        surfaces.extend(Surface(f"{name}{i}", rect, material, "shell") for i, rect in enumerate(rects))
    return surfaces


def room_site(width: float, depth: float, height: float, elements, surfaces, config: FamilyConfig,
              rng: np.random.Generator) -> Site:
    """A box room's site: one floor area, lamps on each side of every partition, ground outside
    `exterior.ground_below_floor_m` below the floor (drawn from `rng`)."""
    lamps = split_at_partitions(LampArea(0.0, width, 0.0, depth, height), elements)
    ground_y = -config.exterior.ground_below_floor_m.sample(rng)
    return Site(surfaces, elements, [Area(0.0, width, 0.0, depth, 0.0, height)], lamps,
                (0.0, width, 0.0, depth), ground_y,
                info={"room_size_m": [float(width), float(depth), float(height)],
                      "ground_below_floor_m": float(-ground_y)})


def count_planes(panes: list[Pane], viewpoint) -> int:
    """Distinct planes among the panes seen from `viewpoint` (the labels' plane ids)."""
    return int(len(set(plane_indices(panes, viewpoint).tolist())))


def finish_scene(config: FamilyConfig, streams: Streams, palette: Palette, glazing: Glazing,
                 site: Site) -> Scene:
    """Add scenery, distractors, the camera, lights and exposure to a site: the finished Scene (its
    info records `config.builder`, the builder that ran, and the scene's `family` is `config.family`)."""
    knobs = config.randomize
    elements = site.elements
    surfaces = list(site.surfaces)
    for number, element in enumerate(elements):
        surfaces += [Surface(f"{element.kind}{number}_solid{i}", rect, palette.walls, "shell")
                     for i, rect in enumerate(element.solids)]
    surfaces += frame_surfaces(elements, palette.frames) + glazing.decals
    if knobs.exterior:
        surfaces += build_exterior(config.exterior, streams.exterior, palette, site.footprint, site.ground_y,
                                   with_ground=not site.own_ground, keepouts=site.obstacles)
    items = []
    if knobs.distractors:
        items = place_furniture(config.furniture, streams.distractors, palette, site.areas, elements,
                                site.obstacles)
    panes = [pane for element in elements for pane in element.panes]
    item_surfaces = [s for item in items for s in item.surfaces]
    rects = (RectSet.batched([s.shape for s in surfaces + item_surfaces]),
             RectSet.batched(pane_shapes(panes)))
    camera_config = config.camera if knobs.camera else fixed_camera(config.camera)
    placement = place_camera(camera_config, streams.camera, site.areas, elements, items, site.blockers,
                             rects, site.accept)
    items = [item for i, item in enumerate(items) if i not in placement.dropped_items]
    for item in items:
        surfaces.extend(item.surfaces)

    avoid = [box for element in elements for box in element.frames] + site.obstacles + site.lamp_avoid
    lighting, lights, light_info = sample_lights(
        config.lighting, streams.lighting, site.lamp_areas, elements, avoid, fixed=not knobs.lighting,
        plain_sky=not knobs.exterior, street_lamp_heads=site.street_lamp_heads)
    jitter = config.lighting.exposure_jitter_ev.sample(streams.lighting) if knobs.lighting else 0.0
    outer = [pane for element in elements if element.exterior for pane in element.panes]
    exposure = metered_exposure_ev(placement.camera, surfaces, panes, lights, config.lighting.exposure_key,
                                   jitter, outer)
    outdoor = placement.area is not None and placement.area.outdoor
    info = {
        # Interned: the one str object of the builder's name that its module's literals (pane and
        # element kinds) are too, so that a pickled Scene stays byte for byte what it was when each
        # builder passed its name itself (benchmarks/scene_identity.py compares those pickles).
        "builder": sys.intern(config.builder),
        "num_panes": len(panes),
        "num_planes": count_planes(panes, placement.camera.origin),
        "pane_kinds": dict(sorted(Counter(p.kind for p in panes).items())),
        "slab_panes": sum(p.thickness > 0 for p in panes),
        "elements": [{"kind": e.kind, "wall": e.wall.name, "panes": [p.id for p in e.panes],
                      "exterior": e.exterior} for e in elements],
        "num_furniture": len(items),
        "furniture_kinds": dict(sorted(Counter(item.kind for item in items).items())),
        "lighting": lighting,
        **light_info,
        "exterior": bool(knobs.exterior and config.exterior.enabled),
        "textures": bool(knobs.materials and config.materials.textures),
        "randomize": {name: bool(getattr(knobs, name)) for name in knobs.__dataclass_fields__},
        "exposure_ev": exposure,
        **site.info,
        **placement.info,
    }
    return Scene(family=config.family, camera=placement.camera, panes=panes, surfaces=surfaces,
                 lights=lights, lighting=lighting, environment="outdoor" if outdoor else "indoor",
                 exposure_ev=exposure, info=info)
