"""The weighted random draw of the scene builders (furniture areas, openings, camera sides and aims)."""

from __future__ import annotations

import numpy as np


def weighted_index(rng: np.random.Generator, weights) -> int:
    """An index drawn with probability proportional to `weights` (non-negative, not all zero).

    Draws exactly one number (`rng.random()`), as `rng.choice(len(weights), p=...)` does, and gives
    the same index (tests/test_draws.py): the generator's later draws do not depend on which of the
    two a caller uses.
    """
    cumulative = np.cumsum(np.asarray(weights, dtype=np.float64))
    index = int(np.searchsorted(cumulative, rng.random() * cumulative[-1], side="right"))
    # u * total may round up to the total itself.
    return min(index, len(cumulative) - 1)
