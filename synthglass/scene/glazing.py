"""What a pane looks like and how it is held: glass (tint, coating, roughness), thin sheet or closed
slab, frame profiles (box bars, glazing beads, patch plates), frosted bands, dirt and stickers.

Everything is laid out in a wall's (s, y, n) coordinates (`room.Wall`: s along it, y up it, n along
its normal), so that every piece of one opening lies in exactly the same plane. CONVENTIONS
labelling: a frosted band is glass (its own pane, coplanar with the clear parts, so the same plane
id); stickers, beads and plates are opaque Surfaces in front of the glass and are not glass.

Limitations: every pane is a plane (the network regresses planes; curved glass is not modelled,
curved facades are approximated by facets, see curtain_wall.py); roughness is uniform per pane
(a frosted band is a separate pane; dirt is a slight roughness of the whole pane); the renderer's
rough glass passes no direct sunlight, so sunlit families keep dirt rare.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from synthglass.family_schema import PanesConfig
from synthglass.scene.sampling import CLEARANCE, UP, bernoulli
from synthglass.scene.types import Box, GlassMaterial, Material, Pane, Surface

# Stickers stay this far inside a pane's edges (clear of frames and beads).
_STICKER_INSET = 0.03


def ior_for_reflectance(reflectance: float) -> float:
    """Index of refraction whose Fresnel reflectance at normal incidence, ((n-1)/(n+1))^2, is
    `reflectance`."""
    root = float(np.sqrt(reflectance))
    return (1.0 + root) / (1.0 - root)


def sample_glass(config: PanesConfig, rng: np.random.Generator) -> GlassMaterial:
    """One glass: a tint of the chosen hue, the IOR (or that of a reflective coating), roughness."""
    strength = config.tint_strength.sample(rng)
    hue = config.tint_hue.sample(rng)
    color = config.tint_color.sample(rng)
    if color == "float_glass":  # hue 0 = green float glass, 1 = blue-grey
        tint = (1.0 - strength, 1.0 - strength * 0.3 * hue, 1.0 - strength * (0.6 - 0.5 * hue))
    elif color == "grey":
        tint = (1.0 - strength, 1.0 - strength, 1.0 - strength * (0.9 + 0.1 * hue))
    else:  # bronze
        tint = (1.0 - 0.45 * strength, 1.0 - 0.75 * strength, 1.0 - strength)
    ior = config.ior.sample(rng)
    if bernoulli(rng, config.coated_probability):
        ior = ior_for_reflectance(config.coated_reflectance.sample(rng))
    return GlassMaterial(ior=float(ior), tint=tuple(float(t) for t in tint),
                         roughness=config.roughness.sample(rng))


def _overlap(a, b) -> bool:
    """Whether two (s0, s1, y0, y1) boxes overlap with positive area."""
    return a[0] < b[1] and b[0] < a[1] and a[2] < b[3] and b[2] < a[3]


@dataclass(eq=False)
class Glazing:
    """Hands out panes with consecutive ids 1, 2, ... and dresses them; one per scene.

    `new_element` draws the glass, thickness and frame profile of the next element; `glaze` fills
    one opening. Stickers go to `decals` (Surfaces of category "decal").
    """

    config: PanesConfig
    rng: np.random.Generator
    decal_materials: list[Material]
    next_id: int = 1
    glass: GlassMaterial = field(default_factory=GlassMaterial)
    thickness: float = 0.0
    profile: str = "box"
    bead: float = 0.015
    decals: list[Surface] = field(default_factory=list)

    def new_element(self, slab: bool | None = None, thickness: float | None = None) -> None:
        """Draw the next element's look. slab: force (True/False) or draw (None) whether it is a
        closed slab; thickness: a fixed slab thickness instead of `thickness_m`."""
        config, rng = self.config, self.rng
        self.glass = sample_glass(config, rng)
        drawn = config.thickness_m.sample(rng)
        is_slab = bernoulli(rng, config.slab_probability)
        if slab is not None:
            is_slab = slab
        self.thickness = (drawn if thickness is None else thickness) if is_slab else 0.0
        self.profile = config.frame_profile.sample(rng)
        self.bead = config.bead_width_m.sample(rng)

    def pane(self, kind: str, wall, s0: float, s1: float, y0: float, y1: float,
             glass: GlassMaterial | None = None) -> Pane:
        """One pane on [s0, s1] x [y0, y1] of `wall` (a slab is kept CLEARANCE off its frame)."""
        if self.thickness > 0:
            s0, s1, y0, y1 = s0 + CLEARANCE, s1 - CLEARANCE, y0 + CLEARANCE, y1 - CLEARANCE
        pane = Pane(self.next_id, kind, wall.rect(s0, s1, y0, y1), glass or self.glass, self.thickness)
        self.next_id += 1
        return pane

    def glaze(self, kind: str, wall, s0: float, s1: float, y0: float, y1: float,
              frame_depth: float | None = None, frameless: bool = False) -> tuple[list[Pane], list[Box]]:
        """Panes filling the opening [s0, s1] x [y0, y1] and the opaque pieces that hold them.

        A frosted band (vertical walls only) splits the opening into coplanar pieces; each piece
        may be dirty. frame_depth: depth of the surrounding frame, for glazing beads (profile
        "beaded"); frameless: the glass may be held by patch plates (profile "patch").
        """
        config, rng = self.config, self.rng
        rows = [(y0, y1, False)]
        if bernoulli(rng, config.frosted_band_probability) and np.allclose(wall.up, UP):
            center = config.frosted_band_center_m.sample(rng)
            half = config.frosted_band_height_m.sample(rng) / 2
            b0, b1 = max(center - half, y0), min(center + half, y1)
            if b1 - b0 > 0.02:
                rows = [(a, b, frosted) for a, b, frosted in
                        ((y0, b0, False), (b0, b1, True), (b1, y1, False)) if b - a > 0.02]
        panes = []
        for a, b, frosted in rows:
            glass = self.glass
            if frosted:
                glass = dataclasses.replace(glass, roughness=config.frosted_roughness.sample(rng))
            if bernoulli(rng, config.dirt_probability):
                glass = dataclasses.replace(glass, roughness=max(glass.roughness,
                                                                 config.dirt_roughness.sample(rng)))
            panes.append(self.pane(kind, wall, s0, s1, a, b, glass))
        holders: list[Box] = []
        if self.profile == "beaded" and frame_depth is not None:
            holders += self._beads(wall, s0, s1, y0, y1, frame_depth)
        if self.profile == "patch" and frameless:
            holders += self._plates(wall, s0, s1, y0, y1)
        inset = _STICKER_INSET + (self.bead if self.profile == "beaded" else 0.08)
        if bernoulli(rng, config.sticker_probability):
            self._stickers(wall, s0 + inset, s1 - inset, y0 + inset, y1 - inset, panes[0].id)
        return panes, holders

    def _beads(self, wall, s0, s1, y0, y1, depth: float) -> list[Box]:
        """Four beads per face lapping `bead` over the glass edge, between the glass and the frame's
        face (n from thickness / 2 + CLEARANCE to depth / 2), laid out without overlaps."""
        near, far, b = self.thickness / 2 + CLEARANCE, depth / 2, self.bead
        if far - near < 0.005 or s1 - s0 < 3 * b or y1 - y0 < 3 * b:
            return []
        boxes = []
        for sign in (1.0, -1.0):
            n0, n1 = sorted((sign * near, sign * far))
            boxes += [wall.box(s0, s1, y0, y0 + b, n0, n1), wall.box(s0, s1, y1 - b, y1, n0, n1),
                      wall.box(s0, s0 + b, y0 + b, y1 - b, n0, n1), wall.box(s1 - b, s1, y0 + b, y1 - b, n0,
                                                                             n1)]
        return boxes

    def _plates(self, wall, s0, s1, y0, y1) -> list[Box]:
        """Square plates clamping the glass near its four corners, one on each face."""
        size = self.config.patch_plate_size_m.sample(self.rng)
        if s1 - s0 < 3 * size or y1 - y0 < 3 * size:
            return []
        near = self.thickness / 2 + CLEARANCE
        boxes = []
        for cs in (s0 + 0.02, s1 - 0.02 - size):
            for cy in (y0 + 0.02, y1 - 0.02 - size):
                for n0, n1 in ((near, near + 0.012), (-near - 0.012, -near)):
                    boxes.append(wall.box(cs, cs + size, cy, cy + size, n0, n1))
        return boxes

    def _stickers(self, wall, s0, s1, y0, y1, pane_id: int) -> None:
        """Non-overlapping stickers `sticker_offset_m` in front of one face of the area [s0, s1] x
        [y0, y1]."""
        config, rng = self.config, self.rng
        placed: list[tuple[float, float, float, float]] = []
        side = 1.0 if bernoulli(rng, 0.5) else -1.0
        offset = self.thickness / 2 + config.sticker_offset_m.sample(rng)
        for _ in range(config.sticker_count.sample(rng)):
            width = config.sticker_size_m.sample(rng)
            height = width * config.sticker_aspect.sample(rng)
            if s1 - s0 <= width or y1 - y0 <= height:
                continue
            a, c = rng.uniform(s0, s1 - width), rng.uniform(y0, y1 - height)
            box = (a, a + width, c, c + height)
            if any(_overlap(box, other) for other in placed):
                continue
            placed.append(box)
            material = self.decal_materials[int(rng.integers(len(self.decal_materials)))]
            rect = wall.rect(*box).offset(side * offset)
            self.decals.append(Surface(f"sticker{pane_id}_{len(placed)}", rect, material, "decal"))
