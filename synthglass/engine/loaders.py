"""The datasets and loaders of a run, built from the config's `data` section.

Splits: the rule is `synthglass.formats.splits` (native runs by the split key of the sample
index, the same test set as their GS3D export; GS3D roots by their train/ and test/ folders with
validation carved from whole training sequences; the subsets of `real_fraction`, `max_samples`
and `max_val_samples`). Training reads only train splits, validation only val
splits; nothing here reads a test split except `evaluation_dataset(split="test")`, which the
eval command calls.

Order: the training mixture (`MixtureDataset`) fixes each epoch's schedule from (seed, epoch),
and sample i of epoch e is augmented with the generator [seed, e, i]; process r of R takes the
schedule positions r, r + R, ... (truncated so every process has the same number of batches),
and a resumed epoch skips its first batches. With `data.mix_per_batch` the schedule is made of
blocks of batch_size positions, each with exact per-source counts, and process r takes whole
blocks r, r + R, ... as its batches (so every batch of every process holds the exact mix).
So the data a step sees depends only on the config, the epoch and the step: not on worker
counts, and not on whether the run was resumed.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import torch
from torch.utils.data import DataLoader, Dataset, Sampler

from synthglass.data.datasets import GS3DDataset, NativeDataset
from synthglass.data.mixture import MixtureDataset, block_counts
from synthglass.data.transforms import Compose, Normalize, PhotometricJitter, RandomFlip, Resize
from synthglass.engine.train_config import DataSection, SourceSection
from synthglass.errors import DataError, UserError
from synthglass.formats import gs3d, jsonio, native
from synthglass.formats.splits import gs3d_split, native_split, split_members


def check_source_exists(source: SourceSection, origin: str) -> None:
    """UserError when a source's folder is missing, saying which command makes it."""
    root = Path(source.root)
    hint = f"; create it with: {source.make}" if source.make else ""
    if not root.is_dir():
        raise UserError(f"{origin}: data source {source.label!r}: folder {root} does not exist{hint}")
    if source.kind == "gs3d" and not (root / "train").is_dir():
        raise UserError(f"{origin}: data source {source.label!r}: {root} has no train/ folder (not a "
                        f"GS3D root){hint}")
    if source.kind == "native" and not native.list_samples(root):
        raise UserError(f"{origin}: data source {source.label!r}: {root} holds no finished samples{hint}")


@dataclass
class SourceSplit:
    """The members (native indices or GS3D names) of one source's train, val and test splits."""

    source: SourceSection
    train: list
    val: list
    test: list

    def record(self) -> dict:
        return {"source": self.source.label, "kind": self.source.kind, "root": self.source.root,
                "train": self.train, "val": self.val, "test": self.test}


def source_split(source: SourceSection, data: DataSection) -> SourceSplit:
    """The split of one source after `real_fraction`, `max_samples` and `max_val_samples`
    (the rule: `formats.splits.split_members`)."""
    members = split_members(source.kind, source.root, data.native_test_fraction, data.val_fraction,
                            data.real_fraction, data.real_fraction_unit, data.max_samples,
                            data.max_val_samples)
    return SourceSplit(source, members["train"], members["val"], members["test"])


def _dataset(source: SourceSection, members: list, transform, seed: int, data: DataSection,
             sample_cache: Path | None = None) -> Dataset:
    if source.kind == "native":
        dataset = NativeDataset(source.root, indices=members, transform=transform, seed=seed,
                                skip_bad=data.skip_bad, source=source.label, validate=source.validate)
    else:
        cache = None if data.cache_dir is None else Path(data.cache_dir) / source.label
        dataset = GS3DDataset(source.root, names=members, transform=transform, seed=seed, skip_bad=data.skip_bad,
                              source=source.label, cache_dir=cache, validate=source.validate)
    if sample_cache is not None and data.sample_cache:
        dataset.use_sample_cache(Path(sample_cache) / source.label)
    return dataset


