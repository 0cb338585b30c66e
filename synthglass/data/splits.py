"""Deterministic, recorded splits, so that model selection never sees a test frame.

- Native runs: by the split key of the sample index (formats.splits.index_split): the same
  key puts a frame in test/ of a GS3D export with the same test fraction.
- GS3D roots: train/ and test/ are on disk; validation is carved from whole training
  sequences (no frame of a validation sequence is trained on): the sequences sorted by the
  split key of their name, the first round(val_fraction x count) of them (at least one when
  val_fraction > 0 and there are two or more).
A split record lists every member, so a training run saves exactly what it used
(engine/data.save_split_records).
"""

from __future__ import annotations

from pathlib import Path

from synthglass.formats import gs3d, native
from synthglass.formats.splits import index_split, unit_hash

SPLIT_FORMAT = "synthglass-split/1"
SPLIT_NAMES = ("train", "val", "test")


def native_split(run_dir: Path | str, test_fraction: float = 0.1, val_fraction: float = 0.1) -> dict:
    """Split record of a native run: {"train", "val", "test"}: lists of sample indices."""
    run_dir = Path(run_dir)
    members = {name: [] for name in SPLIT_NAMES}
    for index in native.list_samples(run_dir):
        members[index_split(index, test_fraction, val_fraction)].append(index)
    return {
        "format": SPLIT_FORMAT,
        "source": "native",
        "root": str(run_dir),
        "rule": {"by": "sha256 of the sample index", "test_fraction": test_fraction,
                 "val_fraction": val_fraction},
        **members,
    }


def validation_sequences(sequences: list[str], val_fraction: float) -> list[str]:
    """The training sequences held out for validation (sorted by name)."""
    if not 0.0 <= val_fraction < 1.0:
        raise ValueError(f"val_fraction must be in [0, 1), got {val_fraction}")
    ranked = sorted(set(sequences), key=lambda name: (unit_hash(f"synthglass-sequence/{name}"), name))
    count = round(val_fraction * len(ranked))
    if val_fraction > 0 and len(ranked) >= 2:
        count = min(max(count, 1), len(ranked) - 1)
    return sorted(ranked[:count])


def gs3d_split(root: Path | str, val_fraction: float = 0.1) -> dict:
    """Split record of a GS3D root: {"train", "val", "test"}: lists of frame names."""
    root = Path(root)
    train = [name for name, _ in gs3d.list_frames(root, "train")]
    test = [name for name, _ in gs3d.list_frames(root, "test")] if (root / "test").is_dir() else []
    held_out = set(validation_sequences([gs3d.sequence_of(name) for name in train], val_fraction))
    return {
        "format": SPLIT_FORMAT,
        "source": "gs3d",
        "root": str(root),
        "rule": {"by": "whole training sequences, sha256 of the name", "val_fraction": val_fraction,
                 "val_sequences": sorted(held_out)},
        "train": [name for name in train if gs3d.sequence_of(name) not in held_out],
        "val": [name for name in train if gs3d.sequence_of(name) in held_out],
        "test": test,
    }
