"""Lights (day: sky and sun; night: ceiling panels and a dark sky) and the exposure estimate."""

from __future__ import annotations

import numpy as np

from synthglass.config import LightingConfig
from synthglass.scene import textures
from synthglass.scene.room import GlassElement
from synthglass.scene.sampling import UP, bernoulli
from synthglass.scene.types import AreaLight, Light, Rect, SkyLight, SunLight

_LUMINANCE = np.array([0.2126, 0.7152, 0.0722])
# Linear RGB of black bodies (kelvin -> colour), interpolated; tabulated from sRGB values.
_KELVIN = np.array([1500.0, 2000.0, 2700.0, 3000.0, 4000.0, 5000.0, 6500.0, 8000.0, 12000.0])
_BLACKBODY = np.array([[1.0, 0.153, 0.0], [1.0, 0.25, 0.006], [1.0, 0.397, 0.095], [1.0, 0.456, 0.147],
                       [1.0, 0.637, 0.366], [1.0, 0.776, 0.618], [1.0, 0.947, 0.982], [0.768, 0.815, 1.0],
                       [0.546, 0.637, 1.0]])
SKY_SHAPE = (32, 64)


def light_color(kelvin: float) -> np.ndarray:
    """RGB of unit luminance for a colour temperature, half white-balanced (as a camera would)."""
    rgb = np.array([np.interp(kelvin, _KELVIN, _BLACKBODY[:, c]) for c in range(3)])
    rgb = 0.5 * rgb + 0.5
    return rgb / (rgb @ _LUMINANCE)


def luminance(rgb) -> float:
    return float(np.asarray(rgb, dtype=np.float64) @ _LUMINANCE)


def sky_image(rng: np.random.Generator, radiance: float, night: bool) -> np.ndarray:
    """(32, 64, 3) float32 equirectangular sky: row 0 is the zenith (+y), the middle row the horizon.

    Day: blue zenith to white horizon with value-noise clouds, a dim ground below the horizon.
    Night: a dark blue-grey dome. Radiance at the horizon has luminance `radiance`.
    """
    h, w = SKY_SHAPE
    elevation = np.pi / 2 - (np.arange(h) + 0.5) / h * np.pi
    if night:
        dome = (0.6 + 0.4 * (elevation > 0))[:, None, None]
        image = np.broadcast_to(np.array([0.5, 0.6, 1.0]), (h, w, 3)) * dome
        return (image / luminance([0.5, 0.6, 1.0]) * radiance).astype(np.float32)
    zenith, horizon = np.array([0.25, 0.45, 1.0]) * rng.uniform(0.5, 1.0), np.array([1.0, 1.0, 1.0])
    t = np.sqrt(np.clip(elevation / (np.pi / 2), 0.0, 1.0))[:, None, None]
    image = horizon * (1 - t) + zenith * t
    clouds = textures.fractal_noise(rng, w, cells=4, octaves=3)[:h, :, None]
    cover = rng.uniform(0.0, 1.0)
    cloud = np.clip((clouds - (1.0 - cover)) * 3.0, 0.0, 1.0) * (elevation > 0)[:, None, None]
    image = image * (1 - cloud) + 0.9 * cloud
    image = np.where((elevation > 0)[:, None, None], image, 0.3 * horizon)
    return (image * radiance).astype(np.float32)


def _regions(width: float, depth: float,
             elements: list[GlassElement]) -> list[tuple[float, float, float, float]]:
    """(x0, x1, z0, z1) floor areas: the room, or its two sides when a partition divides it."""
    for element in elements:
        if element.kind == "partition":
            origin, along = element.wall.origin, element.wall.along
            if abs(along[0]) > 0.5:  # plane z = origin z
                return [(0.0, width, 0.0, origin[2]), (0.0, width, origin[2], depth)]
            return [(0.0, origin[0], 0.0, depth), (origin[0], width, 0.0, depth)]
    return [(0.0, width, 0.0, depth)]


def ceiling_lights(config: LightingConfig, rng: np.random.Generator, width: float, depth: float,
                   height: float, elements: list[GlassElement]) -> list[AreaLight]:
    """A grid of square panels just below the ceiling, emitting downwards, on each side of a
    partition (never over it), at least one per side."""
    spacing, size = config.ceiling_light_spacing_m.sample(rng), config.ceiling_light_size_m.sample(rng)
    radiance = config.ceiling_light_radiance.sample(rng) * light_color(config.color_temperature_k.sample(rng))
    lights = []
    for x0, x1, z0, z1 in _regions(width, depth, elements):
        columns, rows = max(1, round((x1 - x0) / spacing)), max(1, round((z1 - z0) / spacing))
        cell_x, cell_z = (x1 - x0) / columns, (z1 - z0) / rows
        half = max(0.05, min(size, cell_x - 0.2, cell_z - 0.2)) / 2
        for i in range(columns):
            for j in range(rows):
                center = [x0 + (i + 0.5) * cell_x, height - 0.01, z0 + (j + 0.5) * cell_z]
                rect = Rect(center, [1, 0, 0], [0, 0, 1], half, half)  # normal (0, -1, 0): downwards
                lights.append(AreaLight(rect, tuple(float(c) for c in radiance)))
    return lights


