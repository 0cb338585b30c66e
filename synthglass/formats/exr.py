"""Float images as OpenEXR files: one float32 (FLOAT) channel per named (H, W) array.

Files are scanline images with ZIP compression (lossless) and no attributes beyond the required
header, so the same arrays always give the same bytes.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import OpenEXR

from synthglass.errors import DataError


def write_exr(path: Path | str, channels: dict[str, np.ndarray]) -> None:
    """Write named (H, W) arrays (cast to float32) as the channels of one EXR file.

    Raises ValueError for an empty dict or arrays of different or non-2D shapes.
    """
    if not channels:
        raise ValueError("write_exr needs at least one channel")
    arrays = {name: np.ascontiguousarray(array, dtype=np.float32) for name, array in channels.items()}
    shapes = {array.shape for array in arrays.values()}
    if len(shapes) != 1 or len(next(iter(shapes))) != 2:
        raise ValueError(f"write_exr needs (H, W) arrays of one shape, got {sorted(shapes)}")
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    # Sorted names: the header lists channels sorted anyway; this keeps the input order irrelevant.
    with OpenEXR.File(header, {name: arrays[name] for name in sorted(arrays)}) as exr_file:
        exr_file.write(str(path))


def read_exr(path: Path | str, required: tuple[str, ...] = ()) -> dict[str, np.ndarray]:
    """Channels of an EXR file as (H, W) float32 arrays, by name.

    Raises DataError naming the file when it is missing, unreadable or truncated, or when one of
    `required` channels is absent.
    """
    path = Path(path)
    if not path.is_file():
        raise DataError(f"{path}: file is missing")
    try:
        with OpenEXR.File(str(path), separate_channels=True) as exr_file:
            channels = {
                name: np.array(channel.pixels, dtype=np.float32)
                for name, channel in exr_file.channels().items()
            }
    except Exception as error:  # OpenEXR raises RuntimeError (and others) for bad files
        raise DataError(f"{path}: unreadable or truncated EXR ({error})") from None
    missing = [name for name in required if name not in channels]
    if missing:
        present = ", ".join(sorted(channels))
        raise DataError(f"{path}: missing EXR channel(s) {', '.join(missing)} (has {present})")
    for name, array in channels.items():
        if array.ndim != 2:
            raise DataError(f"{path}: channel {name} has shape {array.shape}, expected (H, W)")
    return channels
