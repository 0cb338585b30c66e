"""Escalators or a staircase between two levels, with glass balustrades along the incline that
lean outwards (planes tilted about the run's axis, so their normals are not horizontal).

The hall is x in [0, width], z in [0, depth]; the upper level is a mezzanine slab over z in
[z_top, depth] at height `rise`, with a glass balustrade along its front edge. Runs climb along +z
from the lower floor to the mezzanine's edge. A balustrade is a `Wall` whose `along` axis follows
the incline and whose `up` axis leans outwards by `tilt`: its panes are rectangles in that plane
on a deck (skirt) box, under a handrail box.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from synthglass.family_schema import Choice, Family, FamilyConfig, Range, probability
from synthglass.scene.atrium import balustrade
from synthglass.scene.glazing import Glazing
from synthglass.scene.lighting import LampArea
from synthglass.scene.room import GlassElement, Wall, WallSlots, room_walls, window_band
from synthglass.scene.sampling import CLEARANCE, Area, aabb_box, bernoulli
from synthglass.scene.site import Site, finish_scene, room_shell, start_scene
from synthglass.scene.types import Box, Scene, Surface
from synthglass.typed_config import section, setting


@dataclass(frozen=True)
class StairConfig:
    """An escalator or staircase between two levels with glass balustrades along the incline."""

    kind: Choice = setting(Choice.of(escalator=0.5, staircase=0.5), "what climbs between the levels",
                        options=("escalator", "staircase"))
    rise_m: Range = setting(Range(3.6, 5.5), "height of the upper level above the lower", 2.4, 30.0)
    incline_deg: Range = setting(Range(27.0, 35.0), "slope of the incline", 15.0, 50.0)
    width_m: Range = setting(Range(1.0, 1.8), "width between the balustrades", 0.5, 5.0)
    pair_probability: float = probability(0.5, "two runs side by side (up and down)")
    tilt_deg: Range = setting(Range(0.0, 12.0), "outward lean of the balustrade glass from vertical", 0.0, 45.0)
    balustrade_height_m: Range = setting(Range(0.9, 1.1), "height of the glass above the steps", 0.3, 3.0)
    pane_length_m: Range = setting(Range(1.0, 2.0), "length of one balustrade pane along the incline",
                                0.2, 10.0)
    hall_width_m: Range = setting(Range(12.0, 22.0), "hall extent across the runs (x)", 6.0, 200.0)
    hall_depth_m: Range = setting(Range(18.0, 30.0), "hall extent along the runs (z)", 8.0, 200.0)
    upper_height_m: Range = setting(Range(3.0, 4.0), "floor to ceiling on the upper level", 2.0, 20.0)
    mezzanine_edge_fraction: Range = setting(
        Range(0.45, 0.6), "where the mezzanine's front edge lies, as a fraction of the hall depth (kept "
        "4 m past the runs' foot and 4 m from the back wall)", 0.05, 0.95, added_later=True)
    run_gap_m: Range = setting(
        Range(0.3, 1.2), "extra space between two runs side by side (beyond 0.6 m between their "
        "balustrades)", 0.0, 20.0, added_later=True)
    balustrade_thickness_m: Range = setting(
        Range(0.01, 0.015), "glass thickness of the balustrades (closed slabs)", 0.0, 0.05,
        added_later=True)
    window_probability: float = probability(
        0.3, "an outer wall (east, west or south) of the lower level has a window band", added_later=True)


@dataclass(frozen=True)
class StairFamilyConfig(FamilyConfig):
    """A family of builder stair."""

    sections: ClassVar[tuple[str, ...]] = ("stair",)

    stair: StairConfig = section(StairConfig, "layout of builder stair")

    def lowest_ceilings(self) -> list[tuple[str, Range, float]]:
        return [("stair.upper_height_m", self.stair.upper_height_m, 0.0),
                ("stair.rise_m", self.stair.rise_m, 0.5)]


_X, _Y, _Z = np.eye(3)
_SLAB = 0.3


def incline_balustrade(glazing: Glazing, start: np.ndarray, incline: float, length: float, outward: float,
                       tilt: float, height: float, pane_length: float, name: str) -> GlassElement:
    """Panes along an incline from `start` (the glass's lower end at its foot), leaning by `tilt`
    towards x = `outward` (+1 or -1); a deck box below them and a handrail box on top."""
    along = np.array([0.0, np.sin(incline), np.cos(incline)])
    upright = np.array([0.0, np.cos(incline), -np.sin(incline)])  # perpendicular to `along`, upwards
    up = np.cos(tilt) * upright + np.sin(tilt) * outward * _X
    # inward = along x up: -x tilted upwards by `tilt` (for either side of a run).
    wall = Wall(name, start, along, length, height, up=up)
    count = max(1, int(round(length / pane_length)))
    step = length / count
    t = glazing.thickness
    frames = [wall.box(0.0, length, -0.18, -CLEARANCE, -(t / 2 + 0.05), t / 2 + 0.05),
              wall.box(0.0, length, height + CLEARANCE, height + 0.07, -0.04, 0.04)]
    panes = []
    for k in range(count):
        new, holders = glazing.glaze("balustrade", wall, k * step + 0.01, (k + 1) * step - 0.01, 0.0, height,
                                     frameless=True)
        panes += new
        frames += holders
    return GlassElement("balustrade", wall, panes, frames, (0.0, length, 0.0, height), None, (1, -1), False,
                        floor_y=float(start[1]))


def _run(glazing: Glazing, spec: StairConfig, rng: np.random.Generator, kind: str, x_center: float,
         z_start: float, run: float, rise: float, width: float, tilt: float, palette, number: int
         ) -> tuple[list[GlassElement], list[Surface], Box]:
    """One escalator or flight of stairs climbing along +z with balustrades on both sides:
    (elements, surfaces, the run's bounding box)."""
    incline = np.arctan2(rise, run)
    length = float(np.hypot(run, rise))
    height = spec.balustrade_height_m.sample(rng)
    pane_length = spec.pane_length_m.sample(rng)
    surfaces = []
    # Columns: across the run, perpendicular to the incline (upwards), along the incline.
    rotation = np.stack([_X, [0.0, np.cos(incline), -np.sin(incline)], [0.0, np.sin(incline),
                                                                        np.cos(incline)]],
                        axis=1)
    if kind == "escalator":  # the truss: a box under the steps, its top face on the incline
        center = np.array([x_center, rise / 2, z_start + run / 2]) - 0.45 * rotation[:, 1]
        truss = Box(center, rotation, [width / 2 + 0.15, 0.45, length / 2])
        surfaces.append(Surface(f"run{number}_truss", truss, palette.metal, "shell"))
    else:  # steps: solid boxes from the floor, 17 cm risers
        steps = max(2, int(round(rise / 0.17)))
        tread = run / steps
        for k in range(steps):
            box = aabb_box([x_center - width / 2, CLEARANCE, z_start + k * tread],
                           [x_center + width / 2, (k + 1) * rise / steps,
                            z_start + (k + 1) * tread - CLEARANCE])
            surfaces.append(Surface(f"run{number}_step{k}", box, palette.concrete, "shell"))
    elements = []
    for side in (-1.0, 1.0):
        foot = np.array([x_center + side * (width / 2 + 0.08), 0.2, z_start])
        elements.append(incline_balustrade(glazing, foot, incline, length, side, tilt, height, pane_length,
                                           f"run{number}_{'left' if side < 0 else 'right'}"))
    bounds = aabb_box([x_center - width / 2 - 0.3, 0.0, z_start - 0.2], [x_center + width / 2 + 0.3,
                                                                         rise + 1.3,
                                                                        z_start + run + 0.2])
    return elements, surfaces, bounds


def build_stair_scene(config: StairFamilyConfig, rng: np.random.Generator) -> Scene:
    streams, palette, glazing = start_scene(config, rng)
    layout, spec = streams.layout, config.stair
    width, depth = spec.hall_width_m.sample(layout), spec.hall_depth_m.sample(layout)
    rise, upper = spec.rise_m.sample(layout), spec.upper_height_m.sample(layout)
    height = rise + upper
    kind = spec.kind.sample(layout)
    incline = np.radians(spec.incline_deg.sample(layout))
    run = rise / np.tan(incline)
    z_top = min(depth - 4.0, max(run + 4.0, spec.mezzanine_edge_fraction.sample(layout) * depth))
    z_start = z_top - run
    run_width = spec.width_m.sample(layout)
    tilt = np.radians(spec.tilt_deg.sample(layout))
    pair = bernoulli(layout, spec.pair_probability)
    gap = spec.run_gap_m.sample(layout)
    x_first = layout.uniform(3.0, width - 3.0 - (2 * run_width + gap + 0.6 if pair else run_width))
    centers = [x_first + run_width / 2]
    if pair:
        centers.append(centers[0] + run_width + 0.6 + gap)
    glazing.new_element(slab=True, thickness=spec.balustrade_thickness_m.sample(layout))
    elements, surfaces, runs = [], [], []
    for number, x in enumerate(centers):
        new, run_surfaces, bounds = _run(glazing, spec, layout, kind, x, z_start, run, rise, run_width, tilt,
                                         palette,
                                         number)
        elements += new
        surfaces += run_surfaces
        runs.append(bounds)
    # The mezzanine and the glass along its edge, leaving gaps where the runs arrive.
    surfaces.append(Surface("mezzanine", aabb_box([CLEARANCE, rise - _SLAB, z_top], [width - CLEARANCE, rise,
                                                                                     depth - CLEARANCE]),
                            palette.concrete, "shell"))
    edge_height = spec.balustrade_height_m.sample(layout)
    cuts = sorted([(b.center[0] - b.half_extents[0], b.center[0] + b.half_extents[0]) for b in runs])
    start = 0.3
    for number, (a, b) in enumerate(cuts + [(width - 0.3, width)]):
        if a - start > 1.0:
            wall = Wall(f"mezzanine_edge{number}", [start, rise, z_top + 0.05], _X, a - start, edge_height)
            elements.append(balustrade(glazing, wall, spec.pane_length_m.sample(layout), edge_height, True,
                                       wall.name))
        start = b
    walls = room_walls(width, depth, height)
    slots = WallSlots(walls)
    for wall in walls:
        if wall.name in ("east", "west", "south") and bernoulli(layout, spec.window_probability):
            glazing.new_element(slab=False)
            window = window_band(layout, config.panes, wall, slots, glazing, 6, min(rise - _SLAB, height))
            if window is not None:
                elements.append(window)
    surfaces += room_shell(width, depth, height, walls, elements, palette)
    areas = [Area(0.0, width, 0.0, z_top, 0.0, height), Area(0.0, width, z_top, depth, 0.0, rise - _SLAB),
             Area(0.0, width, z_top + 0.2, depth, rise, height)]
    lamps = [LampArea(0.0, width, 0.0, depth, height), LampArea(0.0, width, z_top, depth, rise - _SLAB)]
    ground_y = -config.exterior.ground_below_floor_m.sample(streams.exterior)
    site = Site(surfaces, elements, areas, lamps, (0.0, width, 0.0, depth), ground_y, obstacles=runs,
                blockers=[s.shape for s in surfaces if s.name.startswith(("run", "mezzanine"))],
                info={"stair_kind": kind, "runs": len(centers), "rise_m": float(rise),
                      "incline_deg": float(np.degrees(incline)), "tilt_deg": float(np.degrees(tilt)),
                      "ground_below_floor_m": float(-ground_y)})
    return finish_scene(config, streams, palette, glazing, site)


FAMILY = Family("stair", StairFamilyConfig, build_stair_scene)
