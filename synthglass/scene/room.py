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

from synthglass.family_schema import PanesConfig, weighted_index
from synthglass.scene.glazing import Glazing
from synthglass.scene.sampling import CLEARANCE, UP, bernoulli
from synthglass.scene.types import Box, Material, Pane, Rect, Surface

# Walls keep this much solid wall next to each corner and between two openings.
CORNER_MARGIN = 0.25
OPENING_GAP = 0.3


@dataclass(eq=False)
class Wall:
    """A plane with 2D coordinates: world point of (s, y, n) = origin + s along + y up + n inward.

    `up` is world up for walls and partitions; a tilted balustrade or a skylight passes its own
    (unit, orthogonal to `along`). inward = along x up is the plane's normal (into the room).
    """

    name: str
    origin: np.ndarray
    along: np.ndarray
    length: float
    height: float
    up: np.ndarray = field(default_factory=lambda: UP.copy())

    def __post_init__(self) -> None:
        self.origin = np.asarray(self.origin, dtype=np.float64)
        self.along = np.asarray(self.along, dtype=np.float64)
        self.up = np.asarray(self.up, dtype=np.float64)
        self.inward = np.cross(self.along, self.up)  # along x up: the wall's normal into the room

    def point(self, s: float, y: float, n: float = 0.0) -> np.ndarray:
        return self.origin + s * self.along + y * self.up + n * self.inward

    def rect(self, s0: float, s1: float, y0: float, y1: float) -> Rect:
        """The rectangle [s0, s1] x [y0, y1] in the wall plane; its normal is `inward`."""
        return Rect(self.point((s0 + s1) / 2, (y0 + y1) / 2), self.along, self.up, (s1 - s0) / 2,
                    (y1 - y0) / 2)

    def box(self, s0: float, s1: float, y0: float, y1: float, n0: float, n1: float) -> Box:
        rotation = np.stack([self.along, self.up, self.inward], axis=1)
        center = self.point((s0 + s1) / 2, (y0 + y1) / 2, (n0 + n1) / 2)
        return Box(center, rotation, [(s1 - s0) / 2, (y1 - y0) / 2, (n1 - n0) / 2])

    def local(self, point) -> np.ndarray:
        """(s, y, n) of a world point."""
        offset = np.asarray(point, dtype=np.float64) - self.origin
        return np.array([offset @ self.along, offset @ self.up, offset @ self.inward])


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
    `keepouts` boxes furniture must stay out of (door swings, handles, sills); `floor_y` the
    height of the floor it stands on; `side_weights` how often a camera takes each side (None:
    equally often); `target` whether the camera may aim at it.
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
    floor_y: float = 0.0
    side_weights: tuple[float, ...] | None = None
    target: bool = True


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
        a, b = spans[weighted_index(rng, widths)]
        s0 = float(rng.uniform(a, b))
        self.reserve(wall, s0, s0 + length)
        return s0


def _bottom(y: float) -> float:
    """Solids that would stand on the floor start just above it (no coplanar faces)."""
    return max(y, CLEARANCE)


def handle_boxes(wall: Wall, s: float, side: int, thickness: float = 0.0, floor: float = 0.0) -> list[Box]:
    """A vertical pull bar on side `side` of glass at s (floor: the door's floor in wall
    coordinates), on two stand-offs that stop CLEARANCE short of the glass face."""
    near = thickness / 2 + CLEARANCE
    n_bar = (0.06 + near, 0.085 + near) if side > 0 else (-0.085 - near, -0.06 - near)
    n_post = (near, 0.06 + near) if side > 0 else (-0.06 - near, -near)
    boxes = [wall.box(s - 0.0125, s + 0.0125, floor + 0.8, floor + 1.5, *n_bar)]
    for y in (0.88, 1.42):
        boxes.append(wall.box(s - 0.008, s + 0.008, floor + y - 0.008, floor + y + 0.008, *n_post))
    return boxes


