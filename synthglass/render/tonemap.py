"""Exposure and the sRGB transfer curve (IEC 61966-2-1), as plain numpy.

The render's linear radiance becomes an 8-bit image by: multiply by 2**exposure_ev, clip to
[0, 1], apply the sRGB curve, round to the nearest of 0..255. Non-finite values (a rare NaN or
infinite sample from the path tracer) count as 0.
"""

from __future__ import annotations

import numpy as np

# The curve's linear segment below this value (linear side) and its slope.
_LINEAR_KNEE = 0.0031308
_ENCODED_KNEE = 0.04045
_SLOPE = 12.92


def apply_exposure(linear: np.ndarray, exposure_ev: float = 0.0) -> np.ndarray:
    """Linear float32 image times 2**exposure_ev, with NaN and +-inf replaced by 0."""
    image = np.nan_to_num(np.asarray(linear, dtype=np.float32), nan=0.0, posinf=0.0, neginf=0.0)
    if exposure_ev != 0.0:
        image = image * np.float32(2.0 ** float(exposure_ev))
    return image


def linear_to_srgb(linear: np.ndarray) -> np.ndarray:
    """sRGB-encoded float values in [0, 1] of linear values (clipped to [0, 1] first)."""
    x = np.clip(np.asarray(linear, dtype=np.float64), 0.0, 1.0)
    return np.where(x <= _LINEAR_KNEE, _SLOPE * x, 1.055 * np.power(x, 1.0 / 2.4) - 0.055)


def srgb_to_linear(encoded: np.ndarray) -> np.ndarray:
    """Linear float64 values of sRGB-encoded values; uint8 input is read as value / 255."""
    encoded = np.asarray(encoded)
    x = encoded / 255.0 if encoded.dtype == np.uint8 else np.asarray(encoded, dtype=np.float64)
    x = np.clip(x, 0.0, 1.0)
    return np.where(x <= _ENCODED_KNEE, x / _SLOPE, np.power((x + 0.055) / 1.055, 2.4))


def tonemap_srgb8(linear: np.ndarray, exposure_ev: float = 0.0) -> np.ndarray:
    """(..., 3) linear radiance -> uint8 sRGB: exposure, clip, sRGB curve, round half up."""
    encoded = linear_to_srgb(apply_exposure(linear, exposure_ev))
    return np.floor(encoded * 255.0 + 0.5).astype(np.uint8)
