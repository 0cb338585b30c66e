"""A weighted mixture of datasets (synthetic:real ratios for co-training ablations).

Each epoch has a schedule of `length` items: source s gets round(length * w_s / sum w)
items (largest remainders settle the rounding, so the ratio is exact up to one item), the
labels are shuffled with np.random.default_rng([seed, epoch]), and a source's items are drawn
without replacement from a per-epoch permutation of that source (reshuffled when it runs out).

With `batch_size` B (exact per-batch mixing), the schedule is cut into consecutive blocks of B
positions and every block holds exactly the largest-remainder rounding of B * w_s / sum w
items of source s (round(ratio * B) for two sources), shuffled within the block; the last,
partial block is rounded the same way. Exact ties of the remainders (ratio 0.5 with an odd B)
rotate from block to block (block k favours source k mod S first), so no source always gets
the extra item. A loader must then take whole blocks as batches (`engine.loaders.EpochBatches`
with `blocks=True`). Over an epoch each source's share is its per-block count / B.
"""

from __future__ import annotations

import numpy as np
from torch.utils.data import Dataset


def _counts(length: int, weights: np.ndarray, first: int | None = None) -> np.ndarray:
    """Items per source, summing to `length`: floors, then one more for the largest remainders.
    Ties go to the earlier source, or with `first`, to the sources from `first` on (cyclically)."""
    exact = length * weights / weights.sum()
    counts = np.floor(exact).astype(np.int64)
    remainder = length - counts.sum()
    if first is None:
        # Largest remainders first; ties to the earlier source.
        order = np.argsort(-(exact - counts), kind="stable")
    else:
        fractions = np.round(exact - counts, 9)  # 1.5 and 1.4999999999999998 are one tie
        order = sorted(range(len(weights)), key=lambda s: (-fractions[s], (s - first) % len(weights)))
    counts[np.asarray(order[:remainder], dtype=np.int64)] += 1
    return counts


def block_counts(batch_size: int, weights: dict[str, float], block: int = 0) -> dict[str, int]:
    """Items of each source in block `block` of an exact per-batch schedule of `batch_size`."""
    names = sorted(weights)
    values = np.array([float(weights[name]) for name in names])
    counts = _counts(batch_size, values, first=block % len(names))
    return {name: int(count) for name, count in zip(names, counts)}


class MixtureDataset(Dataset):
    """Items drawn from named `sources` in the ratio of `weights` (same keys, weights >= 0).

    length: items per epoch (default: the sources' total size). Each sample keeps the `source`
    its dataset gives it. Call `set_epoch` before each epoch: it reshuffles and passes the epoch
    on to the sources. batch_size: None (the ratio holds per epoch) or B (it holds in every
    block of B consecutive positions, see the module docstring).
    """

    def __init__(self, sources: dict[str, Dataset], weights: dict[str, float], length: int | None = None,
                 seed: int = 0, batch_size: int | None = None) -> None:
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
        if batch_size is not None and batch_size < 1:
            raise ValueError(f"batch_size must be >= 1 or None, got {batch_size}")
        self.batch_size = batch_size
        self.set_epoch(0)

    def set_epoch(self, epoch: int) -> None:
        self.epoch = int(epoch)
        for source in self.sources:
            if hasattr(source, "set_epoch"):
                source.set_epoch(epoch)
        rng = np.random.default_rng([self.seed, self.epoch])
        if self.batch_size is None:
            labels = np.repeat(np.arange(len(self.sources)), _counts(self.length, self.weights))
            rng.shuffle(labels)
        else:
            blocks = []
            for block, start in enumerate(range(0, self.length, self.batch_size)):
                size = min(self.batch_size, self.length - start)
                counts = _counts(size, self.weights, first=block % len(self.sources))
                labels = np.repeat(np.arange(len(self.sources)), counts)
                rng.shuffle(labels)
                blocks.append(labels)
            labels = np.concatenate(blocks) if blocks else np.zeros(0, dtype=np.int64)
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