def window_band(rng, config: PanesConfig, wall: Wall, slots: WallSlots, glazing: Glazing,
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
        middle = gy0 + (gy1 - gy0) * config.window_transom_height_fraction.sample(rng)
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
            panes, holders = glazing.glaze("window", wall, cs0, cs1, row_y0, row_y1, depth)
            element_panes += panes
            frames += holders
    keepouts = []
    if y0 > 0.1:  # an inside sill under the window
        sill = wall.box(s0 - 0.04, s1 + 0.04, y0 - 0.03, y0, CLEARANCE, n1 + 0.12)
        frames.append(sill)
        keepouts.append(wall.box(s0 - 0.04, s1 + 0.04, y0 - 0.06, room_height, CLEARANCE, n1 + 0.15))
    return GlassElement("window_band", wall, element_panes, frames, (s0 + frame, s1 - frame, gy0, gy1),
                        (s0, s1, y0, y1), (1,), True, keepouts=keepouts)


def glazed_grid(glazing: Glazing, kind: str, wall: Wall, s0: float, s1: float, y0: float, y1: float,
                columns: int, rows: int, frame: float, mullion: float, depth: float
                ) -> tuple[list[Pane], list[Box]]:
    """A framed grid of `columns` x `rows` equal panes on [s0, s1] x [y0, y1] of `wall`: a frame of
    face width `frame` around it, mullions between columns (full height) and transoms between rows
    (one per column, so that no two bars overlap), all `depth` deep across the glass."""
    n0, n1 = -depth / 2, depth / 2
    gs0, gs1, gy0, gy1 = s0 + frame, s1 - frame, y0 + frame, y1 - frame
    frames = [wall.box(s0, s1, y0, gy0, n0, n1), wall.box(s0, s1, gy1, y1, n0, n1),
              wall.box(s0, gs0, gy0, gy1, n0, n1), wall.box(gs1, s1, gy0, gy1, n0, n1)]
    width = (gs1 - gs0 - (columns - 1) * mullion) / columns
    height = (gy1 - gy0 - (rows - 1) * mullion) / rows
    panes = []
    for column in range(columns):
        cs0 = gs0 + column * (width + mullion)
        if column < columns - 1:
            frames.append(wall.box(cs0 + width, cs0 + width + mullion, gy0, gy1, n0, n1))
        for row in range(rows):
            ry0 = gy0 + row * (height + mullion)
            if row < rows - 1:
                frames.append(wall.box(cs0, cs0 + width, ry0 + height, ry0 + height + mullion, n0, n1))
            new, holders = glazing.glaze(kind, wall, cs0, cs0 + width, ry0, ry0 + height, depth)
            panes += new
            frames += holders
    return panes, frames


def door_leaves(rng, config: PanesConfig, wall: Wall, s0: float, leaves: int, width: float,
                height: float, glazing: Glazing, sides: tuple[int, ...]
                ) -> tuple[list[Pane], list[Box], tuple[float, float, float, float]]:
    """Framed glass door leaves side by side from s0 on the floor (kick rails, pull handles on
    `sides`): (panes, frames, (s0, s1, frame width, kick rail height))."""
    frame, depth = config.frame_width_m.sample(rng), config.frame_depth_m.sample(rng)
    kick = config.door_kick_rail_m.sample(rng)
    total = 2 * frame + leaves * width + (leaves - 1) * frame
    s1 = s0 + total
    n0, n1 = -depth / 2, depth / 2
    frames = [wall.box(s0, s1, height, height + frame, n0, n1),
              wall.box(s0, s0 + frame, CLEARANCE, height, n0, n1),
              wall.box(s1 - frame, s1, CLEARANCE, height, n0, n1)]
    panes = []
    hinge_left = bernoulli(rng, 0.5)
    for leaf in range(leaves):
        ls0 = s0 + frame + leaf * (width + frame)
        ls1 = ls0 + width
        if leaf < leaves - 1:
            frames.append(wall.box(ls1, ls1 + frame, CLEARANCE, height, n0, n1))
        frames.append(wall.box(ls0, ls1, CLEARANCE, kick, n0, n1))
        leaf_panes, holders = glazing.glaze("door", wall, ls0, ls1, kick, height, depth)
        panes += leaf_panes
        frames += holders
        closing_left = (leaf == 1) if leaves == 2 else not hinge_left
        for side in sides:
            frames.extend(handle_boxes(wall, ls0 + 0.08 if closing_left else ls1 - 0.08, side,
                                       glazing.thickness))
    return panes, frames, (s0, s1, frame, kick)


def glass_door(rng, config: PanesConfig, wall: Wall, slots: WallSlots, glazing: Glazing,
               max_panes: int, room_height: float) -> GlassElement | None:
    """One or two framed glass door leaves from the floor, with kick rails and pull handles."""
    leaves = min(config.door_leaves.sample(rng), max_panes)
    width = config.door_width_m.sample(rng)
    height = min(config.door_height_m.sample(rng), room_height - config.frame_width_m.hi - 0.1)
    total = 2 * config.frame_width_m.hi + leaves * width + (leaves - 1) * config.frame_width_m.hi
    s0 = slots.place(rng, wall, total)
    if s0 is None:
        return None
    panes, frames, (_, s1, frame, kick) = door_leaves(rng, config, wall, s0, leaves, width, height,
                                                      glazing, (1,))
    swing = wall.box(s0, s1, 0.0, height, CLEARANCE, min(width, 1.2))
    return GlassElement("door", wall, panes, frames, (s0 + frame, s1 - frame, kick, height),
                        (s0, s1, 0.0, height + frame), (1,), True, keepouts=[swing])


@dataclass(frozen=True)
class PartitionStyle:
    """How a glass wall is framed: butt-jointed (frameless) or with frames and mullions."""

    frameless: bool
    frame: float
    mullion: float
    frame_depth: float

    @staticmethod
    def sample(rng: np.random.Generator, config: PanesConfig) -> "PartitionStyle":
        frameless = bernoulli(rng, config.partition_frameless_probability)
        if frameless:
            return PartitionStyle(True, 0.03, 0.0, 0.06)
        return PartitionStyle(False, config.frame_width_m.sample(rng), config.mullion_width_m.sample(rng),
                              config.frame_depth_m.sample(rng))


def glazed_wall(rng, config: PanesConfig, wall: Wall, height: float, glazing: Glazing, max_panes: int,
                fill: bool = False, allow_door: bool = True, sides: tuple[int, ...] = (1, -1),
                style: PartitionStyle | None = None) -> GlassElement | None:
    """A floor-to-`height` glass wall in `wall`'s plane over s in [0, wall.length].

    A glass section of panes (with mullions, or butt-jointed), solid wall beside it where it does
    not span the wall (or always spanning it with `fill`), optionally on a solid base, optionally
    with one or two neighbouring panes as door leaves (`panes.door_leaves`). Its `solids` are the
    solid pieces of the plane.
    """
    span = wall.length
    style = style or PartitionStyle.sample(rng, config)
    frameless, frame, mullion, frame_depth = style.frameless, style.frame, style.mullion, style.frame_depth
    count = min(config.partition_panes.sample(rng), max_panes)
    pane_width = config.partition_pane_width_m.sample(rng)
    has_base = bernoulli(rng, config.partition_base_probability)
    base = config.partition_base_height_m.sample(rng) if has_base else 0.0
    door = (allow_door and count >= 2 and base == 0.0 and bernoulli(rng, config.partition_door_probability))
    usable = span - 2 * CLEARANCE
    section = 2 * frame + count * pane_width + (count - 1) * mullion
    if fill or section > usable or usable - section < 0.4:  # fill the whole span
        count = max(1, min(count, int((usable - 2 * frame + mullion) // (0.3 + mullion))))
        pane_width = (usable - 2 * frame - (count - 1) * mullion) / count
        if pane_width < 0.3:
            return None
        s0 = CLEARANCE
    else:
        s0 = float(rng.choice([CLEARANCE, rng.uniform(0.4, usable - section), usable - section + CLEARANCE]))
    s1 = s0 + 2 * frame + count * pane_width + (count - 1) * mullion
    n0, n1 = -frame_depth / 2, frame_depth / 2
    gy0, gy1 = base + frame, height - frame
    frames = [wall.box(s0, s1, _bottom(base), gy0, n0, n1), wall.box(s0, s1, gy1, height - CLEARANCE, n0, n1),
              wall.box(s0, s0 + frame, gy0, gy1, n0, n1), wall.box(s1 - frame, s1, gy0, gy1, n0, n1)]
    solids = [wall.rect(a, b, 0.0, height) for a, b in ((0.0, s0), (s1, span)) if b - a > 0.01]
    if base > 0:
        solids.append(wall.rect(s0, s1, 0.0, base))
    leaves = min(config.door_leaves.sample(rng), count) if door else 0
    first_door = int(rng.integers(count - leaves + 1)) if door else -1
    element_panes, keepouts = [], []
    for index in range(count):
        ps0 = s0 + frame + index * (pane_width + mullion)
        ps1 = ps0 + pane_width
        if index < count - 1 and mullion > 0:
            frames.append(wall.box(ps1, ps1 + mullion, gy0, gy1, n0, n1))
        leaf = index - first_door if door and first_door <= index < first_door + leaves else -1
        kind = "door" if leaf >= 0 else "partition"
        panes, holders = glazing.glaze(kind, wall, ps0, ps1, gy0, gy1, None if frameless else frame_depth,
                                       frameless=frameless)
        element_panes += panes
        frames += holders
        if kind == "door":  # pull handles at the closing edge (where the two leaves meet)
            handle_s = ps0 + 0.08 if leaves == 2 and leaf == 1 else ps1 - 0.08
            for side in (1, -1):
                frames.extend(handle_boxes(wall, handle_s, side, glazing.thickness))
            keepouts.append(wall.box(ps0, ps1, 0.0, gy1, -min(pane_width, 1.2), min(pane_width, 1.2)))
    keepouts.append(wall.box(0.0, span, 0.0, height, -0.15, 0.15))
    return GlassElement("partition", wall, element_panes, frames, (s0 + frame, s1 - frame, gy0, gy1), None,
                        sides, False, solids=solids, keepouts=keepouts, floor_y=float(wall.origin[1]))


def partition(rng, config: PanesConfig, width: float, depth: float, height: float, slots: WallSlots,
              glazing: Glazing, max_panes: int, across_x: bool | None = None,
              positions: tuple[float, float] | None = None) -> GlassElement | None:
    """A floor-to-ceiling glass wall across the room (plane z = const or x = const) whose ends
    land on solid stretches of the side walls; `positions` bounds where, as fractions of the room
    extent across it (None: `panes.partition_position`); across_x None: either orientation."""
    if across_x is None:
        across_x = bernoulli(rng, 0.5)  # True: plane z = c spanning x; False: plane x = c spanning z
    span, room_extent = (width, depth) if across_x else (depth, width)
    if room_extent < 3.0:
        return None
    walls = {wall.name: wall for wall in slots.walls}
    lo, hi = positions or (config.partition_position.lo, config.partition_position.hi)
    position = None
    for _ in range(6):  # its ends must not land on a window or door of the side walls
        candidate = rng.uniform(lo, hi) * room_extent  # draws even where lo == hi, unlike Range.sample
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
    return glazed_wall(rng, config, wall, height, glazing, max_panes)


def build_elements(rng: np.random.Generator, glazing: Glazing, width: float, depth: float,
                   height: float, walls: list[Wall], kinds=None, slots: WallSlots | None = None,
                   elements: list[GlassElement] | None = None) -> list[GlassElement]:
    """Glass elements until the sampled pane count is used up (bounded tries, at least one pane).

    kinds: a Choice of element kinds overriding `panes.elements` (e.g. windows only); slots and
    elements: what earlier steps already placed (the result then extends `elements`).
    """
    config = glazing.config
    budget = config.count.sample(rng)
    slots = slots or WallSlots(walls)
    elements = [] if elements is None else list(elements)
    for _ in range(16):
        if budget <= 0:
            break
        kind = (kinds or config.elements).sample(rng)
        glazing.new_element()
        if kind == "partition":
            if any(e.kind == "partition" for e in elements):
                continue
            element = partition(rng, config, width, depth, height, slots, glazing, budget)
        else:
            build = window_band if kind == "window_band" else glass_door
            element = None
            for index in rng.permutation(len(walls)):
                element = build(rng, config, walls[int(index)], slots, glazing, budget, height)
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
        pane = glazing.pane("window", wall, s0 + 0.05, s0 + span - 0.05, 0.9, 2.1)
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
