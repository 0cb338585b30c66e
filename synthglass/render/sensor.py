"""Camera effects on the rendered RGB: vignetting, blur, shot and read noise, white balance, JPEG.

The effects follow the order of a camera. On the exposed linear image (1.0 = full scale, the
value tone mapping clips to white): vignetting and blur (the lens), shot and read noise (the
sensor), white-balance gains (the image processor); then the sRGB curve and 8 bits
(render.tonemap), then an optional JPEG encode/decode (Pillow). Labels never pass through here.

Every random quantity is drawn from the sample's own generator (`seeds.sensor_rng`, distinct from
the scene builder's and the renderer's streams). Each effect draws from its own child stream, so
switching one effect off leaves the others' draws unchanged. With every effect off (or
`enabled: false`) the result is `tonemap_srgb8(linear)`, byte for byte the clean render.
"""

from __future__ import annotations

import io
import math

import numpy as np

from synthglass.family_config import REAL_FOV_X_DEG, SensorConfig
from synthglass.render.tonemap import tonemap_srgb8

__all__ = [
    "EFFECTS", "SensorConfig", "add_noise", "apply_blur", "apply_sensor", "apply_vignetting",
    "apply_white_balance", "draw_sensor_parameters", "jpeg_round_trip", "sensor_active",
    "vignetting_gain",
]

# The effects in the order they act; also the order of the child streams (do not reorder).
EFFECTS = ("vignetting", "blur", "noise", "white_balance", "jpeg")


def sensor_active(config: SensorConfig) -> bool:
    """True when at least one effect is switched on (it may still be skipped by its probability)."""
    return config.enabled and any(getattr(config, name) for name in EFFECTS)


# ----------------------------------------------------------------------------- the effects


def vignetting_gain(height: int, width: int, strength: float, focal_px: float) -> np.ndarray:
    """(H, W) float32 relative illumination: 1 at the image centre, 1 - strength in the farthest
    corner, in between the cos^4 law of the field angle atan(r / focal_px) rescaled to that
    corner (a real lens keeps the cos^4 shape but not its depth)."""
    v, u = np.mgrid[0:height, 0:width].astype(np.float64)
    # The principal point is the image centre (cx = W/2 - 0.5, CONVENTIONS.md).
    radius = np.hypot(u - (width / 2 - 0.5), v - (height / 2 - 0.5))
    corner = math.hypot(width / 2 - 0.5, height / 2 - 0.5)
    falloff = 1.0 - np.cos(np.arctan(radius / focal_px)) ** 4
    corner_falloff = 1.0 - math.cos(math.atan(corner / focal_px)) ** 4
    if corner_falloff <= 0.0:
        return np.ones((height, width), dtype=np.float32)
    return (1.0 - strength * falloff / corner_falloff).astype(np.float32)


def apply_vignetting(linear: np.ndarray, strength: float, focal_px: float) -> np.ndarray:
    """(H, W, 3) float32 linear image times `vignetting_gain`."""
    gain = vignetting_gain(linear.shape[0], linear.shape[1], strength, focal_px)
    return linear * gain[..., None]


def apply_blur(linear: np.ndarray, sigma_px: float) -> np.ndarray:
    """(H, W, 3) float32 linear image convolved per channel with a Gaussian of `sigma_px` pixels
    (borders mirrored, so a flat image stays flat)."""
    from scipy import ndimage

    return ndimage.gaussian_filter(linear, sigma=(sigma_px, sigma_px, 0.0), mode="reflect", truncate=4.0)


def add_noise(linear: np.ndarray, shot: float, read: float, rng: np.random.Generator) -> np.ndarray:
    """(H, W, 3) float32 linear image plus Gaussian noise of standard deviation
    sqrt(shot^2 x + read^2) at value x (x clipped at 0): shot noise (the Poisson photon count,
    variance proportional to the signal; `shot` is its standard deviation at full scale) and
    read noise (`read`, independent of the signal), independently per pixel and channel."""
    sigma = np.sqrt(np.float32(shot) ** 2 * np.maximum(linear, 0.0) + np.float32(read) ** 2)
    return linear + sigma * rng.standard_normal(linear.shape, dtype=np.float32)


def apply_white_balance(linear: np.ndarray, gains) -> np.ndarray:
    """(H, W, 3) float32 linear image times per-channel gains (red, green, blue)."""
    return linear * np.asarray(gains, dtype=np.float32)


