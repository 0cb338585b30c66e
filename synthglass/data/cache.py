"""A cache of parsed GS3D frames: the text tables of a 1280 x 1024 frame take most of its
loading time, so each frame's arrays are kept as an uncompressed .npz after the first read.

An entry records the size and modification time of the frame's seven files and is used only
while they match; it is written to a temporary file and renamed, so concurrent workers never
read a partial entry. The cache folder is the caller's (never inside the dataset root).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from synthglass import atomic
from synthglass.formats import gs3d

_VERSION = "1"


def _stamp(folder: Path) -> str:
    """Size and mtime (ns) of every file of the frame, as one string."""
    parts = [_VERSION]
    for role, path in sorted(gs3d.frame_files(folder).items()):
        status = path.stat()
        parts.append(f"{role}:{status.st_size}:{status.st_mtime_ns}")
    return "|".join(parts)


class FrameCache:
    """read(name, folder) -> GS3DFrame, parsed once and then read from `cache_dir`.
    check: passed to `gs3d.read_frame` when a frame is parsed."""

    def __init__(self, cache_dir: Path | str, check: bool = True) -> None:
        self.cache_dir = Path(cache_dir)
        self.check = check

    def _entry(self, name: str) -> Path:
        return self.cache_dir / (name.replace("/", "__") + ".npz")

    def read(self, name: str, folder: Path) -> gs3d.GS3DFrame:
        entry = self._entry(name)
        try:
            # An entry parsed without checks never stands in for a checked read.
            stamp = _stamp(folder) + ("" if self.check else "|unchecked")
        except OSError:
            return gs3d.read_frame(folder, name=name, check=self.check)  # a missing file: the reader names it
        if entry.is_file():
            try:
                with np.load(entry, allow_pickle=False) as stored:
                    if str(stored["stamp"]) == stamp:
                        return self._frame(name, folder, stored)
            except (OSError, ValueError, KeyError):
                pass  # a damaged entry is rebuilt below
        frame = gs3d.read_frame(folder, name=name, check=self.check)
        self._write(entry, stamp, frame)
        return frame

    @staticmethod
    def _frame(name: str, folder: Path, stored) -> gs3d.GS3DFrame:
        planes = {
            int(plane_id): (normal.copy(), float(offset))
            for plane_id, normal, offset in zip(stored["plane_ids"], stored["normals"], stored["offsets"])
        }
        mask = stored["mask"]
        return gs3d.GS3DFrame(
            folder=folder, name=name, image=stored["image"], mask=mask,
            plane_ids=gs3d.plane_ids_from_mask(mask), planes=planes, glass_depth=stored["glass_depth"],
            centerness=stored["centerness"], K=stored["K"],
        )

    def _write(self, entry: Path, stamp: str, frame: gs3d.GS3DFrame) -> None:
        self.cache_dir.mkdir(parents=True, exist_ok=True)
        ids = sorted(frame.planes)
        with atomic.replacing(entry) as temporary, open(temporary, "wb") as handle:
            np.savez(
                handle, stamp=np.array(stamp), image=frame.image, mask=frame.mask,
                glass_depth=frame.glass_depth, centerness=frame.centerness, K=frame.K,
                plane_ids=np.array(ids, dtype=np.int64),
                normals=np.array([frame.planes[i][0] for i in ids], dtype=np.float64).reshape(-1, 3),
                offsets=np.array([frame.planes[i][1] for i in ids], dtype=np.float64),
            )
