"""Per-sample random generators and small geometric helpers shared by the builders.

World frame: y up, metres. Every sampler takes one `np.random.Generator` explicitly.
"""

from __future__ import annotations

import numbers

import numpy as np

from synthglass.errors import UserError
from synthglass.scene.types import Box

UP = np.array([0.0, 1.0, 0.0])
# Gap left between solids that would otherwise touch with coplanar faces (flicker in path tracing).
CLEARANCE = 1e-3


def sample_rng(run_seed: int, index: int) -> np.random.Generator:
    """The generator of sample `index` of a run: `SeedSequence([run_seed, index])`.

    Any sample can be rebuilt alone and shards never overlap. Raises UserError for a run seed that
    is not a non-negative integer (it comes from the command line), ValueError for a bad index.
    """
    if isinstance(run_seed, bool) or not isinstance(run_seed, numbers.Integral) or run_seed < 0:
        raise UserError(f"seed = {run_seed!r}: expected a non-negative integer")
    if isinstance(index, bool) or not isinstance(index, numbers.Integral) or index < 0:
        raise ValueError(f"sample index must be a non-negative integer, got {index!r}")
    return np.random.default_rng(np.random.SeedSequence([int(run_seed), int(index)]))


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


def segment_hits_box(start, end, box: Box, margin: float = 0.0) -> bool:
    """Whether the segment start->end passes through `box` (grown by `margin`), slab test."""
    local_start = box.rotation.T @ (np.asarray(start, dtype=np.float64) - box.center)
    local_dir = box.rotation.T @ (np.asarray(end, dtype=np.float64) - np.asarray(start, dtype=np.float64))
    half = box.half_extents + margin
    t_min, t_max = 0.0, 1.0
    for axis in range(3):
        if abs(local_dir[axis]) < 1e-15:
            if abs(local_start[axis]) > half[axis]:
                return False
            continue
        t0 = (-half[axis] - local_start[axis]) / local_dir[axis]
        t1 = (half[axis] - local_start[axis]) / local_dir[axis]
        t_min = max(t_min, min(t0, t1))
        t_max = min(t_max, max(t0, t1))
        if t_min > t_max:
            return False
    return True


def point_in_box(point, box: Box, margin: float = 0.0) -> bool:
    local = box.rotation.T @ (np.asarray(point, dtype=np.float64) - box.center)
    return bool(np.all(np.abs(local) <= box.half_extents + margin))
