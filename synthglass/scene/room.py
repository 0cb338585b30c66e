"""The room shell and its glass elements: window bands, glass doors, floor-to-ceiling partitions.

The room is the box x in [0, width], z in [0, depth], y in [0, height] (world, y up, metres).
Each wall is a `Wall` with 2D coordinates (s along it, y up it, n along its normal into the
room). Openings cut into a wall are rectangles in (s, y); `split_wall` covers the rest of the wall
with non-overlapping rectangles. All panes of an element lie in their wall's plane (n = 0) and
are built from the same origin and axes, so coplanar rows share exactly one plane.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from synthglass.config import PanesConfig
from synthglass.scene.sampling import CLEARANCE, UP, bernoulli
from synthglass.scene.types import Box, GlassMaterial, Material, Pane, Rect, Surface

# Walls keep this much solid wall next to each corner and between two openings.
CORNER_MARGIN = 0.25
OPENING_GAP = 0.3


@dataclass(eq=False)
class Wall:
    """A vertical plane: world point of (s, y, n) = origin + s along + y UP + n inward."""

    name: str
    origin: np.ndarray
    along: np.ndarray
    length: float
    height: float

    def __post_init__(self) -> None:
        self.inward = np.cross(self.along, UP)  # along x up: the wall's normal into the room

    def point(self, s: float, y: float, n: float = 0.0) -> np.ndarray:
        return self.origin + s * self.along + y * UP + n * self.inward

    def rect(self, s0: float, s1: float, y0: float, y1: float) -> Rect:
        """The rectangle [s0, s1] x [y0, y1] in the wall plane; its normal is `inward`."""
        return Rect(self.point((s0 + s1) / 2, (y0 + y1) / 2), self.along, UP, (s1 - s0) / 2, (y1 - y0) / 2)

    def box(self, s0: float, s1: float, y0: float, y1: float, n0: float, n1: float) -> Box:
        rotation = np.stack([self.along, UP, self.inward], axis=1)
        center = self.point((s0 + s1) / 2, (y0 + y1) / 2, (n0 + n1) / 2)
        return Box(center, rotation, [(s1 - s0) / 2, (y1 - y0) / 2, (n1 - n0) / 2])

    def local(self, point) -> np.ndarray:
        """(s, y, n) of a world point."""
        offset = np.asarray(point, dtype=np.float64) - self.origin
        return np.array([offset @ self.along, offset[1], offset @ self.inward])


def room_walls(width: float, depth: float, height: float) -> list[Wall]:
    """The four outer walls, counter-clockwise seen from above, each facing into the room."""
    x, z = np.array([1.0, 0.0, 0.0]), np.array([0.0, 0.0, 1.0])
    return [
        Wall("south", np.array([0.0, 0.0, 0.0]), x, width, height),
        Wall("east", np.array([width, 0.0, 0.0]), z, depth, height),
        Wall("north", np.array([width, 0.0, depth]), -x, width, height),
        Wall("west", np.array([0.0, 0.0, depth]), -z, depth, height),
    ]


def split_wall(length: float, height: float, openings) -> list[tuple[float, float, float, float]]:
    """Non-overlapping rectangles (s0, s1, y0, y1) covering [0, length] x [0, height] minus openings.

    Openings are disjoint (s0, s1, y0, y1) inside the wall. Vertical strips between opening edges
    are cut around the openings, then equal pieces of neighbouring strips are merged.
    """
    edges = sorted({0.0, float(length)} | {o[0] for o in openings} | {o[1] for o in openings})
    pieces, open_runs = [], {}
    for a, b in zip(edges[:-1], edges[1:]):
        if b - a <= 0:
            continue
        covered = sorted((o[2], o[3]) for o in openings if o[0] <= a and o[1] >= b)
        free, y = [], 0.0
        for y0, y1 in covered:
            if y0 > y:
                free.append((y, y0))
            y = max(y, y1)
        if y < height:
            free.append((y, float(height)))
        for interval in list(open_runs):
            if interval not in free:
                pieces.append((open_runs.pop(interval), a) + interval)
        for interval in free:
            open_runs.setdefault(interval, a)
    pieces.extend((start, float(length)) + interval for interval, start in open_runs.items())
    return sorted(pieces)


@dataclass(eq=False)
class GlassElement:
    """A group of coplanar panes with their frames, in one wall or partition plane.

    `glass` is the (s0, s1, y0, y1) extent of all its panes; `opening` the hole it cuts into an
    outer wall (None for a partition); `sides` the sides (+1 = inward) a camera may view it from;
    `keepouts` boxes furniture must stay out of (door swings, handles, sills).
    """

    kind: str
    wall: Wall
    panes: list[Pane]
    frames: list[Box]
    glass: tuple[float, float, float, float]
    opening: tuple[float, float, float, float] | None
    sides: tuple[int, ...]
    exterior: bool
    solids: list[Rect] = field(default_factory=list)
    keepouts: list[Box] = field(default_factory=list)


class WallSlots:
    """Free stretches along each outer wall, so openings neither overlap nor touch corners."""

    def __init__(self, walls: list[Wall]):
        self.walls = walls
        self.taken = {wall.name: [] for wall in walls}

    def reserve(self, wall: Wall, s0: float, s1: float) -> None:
        self.taken[wall.name].append((s0, s1))

    def free(self, wall: Wall, length: float) -> list[tuple[float, float]]:
        """Intervals where an opening of `length` can start."""
        start, spans = CORNER_MARGIN, []
        for s0, s1 in sorted(self.taken[wall.name]) + [(wall.length - CORNER_MARGIN + OPENING_GAP,) * 2]:
            end = s0 - OPENING_GAP - length
            if end >= start:
                spans.append((start, end))
            start = max(start, s1 + OPENING_GAP)
        return spans

    def place(self, rng: np.random.Generator, wall: Wall, length: float) -> float | None:
        spans = self.free(wall, length)
        if not spans:
            return None
        widths = np.array([b - a for a, b in spans]) + 1e-3
        a, b = spans[int(rng.choice(len(spans), p=widths / widths.sum()))]
        s0 = float(rng.uniform(a, b))
        self.reserve(wall, s0, s0 + length)
        return s0


@dataclass(eq=False)
class PaneFactory:
    """Hands out panes with consecutive ids and the element's glass."""

    glass: GlassMaterial
    thickness: float
    next_id: int = 1

    def make(self, kind: str, wall: Wall, s0: float, s1: float, y0: float, y1: float) -> Pane:
        if self.thickness > 0:  # a slab's edge faces would otherwise lie on the frames' faces
            s0, s1, y0, y1 = s0 + CLEARANCE, s1 - CLEARANCE, y0 + CLEARANCE, y1 - CLEARANCE
        pane = Pane(self.next_id, kind, wall.rect(s0, s1, y0, y1), self.glass, self.thickness)
        self.next_id += 1
        return pane