def sample_lights(config: LightingConfig, rng: np.random.Generator, width: float, depth: float,
                  height: float, elements: list[GlassElement]) -> tuple[str, list[Light], dict]:
    """(lighting mode, lights, info). The sun comes in through an outer element when asked to."""
    mode = config.mode.sample(rng)
    outer = [e for e in elements if e.exterior]
    info: dict = {}
    lights: list[Light] = []
    if mode == "day":
        sky_radiance = config.sky_radiance.sample(rng)
        lights.append(SkyLight(radiance=(sky_radiance,) * 3, image=sky_image(rng, sky_radiance, night=False)))
        elevation = np.radians(config.sun_elevation_deg.sample(rng))
        if outer and bernoulli(rng, config.sun_through_window_probability):
            inward = outer[int(rng.integers(len(outer)))].wall.inward
            turn = rng.uniform(-0.9, 0.9)
            heading = np.array([inward[0] * np.cos(turn) - inward[2] * np.sin(turn), 0.0,
                                inward[0] * np.sin(turn) + inward[2] * np.cos(turn)])
        else:
            azimuth = rng.uniform(-np.pi, np.pi)
            heading = np.array([np.sin(azimuth), 0.0, np.cos(azimuth)])
        direction = np.cos(elevation) * heading - np.sin(elevation) * UP
        irradiance = config.sun_irradiance.sample(rng) * light_color(rng.uniform(4500.0, 6000.0))
        lights.append(SunLight(direction, tuple(float(c) for c in irradiance)))
        info.update(sun_elevation_deg=float(np.degrees(elevation)), sky_radiance=sky_radiance)
        lamps_on = not outer or bernoulli(rng, config.lights_on_by_day_probability)
    else:
        night_radiance = config.night_sky_radiance.sample(rng)
        image = sky_image(rng, night_radiance, night=True)
        lights.append(SkyLight(radiance=(night_radiance,) * 3, image=image))
        info.update(sky_radiance=night_radiance)
        lamps_on = True
    if lamps_on:
        lights.extend(ceiling_lights(config, rng, width, depth, height, elements))
    info["ceiling_lights"] = sum(isinstance(light, AreaLight) for light in lights)
    return mode, lights, info


# Fractions of each light path's flux that ends up lighting what the camera sees, fitted by path
# tracing default scenes (96 x 76 px, 48 spp, exposure 0, log-average of 4 x 4 pixel means): lamps
# lose light to dark floors and furniture, sky and sun through windows also to buildings outside
# and to the sun patch landing on the floor. On 24 other scenes the rendered log-average then
# came out +0.25 stops from the key on average (standard deviation 0.85, worst -2.2 and +1.6).
_LAMP_EFFICIENCY = 0.6
_SKY_EFFICIENCY = 0.3
_SUN_EFFICIENCY = 0.1


def estimate_exposure_ev(config: LightingConfig, rng: np.random.Generator, lights: list[Light],
                         elements: list[GlassElement], width: float, depth: float, height: float,
                         outside_fraction: float) -> float:
    """Stops that bring the log-average image radiance to `config.exposure_key`, plus jitter.

    A radiosity guess: the light flux entering the room (lamps pi L A, sky and sun through outer
    glass, each times a measured efficiency) spread over the room's surfaces (albedo about 1/2)
    gives an interior radiance Phi / (pi A); outer glass shows the sky and sunlit scenery.
    `outside_fraction` of the image shows outside.
    """
    area = 2 * (width * depth + width * height + depth * height)
    outer_panes = [p for e in elements if e.exterior for p in e.panes]
    glass_area = sum(4 * p.rect.half_u * p.rect.half_v for p in outer_panes)
    flux, sky, scenery = 0.0, 1e-3, 0.0
    for light in lights:
        if isinstance(light, AreaLight):
            lamp_area = 4 * light.rect.half_u * light.rect.half_v
            flux += _LAMP_EFFICIENCY * np.pi * luminance(light.radiance) * lamp_area
        elif isinstance(light, SkyLight):
            flux += _SKY_EFFICIENCY * 0.5 * np.pi * luminance(light.radiance) * glass_area
            sky = max(sky, luminance(light.radiance))
        elif isinstance(light, SunLight):
            sun = luminance(light.irradiance)
            for element in elements:
                if element.exterior:
                    cosine = max(0.0, float(light.direction @ element.wall.inward))
                    area_lit = sum(4 * p.rect.half_u * p.rect.half_v for p in element.panes)
                    flux += _SUN_EFFICIENCY * sun * cosine * area_lit
            scenery = 0.3 * sun * 0.5 / np.pi  # albedo 0.3, lit at about 60 degrees
    inside = max(flux / (np.pi * area), 1e-4)
    outside = 0.5 * (sky + scenery) if scenery > 0 else sky
    outside = max(outside, 0.08 * inside)  # at night, glass mostly reflects the room
    fraction = float(np.clip(outside_fraction, 0.0, 1.0))
    log_average = np.exp(fraction * np.log(outside) + (1 - fraction) * np.log(inside))
    ev = np.log2(config.exposure_key / log_average) + config.exposure_jitter_ev.sample(rng)
    return float(np.clip(ev, -12.0, 12.0))
