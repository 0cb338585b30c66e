"""Atomic file writes: write a temporary sibling, then `os.replace` it over the target.

A reader sees the old file or the whole new one, never part of one. The temporary file sits in
the target's folder (a rename is atomic only within one file system), is hidden (a leading dot,
which folder listings of runs skip) and carries the process id, so processes that write the same
target at once (parallel shards, study cells) never write into one temporary file.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path


def temporary_sibling(path: Path, suffix: str = ".tmp") -> Path:
    """`.<name>.<pid><suffix>` beside `path` (suffix ".tmp.png" where a writer picks the format
    from the extension)."""
    path = Path(path)
    return path.with_name(f".{path.name}.{os.getpid()}{suffix}")


@contextmanager
def replacing(path: Path | str, suffix: str = ".tmp", fsync: bool = False) -> Iterator[Path]:
    """Yields a temporary sibling of `path` to write; when the block ends, renames it over `path`
    (fsync: first flushed to disk, for files a crash must not leave empty), and when the block
    raises, removes it and leaves `path` as it was."""
    temporary = temporary_sibling(Path(path), suffix)
    try:
        yield temporary
        if fsync:
            with open(temporary, "rb") as handle:
                os.fsync(handle.fileno())
        os.replace(temporary, path)
    finally:
        temporary.unlink(missing_ok=True)


def write_bytes(path: Path | str, content: bytes, fsync: bool = False) -> None:
    with replacing(path, fsync=fsync) as temporary:
        temporary.write_bytes(content)


def write_text(path: Path | str, text: str, fsync: bool = False) -> None:
    """`text` as UTF-8."""
    with replacing(path, fsync=fsync) as temporary:
        temporary.write_text(text, encoding="utf-8")