def training_transform(data: DataSection, source: SourceSection) -> Compose:
    """Resize, flips, photometric jitter (as configured), ImageNet normalisation."""
    steps = [Resize(data.width, data.height, source.recompute_depth)]
    if data.hflip > 0 or data.vflip > 0:
        steps.append(RandomFlip(horizontal=data.hflip, vertical=data.vflip))
    if data.photometric:
        steps.append(PhotometricJitter())
    return Compose(steps + [Normalize()])


def evaluation_transform(width: int, height: int, depth_from_planes: bool) -> Compose:
    """Resize and ImageNet normalisation."""
    return Compose([Resize(width, height, depth_from_planes), Normalize()])


def build_splits(data: DataSection, origin: str) -> list[SourceSplit]:
    if not data.sources:
        raise UserError(f"{origin}: data.sources is empty: name at least one dataset")
    if not any(source.weight > 0 for source in data.sources):
        raise UserError(f"{origin}: every data source has weight 0: nothing to train on")
    splits = []
    for source in data.sources:
        check_source_exists(source, origin)
        split = source_split(source, data)
        if source.weight > 0 and not split.train:
            raise UserError(f"{origin}: data source {source.label!r} ({source.root}) has no training samples "
                            "after the split and subset settings")
        splits.append(split)
    return splits


def save_split_records(path: Path, splits: list[SourceSplit]) -> None:
    """The exact members of every split, next to the run (what was trained and validated on)."""
    jsonio.write_json(path, {"format": "synthglass-run-splits/1", "sources": [s.record() for s in splits]})


def training_mixture(data: DataSection, splits: list[SourceSplit], seed: int, origin: str = "config",
                     sample_cache: Path | None = None) -> MixtureDataset:
    """The training mixture; `sample_cache`: the folder of the run's resized samples (used when
    `data.sample_cache` is on)."""
    sources = {s.source.label: _dataset(s.source, s.train, training_transform(data, s.source), seed, data,
                                        sample_cache)
               for s in splits if s.train}
    weights = {s.source.label: s.source.weight for s in splits if s.train}
    if data.mix_per_batch:
        # Tied remainders rotate with the block, so len(weights) blocks show every source it gets.
        seen = {name: 0 for name in weights}
        for block in range(len(weights)):
            for name, count in block_counts(data.batch_size, weights, block).items():
                seen[name] += count
        starved = sorted(name for name, count in seen.items() if count == 0 and weights[name] > 0)
        if starved:
            raise UserError(f"{origin}: data.mix_per_batch: source(s) {', '.join(map(repr, starved))} get 0 of "
                            f"data.batch_size = {data.batch_size} samples in every batch (weights {weights}): "
                            "raise the batch size or the weight")
    return MixtureDataset(sources, weights, length=data.samples_per_epoch, seed=seed,
                          batch_size=data.batch_size if data.mix_per_batch else None)


def validation_datasets(data: DataSection, splits: list[SourceSplit],
                        sample_cache: Path | None = None) -> dict[str, Dataset]:
    """Source label -> its validation dataset (sources without validation samples are left out)."""
    return {s.source.label: _dataset(s.source, s.val, evaluation_transform(data.width, data.height,
                                                                           s.source.recompute_depth), 0, data,
                                     sample_cache)
            for s in splits if s.val}


class EpochBatches(Sampler):
    """Batches of schedule positions for one process: r, r + R, ... truncated to whole batches
    (equal on every process), starting at batch `start` (resume inside an epoch).

    blocks=True: batch i of process r is block i x R + r of the schedule, positions
    [b x batch_size, (b + 1) x batch_size) (the exact per-batch mix of `MixtureDataset`)."""

    def __init__(self, length: int, batch_size: int, rank: int, world_size: int, start: int = 0,
                 blocks: bool = False):
        per_process = length // world_size
        self.batches = per_process // batch_size
        if blocks:
            starts = [(i * world_size + rank) * batch_size for i in range(start, self.batches)]
            self.items = [list(range(first, first + batch_size)) for first in starts]
            return
        positions = list(range(rank, self.batches * batch_size * world_size, world_size))
        self.items = [positions[i * batch_size:(i + 1) * batch_size] for i in range(start, self.batches)]

    def __iter__(self):
        return iter(self.items)

    def __len__(self) -> int:
        return len(self.items)


