"""A scene's child random streams and small geometric helpers shared by the builders.

World frame: y up, metres. Every sampler takes one `np.random.Generator` explicitly.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from synthglass.scene.types import Box

UP = np.array([0.0, 1.0, 0.0])
# Gap left between solids that would otherwise touch with coplanar faces (flicker in path tracing).
CLEARANCE = 1e-3


# One child stream per kind of randomisation, so that switching a knob off (which changes how
# many numbers that kind draws) leaves every other part of the scene as it was.
STREAM_NAMES = ("layout", "materials", "lighting", "exterior", "distractors", "camera")


@dataclass(frozen=True)
class Streams:
    """Independent generators of one scene: layout (geometry and glass), materials, lighting
    (lights and exposure), exterior scenery, distractors (furniture and street objects), camera."""

    layout: np.random.Generator
    materials: np.random.Generator
    lighting: np.random.Generator
    exterior: np.random.Generator
    distractors: np.random.Generator
    camera: np.random.Generator


def spawn_streams(rng: np.random.Generator) -> Streams:
    """Streams seeded from len(STREAM_NAMES) numbers drawn from `rng` (deterministic in its state)."""
    entropy = rng.integers(0, 2**63 - 1, size=len(STREAM_NAMES))
    return Streams(*(np.random.default_rng(np.random.SeedSequence(int(e))) for e in entropy))


@dataclass(frozen=True)
class Area:
    """A floor where the camera and furniture may stand: x in [x0, x1], z in [z0, z1] at height
    floor_y, under a ceiling (or, outdoors, a height limit) at ceiling_y. A `roadway` holds cars
    and nothing else of the furniture."""

    x0: float
    x1: float
    z0: float
    z1: float
    floor_y: float
    ceiling_y: float
    outdoor: bool = False
    roadway: bool = False

    def contains_xz(self, point, margin: float = 0.0) -> bool:
        return (self.x0 + margin <= point[0] <= self.x1 - margin
                and self.z0 + margin <= point[2] <= self.z1 - margin)

    @property
    def size(self) -> float:
        return (self.x1 - self.x0) * (self.z1 - self.z0)


def bernoulli(rng: np.random.Generator, probability: float) -> bool:
    """True with `probability`; always draws one number so that later draws do not shift."""
    return bool(rng.random() < probability)


def yaw_rotation(yaw: float) -> np.ndarray:
    """3x3 rotation about +y by `yaw` radians (columns: local x, y, z in world)."""
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def aabb_box(lo, hi) -> Box:
    """An axis-aligned Box spanning corners lo and hi (each (3,))."""
    lo = np.asarray(lo, dtype=np.float64)
    hi = np.asarray(hi, dtype=np.float64)
    return Box((lo + hi) / 2.0, np.eye(3), (hi - lo) / 2.0)


def point_in_box(point, box: Box, margin: float = 0.0) -> bool:
    local = box.rotation.T @ (np.asarray(point, dtype=np.float64) - box.center)
    return bool(np.all(np.abs(local) <= box.half_extents + margin))


@dataclass(frozen=True, eq=False)
class BoxArray:
    """Many oriented boxes as arrays, for vectorised point and segment tests: centres (B, 3),
    rotations (B, 3, 3) (columns = local axes), half extents (B, 3)."""

    centers: np.ndarray
    rotations: np.ndarray
    halves: np.ndarray

    @staticmethod
    def of(boxes: list[Box]) -> "BoxArray":
        return BoxArray(np.array([b.center for b in boxes]).reshape(-1, 3),
                        np.array([b.rotation for b in boxes]).reshape(-1, 3, 3),
                        np.array([b.half_extents for b in boxes]).reshape(-1, 3))

    def contain(self, point, margin: float = 0.0) -> np.ndarray:
        """(B,) whether each box, grown by margin, contains the point."""
        local = np.einsum("bji,bj->bi", self.rotations, np.asarray(point, dtype=np.float64) - self.centers)
        return np.all(np.abs(local) <= self.halves + margin, axis=1)

    def crossed_by(self, start, end) -> np.ndarray:
        """(B,) whether the segment start -> end passes through each box (slab test)."""
        start, end = np.asarray(start, dtype=np.float64), np.asarray(end, dtype=np.float64)
        origin = np.einsum("bji,bj->bi", self.rotations, start - self.centers)
        direction = np.einsum("bji,j->bi", self.rotations, end - start)
        with np.errstate(divide="ignore", invalid="ignore"):
            t0 = (-self.halves - origin) / direction
            t1 = (self.halves - origin) / direction
        parallel = np.abs(direction) < 1e-15
        outside = parallel & (np.abs(origin) > self.halves)
        t_near = np.where(parallel, -np.inf, np.minimum(t0, t1)).max(axis=1)
        t_far = np.where(parallel, np.inf, np.maximum(t0, t1)).min(axis=1)
        return ~outside.any(axis=1) & (np.maximum(t_near, 0.0) <= np.minimum(t_far, 1.0))
