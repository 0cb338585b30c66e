"""Deterministic split keys (no torch): a stable number in [0, 1) per sample index or name.

The same key decides a native run's test set, the test folder of its GS3D export and a
validation split, so that a frame chosen for testing in one is never trained on in another.
"""

from __future__ import annotations

import hashlib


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
