"""A curtain wall of vertical facets turned by small angles (multi-angle glass) in front of a room.

The room is x in [0, width], z in [0, depth]; its south side is the curtain wall: a polyline of
equal facets from (0, 0, 0) to (width, 0, 0). `arc`: every joint turns the same way by the facet
angle (the wall bulges outwards, to z < 0, symmetric about the middle); `zigzag`: the joints
alternate. Each facet is one plane (rows of panes split by transoms are coplanar within it), so
neighbouring facets are distinct planes a few degrees apart. Mullion boxes stand on the joints,
along the bisector of the two facets; panes stop where they leave a mullion. The camera stands in
the room or outside in front of the facade; a solid facade continues above the room.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from synthglass.family_schema import Choice, Family, FamilyConfig, IntRange, Range, probability
from synthglass.scene.lighting import LampArea
from synthglass.scene.room import GlassElement, Wall
from synthglass.scene.sampling import CLEARANCE, UP, Area
from synthglass.scene.site import Site, finish_scene, start_scene
from synthglass.scene.types import Box, Rect, Scene, Surface
from synthglass.typed_config import section, setting


@dataclass(frozen=True)
class CurtainWallConfig:
    """A room behind a curtain wall of vertical facets turned by small angles (multi-angle glass)."""

    facets: IntRange = setting(IntRange(3, 9), "facets side by side", 2, 60)
    facet_width_m: Range = setting(Range(1.2, 2.4), "width of one facet", 0.3, 20.0)
    facet_angle_deg: Range = setting(Range(2.0, 15.0), "angle between neighbouring facets", 0.5, 45.0)
    layout: Choice = setting(Choice.of(arc=0.6, zigzag=0.4),
                          "arc: every joint turns the same way; zigzag: joints alternate",
                          options=("arc", "zigzag"))
    rows: IntRange = setting(IntRange(1, 3), "panes above each other in a facet (coplanar)", 1, 20)
    room_depth_m: Range = setting(Range(6.0, 14.0), "depth of the room behind the wall", 2.0, 200.0)
    height_m: Range = setting(Range(3.0, 5.5), "floor to ceiling", 2.0, 50.0)
    transom_height_fraction: Range = setting(
        Range(0.25, 0.8), "height of each transom between a facet's rows, as a fraction of the floor "
        "to ceiling height (one draw per transom, sorted)", 0.05, 0.95, added_later=True)
    facade_above_m: Range = setting(
        Range(3.0, 12.0), "height of the solid facade above the glass", 0.1, 500.0, added_later=True)
    camera_outside_probability: float = probability(
        0.35, "the camera stands outside, in front of the facade (else in the room)")


@dataclass(frozen=True)
class CurtainWallFamilyConfig(FamilyConfig):
    """A family of builder curtain_wall."""

    sections: ClassVar[tuple[str, ...]] = ("curtain_wall",)

    curtain_wall: CurtainWallConfig = section(CurtainWallConfig, "layout of builder curtain_wall")

    def lowest_ceilings(self) -> list[tuple[str, Range, float]]:
        return [("curtain_wall.height_m", self.curtain_wall.height_m, 0.0)]


_X, _Y, _Z = np.eye(3)
# Total turn of an arc, so that its bulge stays moderate.
_MAX_TURN = np.radians(70.0)


def facet_headings(layout: str, count: int, angle: float) -> np.ndarray:
    """Heading of each facet (radians from +x towards +z) of a wall from x = 0 to x = width."""
    if layout == "arc":
        return -0.5 * (count - 1) * angle + angle * np.arange(count)
    return 0.5 * angle * np.where(np.arange(count) % 2 == 0, -1.0, 1.0)


def build_curtain_wall_scene(config: CurtainWallFamilyConfig, rng: np.random.Generator) -> Scene:
    streams, palette, glazing = start_scene(config, rng)
    layout_rng, spec, panes_config = streams.layout, config.curtain_wall, config.panes
    layout = spec.layout.sample(layout_rng)
    count = spec.facets.sample(layout_rng)
    if layout == "zigzag" and count % 2:  # an even count ends the zigzag back on z = 0
        count += 1
    angle = np.radians(spec.facet_angle_deg.sample(layout_rng))
    if layout == "arc" and (count - 1) * angle > _MAX_TURN:
        angle = _MAX_TURN / (count - 1)
    facet = spec.facet_width_m.sample(layout_rng)
    depth, height = spec.room_depth_m.sample(layout_rng), spec.height_m.sample(layout_rng)
    headings = facet_headings(layout, count, angle)
    directions = np.stack([np.cos(headings), np.zeros(count), np.sin(headings)], axis=1)
    joints = np.concatenate([[np.zeros(3)], np.cumsum(facet * directions, axis=0)])
    joints[-1, 2] = 0.0  # exactly back on z = 0 (rounding)
    width = float(joints[-1, 0])
    z_lo, z_hi = float(joints[:, 2].min()), float(joints[:, 2].max())

    glazing.new_element(slab=False)  # sunlit: thin sheets
    mullion = panes_config.mullion_width_m.sample(layout_rng)
    mullion_depth = panes_config.frame_depth_m.sample(layout_rng)
    frame = panes_config.frame_width_m.sample(layout_rng)
    rows = spec.rows.sample(layout_rng)
    cuts = np.sort(spec.transom_height_fraction.sample(layout_rng, rows - 1)) * height
    elements, frames_of_joints = [], []
    for i in range(count):
        wall = Wall(f"facet{i}", joints[i], directions[i], facet, height)
        # Pane ends stay outside the joint mullions: a joint turning by a puts the mullion's face
        # at a / 2 to this facet.
        ends = []
        for joint, turn in ((i, headings[i] - headings[i - 1] if i else None),
                            (i + 1, headings[i + 1] - headings[i] if i + 1 < count else None)):
            if turn is None:
                ends.append(frame)  # against the room's side wall: a plain stile
            else:
                half = abs(turn) / 2
                ends.append((mullion / 2 + mullion_depth / 2 * np.tan(half)) / np.cos(half) + CLEARANCE)
        s0, s1 = ends[0], facet - ends[1]
        n0, n1 = -mullion_depth / 2, mullion_depth / 2
        frames = [wall.box(s0, s1, 2 * CLEARANCE, frame, n0, n1), wall.box(s0, s1, height - frame,
                                                                           height - 2 * CLEARANCE, n0, n1)]
        if i == 0:
            frames.append(wall.box(CLEARANCE, s0, 2 * CLEARANCE, height - 2 * CLEARANCE, n0, n1))
        if i == count - 1:
            frames.append(wall.box(s1, facet - CLEARANCE, 2 * CLEARANCE, height - 2 * CLEARANCE, n0, n1))
        bands = [frame] + [c for cut in cuts for c in (cut - mullion / 2,
                                                       cut + mullion / 2)] + [height - frame]
        element_panes = []
        for k in range(0, len(bands), 2):
            y0, y1 = bands[k], bands[k + 1]
            new, holders = glazing.glaze("curtain_wall", wall, s0, s1, y0, y1, mullion_depth)
            element_panes += new
            frames += holders
            if k + 2 < len(bands):
                frames.append(wall.box(s0, s1, y1, bands[k + 2], n0, n1))
        elements.append(GlassElement("curtain_wall", wall, element_panes, frames, (s0, s1, frame,
                                                                                   height - frame),
                                     None, (1, -1), True))
        if i > 0:  # the mullion on the joint with the previous facet, along the bisector
            bisector = directions[i - 1] + directions[i]
            bisector /= np.linalg.norm(bisector)
            rotation = np.stack([bisector, UP, np.cross(bisector, UP)], axis=1)
            center = joints[i] + [0.0, height / 2, 0.0]
            frames_of_joints.append(Box(center, rotation, [mullion / 2, height / 2 - CLEARANCE,
                                                           mullion_depth / 2]))
    elements[0].frames += frames_of_joints
    outside = spec.camera_outside_probability
    for element in elements:
        element.side_weights = (1.0 - outside, outside)

    # The room: floor and ceiling reach the outermost facet (a slab edge outside the glass where
    # the wall bulges), side walls and back wall, and a solid facade above the glass.
    x_mid, z_mid = width / 2, (z_lo + depth) / 2
    half_x, half_z = width / 2, (depth - z_lo) / 2
    surfaces = [
        Surface("floor0", Rect([x_mid, 0.0, z_mid], _Z, _X, half_z, half_x), palette.floor, "shell"),
        Surface("ceiling0", Rect([x_mid, height, z_mid], _X, _Z, half_x, half_z), palette.ceiling, "shell"),
        Surface("west0", Rect([0.0, height / 2, depth / 2], _Z, _Y, depth / 2, height / 2), palette.walls,
                "shell"),
        Surface("east0", Rect([width, height / 2, depth / 2], _Z, _Y, depth / 2, height / 2), palette.walls,
                "shell"),
        Surface("north0", Rect([x_mid, height / 2, depth], _X, _Y, half_x, height / 2), palette.walls,
                "shell"),
    ]
    above = spec.facade_above_m.sample(layout_rng)
    for i in range(count):
        wall = Wall(f"facade{i}", joints[i], directions[i], facet, height + above)
        surfaces.append(Surface(f"facade{i}", wall.rect(0.0, facet, height, height + above),
                                palette.facades[0],
                                "shell"))
    ground_y = -config.exterior.ground_below_floor_m.sample(streams.exterior)
    street = max(6.0, depth)
    areas = [Area(0.0, width, max(z_hi, 0.0) + 0.05, depth, 0.0, height),
             Area(-street, width + street, z_lo - street, z_lo - 0.5, ground_y, ground_y + 30.0,
                  outdoor=True)]
    site = Site(surfaces, elements, areas, [LampArea(0.0, width, max(z_hi, 0.0), depth, height)],
                (-1.0, width + 1.0, z_lo - 1.0, depth), ground_y,
                info={"facets": count, "facet_angle_deg": float(np.degrees(angle)), "facet_layout": layout,
                      "room_size_m": [width, depth, float(height)], "ground_below_floor_m": float(-ground_y)})
    return finish_scene(config, streams, palette, glazing, site)


FAMILY = Family("curtain_wall", CurtainWallFamilyConfig, build_curtain_wall_scene)
