"""PNG images through Pillow: 8-bit RGB, 8-bit grayscale and 16-bit grayscale, written without
metadata (no timestamps, fixed compression level) so the same array gives the same bytes."""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np
from PIL import Image

from synthglass.errors import DataError

_COMPRESS_LEVEL = 6


def write_png(path: Path | str, array: np.ndarray) -> None:
    """Write (H, W, 3) uint8 as RGB, (H, W) uint8 as 8-bit gray, (H, W) uint16 as 16-bit gray."""
    array = np.ascontiguousarray(array)
    rgb = array.dtype == np.uint8 and array.ndim == 3 and array.shape[2] == 3
    gray = array.ndim == 2 and array.dtype in (np.uint8, np.uint16)
    if not (rgb or gray):
        raise ValueError(
            f"write_png takes (H, W, 3) uint8 or (H, W) uint8/uint16, got {array.dtype} {array.shape}"
        )
    image = Image.fromarray(array)
    # Pillow maps uint16 to 'I;16', which PNG stores as 16-bit grayscale (bit depth 16, type 0).
    if array.dtype == np.uint16 and image.mode != "I;16":
        raise ValueError(f"Pillow made mode {image.mode} from uint16, expected I;16")
    image.save(str(path), format="PNG", compress_level=_COMPRESS_LEVEL)


_SIGNATURE = b"\x89PNG\r\n\x1a\n"
# The IEND chunk (length 0, type, CRC) ends every complete PNG; Pillow does not notice its absence.
_IEND = b"\x00\x00\x00\x00IEND\xaeB`\x82"


def _open(path: Path) -> Image.Image:
    if not path.is_file():
        raise DataError(f"{path}: file is missing")
    try:
        data = path.read_bytes()
    except OSError as error:
        raise DataError(f"{path}: unreadable ({error.strerror})") from None
    if not data.startswith(_SIGNATURE):
        raise DataError(f"{path}: not a PNG file")
    if _IEND not in data[-64:]:
        raise DataError(f"{path}: unreadable or truncated PNG (no IEND chunk at the end)")
    try:
        image = Image.open(io.BytesIO(data), formats=["PNG"])
        image.load()
    except Exception as error:  # Pillow raises OSError, SyntaxError, ValueError for bad files
        raise DataError(f"{path}: unreadable or truncated PNG ({error})") from None
    return image


def read_rgb(path: Path | str) -> np.ndarray:
    """(H, W, 3) uint8 RGB; gray, palette and alpha images are converted as colour decoders do."""
    path = Path(path)
    image = _open(path)
    if image.mode in ("I;16", "I", "F") or image.mode.startswith("I;16"):
        raise DataError(f"{path}: expected an 8-bit colour image, found mode {image.mode}")
    if image.mode != "RGB":
        image = image.convert("RGB")
    return np.asarray(image, dtype=np.uint8).copy()


def read_gray8(path: Path | str) -> np.ndarray:
    """(H, W) uint8 of an 8-bit grayscale image (or of a colour image whose channels are equal)."""
    path = Path(path)
    image = _open(path)
    if image.mode == "L":
        return np.asarray(image, dtype=np.uint8).copy()
    if image.mode == "P":
        image = image.convert("RGB")
    if image.mode in ("RGB", "RGBA", "LA"):
        array = np.asarray(image, dtype=np.uint8)
        colour = array[..., :3] if image.mode != "LA" else array[..., :1]
        if np.all(colour == colour[..., :1]):
            return colour[..., 0].copy()
        raise DataError(f"{path}: expected a grayscale image, found colour mode {image.mode}")
    raise DataError(f"{path}: expected an 8-bit grayscale image, found mode {image.mode}")


def read_gray16(path: Path | str) -> np.ndarray:
    """(H, W) uint16 of a 16-bit (or 8-bit) grayscale image, values exactly as stored."""
    path = Path(path)
    image = _open(path)
    if image.mode == "L":
        return np.asarray(image, dtype=np.uint16).copy()
    if image.mode in ("I;16", "I;16B", "I;16L", "I"):
        array = np.asarray(image)
        if array.min(initial=0) < 0 or array.max(initial=0) > 65535:
            raise DataError(f"{path}: values outside 0..65535 in a 16-bit grayscale image")
        return array.astype(np.uint16)
    raise DataError(f"{path}: expected a 16-bit grayscale image, found mode {image.mode}")
