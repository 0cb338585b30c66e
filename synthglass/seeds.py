"""The random streams of one sample, by name: everything random about sample `index` of a run
with seed `run_seed` comes from one of them.

Each stream is `np.random.SeedSequence([run_seed, index, *word])` with its own `word`, so the
streams are independent, any sample can be redone alone, and shards never overlap:
- scene: the scene builder's generator (layout, materials, lighting, camera; scene/sampling.py
  spawns its child streams from it);
- render: the path tracer's 32-bit sampler seed;
- sensor: the camera effects on the RGB (render/sensor.py).
The words are part of every rendered sample's bytes: never change or reuse one.
"""

from __future__ import annotations

import numbers

import numpy as np

from synthglass.errors import UserError

# The scene's stream came first and has no word of its own.
_WORDS = {"scene": (), "render": (1,), "sensor": (2,)}


def _seed_sequence(stream: str, run_seed: int, index: int) -> np.random.SeedSequence:
    """Raises UserError for a run seed that is not a non-negative integer (it comes from the
    command line), ValueError for a bad index."""
    if isinstance(run_seed, bool) or not isinstance(run_seed, numbers.Integral) or run_seed < 0:
        raise UserError(f"seed = {run_seed!r}: expected a non-negative integer")
    if isinstance(index, bool) or not isinstance(index, numbers.Integral) or index < 0:
        raise ValueError(f"sample index must be a non-negative integer, got {index!r}")
    return np.random.SeedSequence([int(run_seed), int(index), *_WORDS[stream]])


def scene_rng(run_seed: int, index: int) -> np.random.Generator:
    """The scene builder's generator of sample `index`: `SeedSequence([run_seed, index])`."""
    return np.random.default_rng(_seed_sequence("scene", run_seed, index))


def render_seed(run_seed: int, index: int) -> int:
    """The renderer's 32-bit sampler seed of sample `index`."""
    return int(_seed_sequence("render", run_seed, index).generate_state(1)[0])


def sensor_rng(run_seed: int, index: int) -> np.random.Generator:
    """The sensor effects' generator of sample `index`."""
    return np.random.default_rng(_seed_sequence("sensor", run_seed, index))