def jpeg_round_trip(rgb: np.ndarray, quality: int) -> np.ndarray:
    """(H, W, 3) uint8 image encoded as JPEG at `quality` (Pillow, 4:2:0 chroma) and decoded."""
    from PIL import Image

    buffer = io.BytesIO()
    image = Image.fromarray(np.ascontiguousarray(rgb, dtype=np.uint8))
    image.save(buffer, format="JPEG", quality=int(quality), subsampling="4:2:0")
    buffer.seek(0)
    with Image.open(buffer) as decoded:
        return np.asarray(decoded.convert("RGB"), dtype=np.uint8).copy()


# ----------------------------------------------------------------------------- one sample


def _happens(rng: np.random.Generator, probability: float) -> bool:
    # Always one draw, so that the parameters drawn after it do not depend on the probability.
    return bool(rng.random() < probability)


def draw_sensor_parameters(config: SensorConfig, rng: np.random.Generator) -> dict:
    """The effects applied to one sample and their drawn values (effects skipped are absent):
    {"vignetting_strength", "blur_sigma_px", "shot_noise", "read_noise",
    "white_balance_gains": [r, g, b], "jpeg_quality"}. Consumes `rng` as apply_sensor does."""
    return _draw(config, rng)[0]


def _draw(config: SensorConfig, rng: np.random.Generator) -> tuple[dict, np.random.Generator]:
    """(drawn parameters, the noise stream): one child stream of `rng` per effect in EFFECTS."""
    streams = dict(zip(EFFECTS, rng.spawn(len(EFFECTS))))
    drawn = {}
    if not config.enabled:
        return drawn, streams["noise"]
    if config.vignetting:
        drawn["vignetting_strength"] = config.vignetting_strength.sample(streams["vignetting"])
    if config.blur and _happens(streams["blur"], config.blur_probability):
        drawn["blur_sigma_px"] = config.blur_sigma_px.sample(streams["blur"])
    if config.noise:
        drawn["shot_noise"] = config.shot_noise.sample(streams["noise"])
        drawn["read_noise"] = config.read_noise.sample(streams["noise"])
    if config.white_balance:
        stream = streams["white_balance"]
        drawn["white_balance_gains"] = [
            config.gain_red.sample(stream), config.gain_green.sample(stream), config.gain_blue.sample(stream)
        ]
    if config.jpeg and _happens(streams["jpeg"], config.jpeg_probability):
        drawn["jpeg_quality"] = config.jpeg_quality.sample(streams["jpeg"])
    # The noise field is drawn from the noise stream after its strengths.
    return drawn, streams["noise"]


def apply_sensor(
    linear: np.ndarray, config: SensorConfig, rng: np.random.Generator, focal_px: float | None = None,
) -> tuple[np.ndarray, dict]:
    """The camera's 8-bit image of an exposed linear render, and what was applied.

    linear: (H, W, 3) float32 linear RGB (the render's `rgb_linear`: exposure applied, finite).
    rng: the sample's `seeds.sensor_rng` (consumed). focal_px: fx of the image in pixels for the
    vignetting shape (default: the real camera's field of view at this width).
    Returns rgb (H, W, 3) uint8 sRGB and a JSON-ready record of the drawn parameters
    (`draw_sensor_parameters` keys; {} when nothing was applied, and then rgb is exactly
    tonemap_srgb8(linear)).
    """
    linear = np.asarray(linear, dtype=np.float32)
    height, width = linear.shape[:2]
    drawn, noise_rng = _draw(config, rng)
    image = linear
    if "vignetting_strength" in drawn:
        if focal_px is None:
            focal_px = width / (2.0 * math.tan(math.radians(REAL_FOV_X_DEG) / 2.0))
        image = apply_vignetting(image, drawn["vignetting_strength"], focal_px)
    if "blur_sigma_px" in drawn:
        image = apply_blur(image, drawn["blur_sigma_px"])
    if "shot_noise" in drawn:
        image = add_noise(image, drawn["shot_noise"], drawn["read_noise"], noise_rng)
    if "white_balance_gains" in drawn:
        image = apply_white_balance(image, drawn["white_balance_gains"])
    rgb = tonemap_srgb8(image)
    if "jpeg_quality" in drawn:
        rgb = jpeg_round_trip(rgb, drawn["jpeg_quality"])
    return rgb, drawn
