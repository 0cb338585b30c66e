"""Torch Datasets over a native run or a GS3D root, both giving the schema's dict.

Randomness: sample i of epoch e is transformed with np.random.default_rng([seed, e, i]), so a
run is reproducible whatever the worker count; call `set_epoch(e)` before each epoch (before
the DataLoader's iterator is created, as for DistributedSampler).

Checks: every sample is checked as it is read (`native.read_sample`, `gs3d.read_frame`);
`validate=False` reads a dataset already validated (`synthglass validate`) without them.

Bad samples: a DataError names the file and the problem. With `skip_bad`, the dataset logs it,
remembers the sample as bad (per process) and returns the next readable sample in its place,
with `skipped` = 1 (0 otherwise): summing `batch["skipped"]` over an epoch counts every bad
sample once, across workers.
"""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np
from torch.utils.data import Dataset

from synthglass.data.cache import FrameCache
from synthglass.data.sample_cache import SampleCache, split_resize
from synthglass.data.schema import sample_from_gs3d, sample_from_native
from synthglass.errors import DataError
from synthglass.formats import gs3d, native
from synthglass.formats.splits import gs3d_split

log = logging.getLogger(__name__)


class _SampleDataset(Dataset):
    """Shared logic: per-sample rng, transform, skipping bad samples."""

    def __init__(self, transform=None, seed: int = 0, skip_bad: bool = False) -> None:
        self.transform = transform
        self.seed = int(seed)
        self.epoch = 0
        self.skip_bad = skip_bad
        self.bad: dict[int, str] = {}
        self.sample_cache: SampleCache | None = None

    def use_sample_cache(self, folder: Path | str) -> None:
        """Keep each sample read and resized in `folder` (data.sample_cache): the transform's
        leading Resize is done once, by the cache; its other steps still run on every read. No
        effect on a transform without a leading Resize."""
        resize, rest = split_resize(self.transform)
        if resize is not None:
            self.sample_cache = SampleCache(folder, resize, checked=getattr(self, "validate", True))
            self.transform = rest

    def sample_name(self, position: int) -> str:
        raise NotImplementedError

    def source_files(self, position: int) -> list[Path]:
        """The files item `position` is read from (what a cached copy must match)."""
        raise NotImplementedError

    def _read(self, position: int) -> dict:
        if self.sample_cache is None:
            return self.load(position)
        try:
            files = self.source_files(position)
        except OSError:
            return self.load(position)  # a missing sample: the reader names it
        sample = self.sample_cache.get(self.sample_name(position), files, lambda: self.load(position))
        return {**sample, "source": self.source, "name": self.sample_name(position), "skipped": 0}

    def set_epoch(self, epoch: int) -> None:
        self.epoch = int(epoch)

    def __len__(self) -> int:
        raise NotImplementedError

    def load(self, position: int) -> dict:
        """The untransformed schema dict of item `position` (image in [0, 1])."""
        raise NotImplementedError

    def __getitem__(self, position: int) -> dict:
        if not 0 <= position < len(self):
            raise IndexError(position)
        for attempt in range(len(self)):
            current = (position + attempt) % len(self)
            if current in self.bad:
                continue
            try:
                sample = self._read(current)
            except DataError as error:
                if not self.skip_bad:
                    raise
                self.bad[current] = str(error)
                log.warning("skipping bad sample: %s", error)
                continue
            # Counted only at the bad sample's own position, so an epoch counts each bad one once.
            sample["skipped"] = int(attempt > 0)
            if self.transform is not None:
                sample = self.transform(sample, np.random.default_rng([self.seed, self.epoch, position]))
            return sample
        first = next(iter(self.bad.values()))
        raise DataError(f"no readable sample: all {len(self)} are bad (first: {first})")


class NativeDataset(_SampleDataset):
    """Samples of a native run (synthglass/1), by index (default: every complete sample)."""

    def __init__(self, run_dir: Path | str, indices: list[int] | None = None, transform=None, seed: int = 0,
                 skip_bad: bool = False, source: str = "native", validate: bool = True) -> None:
        super().__init__(transform, seed, skip_bad)
        self.validate = validate
        self.run_dir = Path(run_dir)
        self.indices = list(native.list_samples(self.run_dir) if indices is None else indices)
        self.source = source

    def __len__(self) -> int:
        return len(self.indices)

    def sample_name(self, position: int) -> str:
        return f"native/{native.sample_folder(self.run_dir, self.indices[position]).name}"

    def source_files(self, position: int) -> list[Path]:
        folder = native.sample_folder(self.run_dir, self.indices[position])
        return sorted(path for path in folder.iterdir() if path.is_file())

    def load(self, position: int) -> dict:
        sample = native.read_sample(native.sample_folder(self.run_dir, self.indices[position]), check=self.validate)
        return sample_from_native(sample, self.source)


class GS3DDataset(_SampleDataset):
    """Frames of a GS3D root: `split` "train", "val" (whole training sequences held out, see
    formats.splits) or "test", or an explicit list of frame names "split/sequence/frame".
    `cache_dir`: keep parsed frames there (data.cache.FrameCache), which makes every epoch after
    the first several times faster for frames at the real data's size."""

    def __init__(self, root: Path | str, split: str = "train", names: list[str] | None = None,
                 val_fraction: float = 0.1, transform=None, seed: int = 0, skip_bad: bool = False,
                 source: str = "gs3d", cache_dir: Path | str | None = None, validate: bool = True) -> None:
        super().__init__(transform, seed, skip_bad)
        self.root = Path(root)
        self.validate = validate
        self.cache = FrameCache(cache_dir, check=validate) if cache_dir is not None else None
        if names is None:
            if split not in ("train", "val", "test"):
                raise ValueError(f"split must be train, val or test, got {split!r}")
            names = gs3d_split(self.root, val_fraction)[split]
        self.names = list(names)
        self.source = source
        for name in self.names:
            parts = name.split("/")
            if len(parts) != 3 or parts[0] not in gs3d.SPLITS or any(p in ("", ".", "..") for p in parts):
                raise DataError(f"{self.root}: frame name {name!r} is not 'train|test/<sequence>/<frame>'")

    def __len__(self) -> int:
        return len(self.names)

    def sample_name(self, position: int) -> str:
        return self.names[position]

    def source_files(self, position: int) -> list[Path]:
        return list(gs3d.frame_files(self.root / self.names[position]).values())

    def load(self, position: int) -> dict:
        name = self.names[position]
        if self.cache is not None:
            return sample_from_gs3d(self.cache.read(name, self.root / name), self.source)
        return sample_from_gs3d(gs3d.read_frame(self.root / name, name=name, check=self.validate), self.source)
