"""Samples decoded and resized once per run: the deterministic start of the training pipeline
(reading the files, `transforms.Resize` and the labels it derives) is done at a sample's first
read and kept as .npy files, memory-mapped on later reads, so a step only augments.

An entry is named by a hash of what it was made from: the size and modification time of every
file of the sample, the target size, the depth rule, whether the files were checked, and this
module's format version; an entry whose sources changed is never found, so it is rebuilt. Entries
are one plain byte array each (np.load with allow_pickle=False, memory-mapped), written to a
temporary file and renamed, so concurrent workers never read a partial one; an entry of the wrong
size or type is rebuilt.
Size per sample: 37 bytes per pixel at the training size (11.7 MB at 630 x 504, 0.35 MB at
112 x 84).
"""

from __future__ import annotations

import hashlib
import os
from collections.abc import Callable, Iterable
from pathlib import Path

import numpy as np
import torch

from synthglass import atomic
from synthglass.data.transforms import Compose, Resize

FORMAT_VERSION = "2"
# Stored keys and their dtypes on disk (plane ids fit int32: ids are instance numbers).
ARRAYS = {"image": np.float32, "glass_mask": np.float32, "plane_id": np.int32, "plane_map": np.float32,
          "glass_depth": np.float32, "centerness": np.float32, "K": np.float32, "valid": np.bool_,
          "depth_valid": np.bool_}
TORCH_DTYPES = {"plane_id": torch.int64}


def layout(height: int, width: int) -> list[tuple[str, np.dtype, tuple[int, ...], int]]:
    """(key, dtype, shape, byte offset) of each array in an entry's single byte buffer."""
    shapes = {"image": (3, height, width), "plane_map": (3, height, width), "K": (3, 3)}
    rows, offset = [], 0
    for key, dtype in ARRAYS.items():
        shape = shapes.get(key, (height, width))
        rows.append((key, np.dtype(dtype), shape, offset))
        offset += int(np.prod(shape)) * np.dtype(dtype).itemsize
    return rows


def entry_bytes(height: int, width: int) -> int:
    key, dtype, shape, offset = layout(height, width)[-1]
    return offset + int(np.prod(shape)) * dtype.itemsize


def source_stamp(files: Iterable[Path]) -> str:
    """Path, size and modification time (ns) of each file, as one string (OSError for a missing one)."""
    parts = []
    for path in sorted(os.path.abspath(p) for p in files):
        status = os.stat(path)
        parts.append(f"{path}:{status.st_size}:{status.st_mtime_ns}")
    return "|".join(parts)


class SampleCache:
    """`get(name, files, load)`: the sample `name` read by `load()` and resized by `resize`,
    from `folder` when an entry made from the same `files` exists, else made and stored there.
    An entry is one .npy byte buffer (one read per sample) laid out by `layout`."""

    def __init__(self, folder: Path | str, resize: Resize, checked: bool = True) -> None:
        self.folder = Path(folder)
        self.resize = resize
        self.checked = checked
        self.layout = layout(resize.height, resize.width)
        self.size = entry_bytes(resize.height, resize.width)

    def _entry(self, name: str, files: Iterable[Path]) -> Path:
        key = "\n".join([FORMAT_VERSION, name, source_stamp(files), f"{self.resize.width}x{self.resize.height}",
                         f"depth_from_planes={self.resize.depth_from_planes}", f"checked={self.checked}"])
        return self.folder / (hashlib.sha256(key.encode()).hexdigest()[:40] + ".npy")

    def get(self, name: str, files: Iterable[Path], load: Callable[[], dict]) -> dict:
        try:
            entry = self._entry(name, files)
        except OSError:
            return self._make(load)  # a missing file: the reader names it
        stored = self._read(entry)
        if stored is not None:
            return stored
        sample = self._make(load)
        self._write(entry, sample)
        return sample

    def _make(self, load: Callable[[], dict]) -> dict:
        return self.resize(load(), None)

    def _read(self, entry: Path) -> dict | None:
        try:
            buffer = np.load(entry, mmap_mode="r", allow_pickle=False)
        except (OSError, ValueError):
            return None  # absent or unreadable: made again
        if buffer.dtype != np.uint8 or buffer.shape != (self.size,):
            return None
        sample = {}
        for key, dtype, shape, offset in self.layout:
            count = int(np.prod(shape)) * dtype.itemsize
            # A private copy: transforms may write in place, and the file may be replaced.
            array = np.array(buffer[offset:offset + count]).view(dtype).reshape(shape)
            tensor = torch.from_numpy(array)
            sample[key] = tensor.to(TORCH_DTYPES[key]) if key in TORCH_DTYPES else tensor
        return sample

    def _write(self, entry: Path, sample: dict) -> None:
        buffer = np.empty(self.size, dtype=np.uint8)
        for key, dtype, shape, offset in self.layout:
            value = sample.get(key)
            if not isinstance(value, torch.Tensor) or tuple(value.shape) != shape:
                return  # not the schema's sample: used as made, not stored
            array = value.numpy().astype(dtype)
            if key == "plane_id" and not np.array_equal(array, value.numpy()):
                return
            buffer[offset:offset + array.nbytes] = array.reshape(-1).view(np.uint8)
        try:
            entry.parent.mkdir(parents=True, exist_ok=True)
            with atomic.replacing(entry, suffix=".tmp.npy") as temporary:  # np.save keeps a .npy name
                np.save(temporary, buffer, allow_pickle=False)
        except OSError:
            pass  # a full disk: the sample was made anyway (the temporary file is removed)


def split_resize(transform) -> tuple[Resize | None, object]:
    """(the leading Resize of a Compose, the Compose of its other steps), or (None, transform)."""
    steps = getattr(transform, "steps", None)
    if isinstance(transform, Compose) and steps and isinstance(steps[0], Resize):
        return steps[0], Compose(steps[1:])
    return None, transform
