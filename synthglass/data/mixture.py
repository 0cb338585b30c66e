"""A weighted mixture of datasets (synthetic:real ratios for co-training ablations).

Each epoch has a schedule of `length` items: source s gets round(length * w_s / sum w)
items (largest remainders settle the rounding, so the ratio is exact up to one item), the
labels are shuffled with np.random.default_rng([seed, epoch]), and a source's items are drawn
without replacement from a per-epoch permutation of that source (reshuffled when it runs out).
"""

from __future__ import annotations

import numpy as np
from torch.utils.data import Dataset


def _counts(length: int, weights: np.ndarray) -> np.ndarray:
    exact = length * weights / weights.sum()
    counts = np.floor(exact).astype(np.int64)
    remainder = length - counts.sum()
    # Largest remainders first; ties to the earlier source.
    order = np.argsort(-(exact - counts), kind="stable")
    counts[order[:remainder]] += 1
    return counts


class MixtureDataset(Dataset):
    """Items drawn from named `sources` in the ratio of `weights` (same keys, weights >= 0).

    length: items per epoch (default: the sources' total size). Each sample keeps the `source`
    its dataset gives it. Call `set_epoch` before each epoch: it reshuffles and passes the epoch
    on to the sources.
    """

    def __init__(self, sources: dict[str, Dataset], weights: dict[str, float], length: int | None = None,
                 seed: int = 0) -> None:
        if set(sources) != set(weights):
            raise ValueError(f"weights name {sorted(weights)}, sources are {sorted(sources)}")
        self.names = sorted(sources)
        self.sources = [sources[name] for name in self.names]
        self.weights = np.array([float(weights[name]) for name in self.names])
        if np.any(self.weights < 0) or self.weights.sum() <= 0 or not np.all(np.isfinite(self.weights)):
            raise ValueError(f"weights must be finite, >= 0 and not all 0, got {weights}")
        for name, source, weight in zip(self.names, self.sources, self.weights):
            if weight > 0 and len(source) == 0:
                raise ValueError(f"source {name!r} has weight {weight} but no samples")
        self.length = int(sum(len(s) for s in self.sources) if length is None else length)
        self.seed = int(seed)
        self.set_epoch(0)

    def set_epoch(self, epoch: int) -> None:
        self.epoch = int(epoch)
        for source in self.sources:
            if hasattr(source, "set_epoch"):
                source.set_epoch(epoch)
        counts = _counts(self.length, self.weights)
        labels = np.repeat(np.arange(len(self.sources)), counts)
        np.random.default_rng([self.seed, self.epoch]).shuffle(labels)
        items = np.zeros(self.length, dtype=np.int64)
        for s, source in enumerate(self.sources):
            where = np.flatnonzero(labels == s)
            if len(where) == 0:
                continue
            rng = np.random.default_rng([self.seed, self.epoch, s])
            cycles = -(-len(where) // len(source))
            items[where] = np.concatenate([rng.permutation(len(source)) for _ in range(cycles)])[: len(where)]
        self.source_of = labels
        self.item_of = items

    def __len__(self) -> int:
        return self.length

    def __getitem__(self, position: int) -> dict:
        return self.sources[self.source_of[position]][int(self.item_of[position])]

    def source_counts(self) -> dict[str, int]:
        """Items per source in this epoch's schedule."""
        counts = np.bincount(self.source_of, minlength=len(self.sources))
        return {name: int(count) for name, count in zip(self.names, counts)}