def sample_glass(config: PanesConfig, rng: np.random.Generator) -> GlassMaterial:
    """One glass for a whole element: IOR, a green/blue transmittance tint, roughness."""
    strength = config.tint_strength.sample(rng)
    hue = rng.uniform(0.0, 1.0)  # 0 = green float glass, 1 = blue-grey
    tint = (1.0 - strength, 1.0 - strength * 0.3 * hue, 1.0 - strength * (0.6 - 0.5 * hue))
    return GlassMaterial(ior=config.ior.sample(rng), tint=tuple(float(t) for t in tint),
                         roughness=config.roughness.sample(rng))


def _bottom(y: float) -> float:
    """Solids that would stand on the floor start just above it (no coplanar faces)."""
    return max(y, CLEARANCE)


def _handle(wall: Wall, s: float, side: int) -> list[Box]:
    """A vertical pull bar on side `side` of the glass at s, on two stand-offs short of the glass."""
    n_bar = (0.06, 0.085) if side > 0 else (-0.085, -0.06)
    n_post = (CLEARANCE, 0.06) if side > 0 else (-0.06, -CLEARANCE)
    boxes = [wall.box(s - 0.0125, s + 0.0125, 0.8, 1.5, *n_bar)]
    for y in (0.88, 1.42):
        boxes.append(wall.box(s - 0.008, s + 0.008, y - 0.008, y + 0.008, *n_post))
    return boxes