def epoch_batches(mixture: MixtureDataset, data: DataSection, rank: int, world_size: int,
                  start: int = 0) -> EpochBatches:
    """Process `rank`'s training batches of the mixture's current epoch: strided positions, or
    whole blocks with `data.mix_per_batch` (the mixture then holds the exact mix per block)."""
    return EpochBatches(len(mixture), data.batch_size, rank, world_size, start=start, blocks=data.mix_per_batch)


class ShardBatches(Sampler):
    """Sequential batches of process r's share (positions r, r + R, ...), no truncation."""

    def __init__(self, length: int, batch_size: int, rank: int, world_size: int):
        positions = list(range(rank, length, world_size))
        self.items = [positions[i:i + batch_size] for i in range(0, len(positions), batch_size)]

    def __iter__(self):
        return iter(self.items)

    def __len__(self) -> int:
        return len(self.items)


def collate(samples: list[dict]) -> dict:
    """Stack tensors; keep strings and ints as lists (source, name, skipped)."""
    batch = {}
    for key in samples[0]:
        values = [sample[key] for sample in samples]
        batch[key] = torch.stack(values) if isinstance(values[0], torch.Tensor) else values
    return batch


def batches_of(loader: DataLoader):
    """Iterate a loader; a UserError (DataError) raised in a worker process comes back from torch
    wrapped in a multi-line traceback text: re-raise it with its own one-line message."""
    try:
        yield from loader
    except UserError as error:
        lines = [line for line in str(error).splitlines() if line.strip()]
        if len(lines) <= 1:
            raise
        last = lines[-1]
        prefix = f"{type(error).__module__}.{type(error).__name__}: "
        raise type(error)(last[len(prefix):] if last.startswith(prefix) else last) from None


def loader(dataset: Dataset, batches: Sampler, workers: int, pin_memory: bool) -> DataLoader:
    return DataLoader(dataset, batch_sampler=batches, num_workers=workers, collate_fn=collate,
                      pin_memory=pin_memory, persistent_workers=False)


def evaluation_dataset(kind: str, root: Path, split: str, width: int, height: int,
                       native_test_fraction: float, val_fraction: float) -> tuple[Dataset, list[str]]:
    """A dataset of one split of a native run or GS3D root, and each item's group (scene family
    for renders, sequence for GS3D). split: train, val, test or all."""
    transform = evaluation_transform(width, height, depth_from_planes=kind == "native")
    if kind == "native":
        if split == "all":
            members = native.list_samples(root)
        else:
            members = native_split(root, native_test_fraction, val_fraction)[split]
        groups = [_native_family(root, index) for index in members]
        return NativeDataset(root, indices=members, transform=transform, source="native"), groups
    record = gs3d_split(root, val_fraction)
    members = record["train"] + record["val"] + record["test"] if split == "all" else record[split]
    return GS3DDataset(root, names=members, transform=transform, source="gs3d"), [gs3d.sequence_of(n) for n in members]


def _native_family(root: Path, index: int) -> str:
    try:
        meta = jsonio.read_json(native.sample_folder(root, index) / native.META_FILE)
    except DataError:
        return "?"
    return str(meta.get("scene", "?")) if isinstance(meta, dict) else "?"


def detect_kind(root: Path) -> str:
    """"gs3d" for a folder with train/ or test/ holding sequences, "native" for a render run."""
    if not root.is_dir():
        raise UserError(f"data folder {root} does not exist")
    if (root / "train").is_dir() or (root / "test").is_dir():
        return "gs3d"
    if native.list_samples(root):
        return "native"
    raise UserError(f"{root} is neither a GS3D root (train/, test/) nor a render run (000000/ ...)")
