"""Which frames are train, validation and test: the one home of the split rule (no torch).

- A native run's sample `i` by the split key of its index (`index_split`): below the test
  fraction it is test, below test + validation it is validation. The same key puts a frame in
  test/ of a GS3D export with the same test fraction (formats/export_gs3d), so that a frame
  chosen for testing in one is never trained on in the other.
- A GS3D root's train/ and test/ are on disk; validation is carved from whole training
  sequences (no frame of a validation sequence is trained on): the sequences sorted by the split
  key of their name, the first round(val_fraction x count) of them (at least one when
  val_fraction > 0 and there are two or more, never all).
- Subsets (`split_members`): `real_fraction` keeps ceil(fraction x count) of a GS3D root's training
  sequences (or frames), and `max_samples` / `max_val_samples` cap the training and validation
  members; each keeps the members with the smallest hash keys, so a smaller subset is part of a
  larger one. Validation is never cut by `real_fraction`, and test is never cut.

Every key is SHA-256 of a prefixed name, so the splits are the same on every machine.
engine/loaders builds a training run's splits here and saves their members next to the run.
"""

from __future__ import annotations

import hashlib
import math
from pathlib import Path

from synthglass.formats import gs3d, native

SPLIT_FORMAT = "synthglass-split/1"
SPLIT_NAMES = ("train", "val", "test")
REAL_FRACTION_UNITS = ("sequence", "frame")


def unit_hash(key: str) -> float:
    """A uniform-looking number in [0, 1) from SHA-256 of `key` (stable across machines)."""
    digest = hashlib.sha256(key.encode("utf-8")).digest()
    return int.from_bytes(digest[:8], "big") / 2.0**64


def index_key(index: int) -> float:
    """The split key of native sample `index`."""
    return unit_hash(f"synthglass-index/{int(index)}")


def index_split(index: int, test_fraction: float, val_fraction: float = 0.0) -> str:
    """"test" when the key is below test_fraction, "val" below test + val, else "train"."""
    if not (0.0 <= test_fraction <= 1.0 and 0.0 <= val_fraction <= 1.0 - test_fraction):
        raise ValueError(
            "fractions must satisfy 0 <= test, 0 <= val, test + val <= 1; "
            f"got {test_fraction}, {val_fraction}"
        )
    key = index_key(index)
    if key < test_fraction:
        return "test"
    if key < test_fraction + val_fraction:
        return "val"
    return "train"


def validation_sequences(sequences: list[str], val_fraction: float) -> list[str]:
    """The training sequences held out for validation (sorted by name)."""
    if not 0.0 <= val_fraction < 1.0:
        raise ValueError(f"val_fraction must be in [0, 1), got {val_fraction}")
    ranked = sorted(set(sequences), key=lambda name: (unit_hash(f"synthglass-sequence/{name}"), name))
    count = round(val_fraction * len(ranked))
    if val_fraction > 0 and len(ranked) >= 2:
        count = min(max(count, 1), len(ranked) - 1)
    return sorted(ranked[:count])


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


def nested_subset(members: list, keys: list[str], count: int) -> list:
    """The `count` members with the smallest hash keys, in their original order (nested: a
    smaller count is a subset of a larger one)."""
    ranked = sorted(range(len(members)), key=lambda i: (unit_hash(keys[i]), keys[i]))[:count]
    return [members[i] for i in sorted(ranked)]


def fraction_count(fraction: float, total: int) -> int:
    """ceil(fraction x total), at least 1; 1e-9 keeps 0.7 x 10 at 7, not 8."""
    return max(1, math.ceil(fraction * total - 1e-9))


def real_fraction_subset(names: list[str], fraction: float, unit: str = "sequence") -> list[str]:
    """The GS3D training frames kept by `real_fraction`: whole sequences (unit "sequence") or
    single frames (unit "frame")."""
    if unit not in REAL_FRACTION_UNITS:
        raise ValueError(f"real_fraction unit must be one of {REAL_FRACTION_UNITS}, got {unit!r}")
    if fraction >= 1.0:
        return names
    if unit == "frame":
        return nested_subset(names, [f"synthglass-real-fraction/{n}" for n in names],
                             fraction_count(fraction, len(names)))
    sequences = sorted({gs3d.sequence_of(name) for name in names})
    kept = set(nested_subset(sequences, [f"synthglass-real-fraction/{s}" for s in sequences],
                             fraction_count(fraction, len(sequences))))
    return [name for name in names if gs3d.sequence_of(name) in kept]


def capped(members: list, limit: int | None) -> list:
    """At most `limit` members (None: all), a nested subset by hash key."""
    if limit is None or len(members) <= limit:
        return members
    return nested_subset(members, [f"synthglass-subset/{m}" for m in members], limit)


def split_members(kind: str, root: Path | str, test_fraction: float, val_fraction: float,
                  real_fraction: float = 1.0, real_fraction_unit: str = "sequence",
                  max_samples: int | None = None, max_val_samples: int | None = None) -> dict[str, list]:
    """{"train", "val", "test"}: the members of a native run (`kind` "native": sample indices;
    `test_fraction` by the index key) or a GS3D root ("gs3d": frame names; test/ on disk,
    `real_fraction` of the training sequences or frames), after the caps."""
    if kind == "native":
        record = native_split(root, test_fraction, val_fraction)
        train = record["train"]
    elif kind == "gs3d":
        record = gs3d_split(root, val_fraction)
        train = real_fraction_subset(record["train"], real_fraction, real_fraction_unit)
    else:
        raise ValueError(f"split source kind must be 'native' or 'gs3d', got {kind!r}")
    return {"train": capped(train, max_samples), "val": capped(record["val"], max_val_samples),
            "test": record["test"]}