def window_band(rng, config: PanesConfig, wall: Wall, slots: WallSlots, panes: PaneFactory,
                max_panes: int, room_height: float) -> GlassElement | None:
    """A row of windows (optionally two rows, split by a transom) in an outer wall."""
    frame, mullion = config.frame_width_m.sample(rng), config.mullion_width_m.sample(rng)
    depth = config.frame_depth_m.sample(rng)
    width = config.window_pane_width_m.sample(rng)
    if bernoulli(rng, config.window_full_height_probability):
        y0, y1 = 0.0, room_height
    else:
        y0 = config.window_sill_m.sample(rng)
        y1 = min(y0 + config.window_height_m.sample(rng), room_height - 0.15)
    transom = bernoulli(rng, config.window_transom_probability) and y1 - y0 > 1.6 and max_panes >= 2
    columns = min(config.window_panes.sample(rng), max_panes // 2 if transom else max_panes)
    if y1 - y0 - 2 * frame < 0.3:
        return None
    s0 = None
    while columns >= 1:
        total = 2 * frame + columns * width + (columns - 1) * mullion
        s0 = slots.place(rng, wall, total)
        if s0 is not None:
            break
        columns -= 1
    if s0 is None:
        return None
    s1 = s0 + total
    n0, n1 = -depth / 2, depth / 2
    gy0, gy1 = y0 + frame, y1 - frame
    frames = [wall.box(s0, s1, _bottom(y0), gy0, n0, n1),
              wall.box(s0, s1, gy1, min(y1, room_height - CLEARANCE), n0, n1),
              wall.box(s0, s0 + frame, gy0, gy1, n0, n1), wall.box(s1 - frame, s1, gy0, gy1, n0, n1)]
    rows = [(gy0, gy1)]
    if transom:
        middle = gy0 + (gy1 - gy0) * rng.uniform(0.55, 0.75)
        rows = [(gy0, middle - mullion / 2), (middle + mullion / 2, gy1)]
    element_panes = []
    for column in range(columns):
        cs0 = s0 + frame + column * (width + mullion)
        cs1 = cs0 + width
        if column < columns - 1:
            frames.append(wall.box(cs1, cs1 + mullion, gy0, gy1, n0, n1))
        if transom:
            frames.append(wall.box(cs0, cs1, rows[0][1], rows[1][0], n0, n1))
        for row_y0, row_y1 in rows:
            element_panes.append(panes.make("window", wall, cs0, cs1, row_y0, row_y1))
    keepouts = []
    if y0 > 0.1:  # an inside sill under the window
        sill = wall.box(s0 - 0.04, s1 + 0.04, y0 - 0.03, y0, CLEARANCE, n1 + 0.12)
        frames.append(sill)
        keepouts.append(wall.box(s0 - 0.04, s1 + 0.04, y0 - 0.06, room_height, CLEARANCE, n1 + 0.15))
    return GlassElement("window_band", wall, element_panes, frames, (s0 + frame, s1 - frame, gy0, gy1),
                        (s0, s1, y0, y1), (1,), True, keepouts=keepouts)


def glass_door(rng, config: PanesConfig, wall: Wall, slots: WallSlots, panes: PaneFactory,
               max_panes: int, room_height: float) -> GlassElement | None:
    """One or two framed glass door leaves from the floor, with kick rails and pull handles."""
    frame, depth = config.frame_width_m.sample(rng), config.frame_depth_m.sample(rng)
    leaves = min(config.door_leaves.sample(rng), max_panes)
    width = config.door_width_m.sample(rng)
    height = min(config.door_height_m.sample(rng), room_height - frame - 0.1)
    kick = rng.uniform(0.05, 0.25)
    total = 2 * frame + leaves * width + (leaves - 1) * frame
    s0 = slots.place(rng, wall, total)
    if s0 is None:
        return None
    s1 = s0 + total
    n0, n1 = -depth / 2, depth / 2
    frames = [wall.box(s0, s1, height, height + frame, n0, n1),
              wall.box(s0, s0 + frame, CLEARANCE, height, n0, n1),
              wall.box(s1 - frame, s1, CLEARANCE, height, n0, n1)]
    element_panes = []
    hinge_left = bernoulli(rng, 0.5)
    for leaf in range(leaves):
        ls0 = s0 + frame + leaf * (width + frame)
        ls1 = ls0 + width
        if leaf < leaves - 1:
            frames.append(wall.box(ls1, ls1 + frame, CLEARANCE, height, n0, n1))
        frames.append(wall.box(ls0, ls1, CLEARANCE, kick, n0, n1))
        element_panes.append(panes.make("door", wall, ls0, ls1, kick, height))
        closing_left = (leaf == 1) if leaves == 2 else not hinge_left
        frames.extend(_handle(wall, ls0 + 0.08 if closing_left else ls1 - 0.08, +1))
    swing = wall.box(s0, s1, 0.0, height, CLEARANCE, min(width, 1.2))
    return GlassElement("door", wall, element_panes, frames, (s0 + frame, s1 - frame, kick, height),
                        (s0, s1, 0.0, height + frame), (1,), True, keepouts=[swing])


def partition(rng, config: PanesConfig, width: float, depth: float, height: float, slots: WallSlots,
              panes: PaneFactory, max_panes: int) -> GlassElement | None:
    """A floor-to-ceiling glass wall across the room (plane z = const or x = const).

    A glass section of panes (with mullions, or butt-jointed), solid wall beside it where it does
    not span the room, optionally on a solid base, optionally with one pane as a door leaf.
    """
    across_x = bernoulli(rng, 0.5)  # True: plane z = c spanning x; False: plane x = c spanning z
    span, room_extent = (width, depth) if across_x else (depth, width)
    if room_extent < 3.0:
        return None
    walls = {wall.name: wall for wall in slots.walls}
    position = None
    for _ in range(6):  # its ends must not land on a window or door of the side walls
        candidate = rng.uniform(0.35, 0.65) * room_extent
        ends = (("east", candidate), ("west", depth - candidate)) if across_x else \
               (("south", candidate), ("north", width - candidate))
        if all(any(a <= s - 0.3 <= b for a, b in slots.free(walls[name], 0.6)) for name, s in ends):
            position = candidate
            for name, s in ends:
                slots.reserve(walls[name], s - 0.3, s + 0.3)
            break
    if position is None:
        return None
    if across_x:
        wall = Wall("partition", np.array([0.0, 0.0, position]), np.array([1.0, 0.0, 0.0]), span, height)
    else:
        wall = Wall("partition", np.array([position, 0.0, 0.0]), np.array([0.0, 0.0, 1.0]), span, height)
    frameless = bernoulli(rng, config.partition_frameless_probability)
    frame = 0.03 if frameless else config.frame_width_m.sample(rng)
    mullion = 0.0 if frameless else config.mullion_width_m.sample(rng)
    frame_depth = 0.06 if frameless else config.frame_depth_m.sample(rng)
    count = min(config.partition_panes.sample(rng), max_panes)
    pane_width = config.partition_pane_width_m.sample(rng)
    has_base = bernoulli(rng, config.partition_base_probability)
    base = config.partition_base_height_m.sample(rng) if has_base else 0.0
    door = count >= 2 and base == 0.0 and bernoulli(rng, config.partition_door_probability)
    usable = span - 2 * CLEARANCE
    section = 2 * frame + count * pane_width + (count - 1) * mullion
    if section > usable or usable - section < 0.4:  # fill the whole span
        pane_width = (usable - 2 * frame - (count - 1) * mullion) / count
        if pane_width < 0.3:
            return None
        s0 = CLEARANCE
    else:
        s0 = float(rng.choice([CLEARANCE, rng.uniform(0.4, usable - section), usable - section + CLEARANCE]))
    s1 = s0 + 2 * frame + count * pane_width + (count - 1) * mullion
    n0, n1 = -frame_depth / 2, frame_depth / 2
    rail = frame
    gy0, gy1 = base + rail, height - rail
    frames = [wall.box(s0, s1, _bottom(base), gy0, n0, n1), wall.box(s0, s1, gy1, height - CLEARANCE, n0, n1),
              wall.box(s0, s0 + frame, gy0, gy1, n0, n1), wall.box(s1 - frame, s1, gy0, gy1, n0, n1)]
    solids = [wall.rect(a, b, 0.0, height) for a, b in ((0.0, s0), (s1, span)) if b - a > 0.01]
    if base > 0:
        solids.append(wall.rect(s0, s1, 0.0, base))
    door_index = int(rng.integers(count)) if door else -1
    element_panes, keepouts = [], []
    for index in range(count):
        ps0 = s0 + frame + index * (pane_width + mullion)
        ps1 = ps0 + pane_width
        if index < count - 1 and mullion > 0:
            frames.append(wall.box(ps1, ps1 + mullion, gy0, gy1, n0, n1))
        kind = "door" if index == door_index else "partition"
        element_panes.append(panes.make(kind, wall, ps0, ps1, gy0, gy1))
        if kind == "door":
            for side in (1, -1):
                frames.extend(_handle(wall, ps1 - 0.08, side))
            keepouts.append(wall.box(ps0, ps1, 0.0, gy1, -min(pane_width, 1.2), min(pane_width, 1.2)))
    keepouts.append(wall.box(0.0, span, 0.0, height, -0.15, 0.15))
    return GlassElement("partition", wall, element_panes, frames, (s0 + frame, s1 - frame, gy0, gy1), None,
                        (1, -1), False, solids=solids, keepouts=keepouts)


def build_elements(rng: np.random.Generator, config: PanesConfig, width: float, depth: float,
                   height: float, walls: list[Wall]) -> list[GlassElement]:
    """Glass elements until the sampled pane count is used up (bounded tries, at least one pane)."""
    budget = config.count.sample(rng)
    slots = WallSlots(walls)
    factory = PaneFactory(sample_glass(config, rng), config.thickness_m.sample(rng))
    elements: list[GlassElement] = []
    for _ in range(16):
        if budget <= 0:
            break
        kind = config.elements.sample(rng)
        factory.glass = sample_glass(config, rng)
        if kind == "partition":
            if any(e.kind == "partition" for e in elements):
                continue
            element = partition(rng, config, width, depth, height, slots, factory, budget)
        else:
            build = window_band if kind == "window_band" else glass_door
            element = None
            for index in rng.permutation(len(walls)):
                element = build(rng, config, walls[int(index)], slots, factory, budget, height)
                if element is not None:
                    break
        if element is not None:
            elements.append(element)
            budget -= len(element.panes)
    if not elements:  # a plain window in the middle of the longest wall
        wall = max(walls, key=lambda w: w.length)
        span = min(1.2, wall.length - 2 * CORNER_MARGIN - 0.1)
        s0 = (wall.length - span) / 2
        frames = [wall.box(s0, s0 + span, 0.85, 0.9, -0.04, 0.04),
                  wall.box(s0, s0 + span, 2.1, 2.15, -0.04, 0.04),
                  wall.box(s0, s0 + 0.05, 0.9, 2.1, -0.04, 0.04),
                  wall.box(s0 + span - 0.05, s0 + span, 0.9, 2.1, -0.04, 0.04)]
        pane = factory.make("window", wall, s0 + 0.05, s0 + span - 0.05, 0.9, 2.1)
        glass = (s0 + 0.05, s0 + span - 0.05, 0.9, 2.1)
        elements.append(GlassElement("window_band", wall, [pane], frames, glass, (s0, s0 + span, 0.85, 2.15),
                                     (1,), True))
    return elements


def shell_rects(width: float, depth: float, height: float, walls: list[Wall],
                elements: list[GlassElement]) -> dict[str, list[Rect]]:
    """Floor, ceiling and each outer wall split around its openings: {name: rects}."""
    floor = Rect([width / 2, 0.0, depth / 2], [0, 0, 1], [1, 0, 0], depth / 2, width / 2)
    ceiling = Rect([width / 2, height, depth / 2], [1, 0, 0], [0, 0, 1], width / 2, depth / 2)
    rects = {"floor": [floor], "ceiling": [ceiling]}
    for wall in walls:
        openings = [e.opening for e in elements if e.wall is wall and e.opening is not None]
        rects[wall.name] = [wall.rect(*piece) for piece in split_wall(wall.length, wall.height, openings)]
    return rects


def frame_surfaces(elements: list[GlassElement], material: Material) -> list[Surface]:
    surfaces = []
    for number, element in enumerate(elements):
        for index, box in enumerate(element.frames):
            surfaces.append(Surface(f"{element.kind}{number}_frame{index}", box, material, "frame"))
    return surfaces
