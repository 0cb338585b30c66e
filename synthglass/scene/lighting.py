"""Lights: day (sky and sun), overcast (a grey sky), night (ceiling panels, street lamps, a dark sky).

The exposure is metered from the camera once the scene is complete (`exposure.py`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from synthglass.family_schema import LightingConfig
from synthglass.scene import textures
from synthglass.scene.room import GlassElement
from synthglass.scene.sampling import UP, bernoulli
from synthglass.scene.types import AreaLight, Box, Light, Rect, SkyLight, SunLight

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


def sky_image(rng: np.random.Generator, radiance: float, kind: str,
              config: LightingConfig = LightingConfig()) -> np.ndarray:
    """(32, 64, 3) float32 equirectangular sky: row 0 is the zenith (+y), the middle row the horizon.

    kind "day": blue zenith (config.day_zenith_brightness) to white horizon with value-noise clouds
    (config.cloud_cover), a dim ground below the horizon; "clear": the same without clouds and with
    a fixed zenith colour (draws nothing);
    "overcast": a grey dome three times brighter at the zenith than at the horizon (the CIE
    overcast sky); "night": a dark blue-grey dome. Radiance at the horizon has luminance `radiance`.
    """
    h, w = SKY_SHAPE
    elevation = np.pi / 2 - (np.arange(h) + 0.5) / h * np.pi
    above = (elevation > 0)[:, None, None]
    if kind == "night":
        dome = (0.6 + 0.4 * above)
        image = np.broadcast_to(np.array([0.5, 0.6, 1.0]), (h, w, 3)) * dome
        return (image / luminance([0.5, 0.6, 1.0]) * radiance).astype(np.float32)
    if kind == "overcast":
        gradient = (1.0 + 2.0 * np.sin(np.clip(elevation, 0.0, None)))[:, None, None]
        image = np.broadcast_to(np.array([0.97, 0.99, 1.0]), (h, w, 3)) * np.where(above, gradient, 0.3)
        return (image * radiance).astype(np.float32)
    clear = kind == "clear"
    zenith = np.array([0.25, 0.45, 1.0]) * (0.75 if clear else config.day_zenith_brightness.sample(rng))
    horizon = np.array([1.0, 1.0, 1.0])
    t = np.sqrt(np.clip(elevation / (np.pi / 2), 0.0, 1.0))[:, None, None]
    image = horizon * (1 - t) + zenith * t
    if not clear:
        clouds = textures.fractal_noise(rng, w, cells=4, octaves=3)[:h, :, None]
        cover = config.cloud_cover.sample(rng)
        cloud = np.clip((clouds - (1.0 - cover)) * 3.0, 0.0, 1.0) * above
        image = image * (1 - cloud) + 0.9 * cloud
    image = np.where(above, image, 0.3 * horizon)
    return (image * radiance).astype(np.float32)


@dataclass(frozen=True)
class LampArea:
    """A ceiling rectangle (x in [x0, x1], z in [z0, z1], at height y) that gets a lamp grid."""

    x0: float
    x1: float
    z0: float
    z1: float
    y: float


def split_at_partitions(area: LampArea, elements: list[GlassElement]) -> list[LampArea]:
    """`area` cut into strips by every vertical partition plane (x = c or z = c) crossing it."""
    cuts_x, cuts_z = [], []
    for element in elements:
        if element.kind != "partition" or abs(element.wall.up[1]) < 0.99:
            continue
        origin, along = element.wall.origin, element.wall.along
        if abs(along[0]) > 0.99 and area.z0 < origin[2] < area.z1:
            cuts_z.append(float(origin[2]))
        elif abs(along[2]) > 0.99 and area.x0 < origin[0] < area.x1:
            cuts_x.append(float(origin[0]))
    xs = [area.x0] + sorted(cuts_x) + [area.x1]
    zs = [area.z0] + sorted(cuts_z) + [area.z1]
    return [LampArea(xa, xb, za, zb, area.y) for xa, xb in zip(xs[:-1], xs[1:]) for za, zb in zip(zs[:-1],
                                                                                                  zs[1:])
            if xb - xa > 0.3 and zb - za > 0.3]


def _box_bounds(boxes: list[Box]) -> tuple[np.ndarray, np.ndarray]:
    """(lo, hi) world-axis bounds (B, 3) of oriented boxes."""
    if not boxes:
        return np.zeros((0, 3)), np.zeros((0, 3))
    centers = np.array([box.center for box in boxes])
    extents = np.array([np.abs(box.rotation) @ box.half_extents for box in boxes])
    return centers - extents, centers + extents


def _clear_of(rect: Rect, bounds: tuple[np.ndarray, np.ndarray], margin: float = 0.05) -> bool:
    """Whether a horizontal lamp rect stays out of every box's bounds (grown by margin)."""
    lo = rect.center - [rect.half_u + margin, 0.02, rect.half_v + margin]
    hi = rect.center + [rect.half_u + margin, 0.02, rect.half_v + margin]
    box_lo, box_hi = bounds
    return not np.any(np.all(lo < box_hi, axis=1) & np.all(box_lo < hi, axis=1))


def ceiling_lights(config: LightingConfig, rng: np.random.Generator, areas: list[LampArea],
                   avoid: list[Box], fixed: bool = False) -> list[AreaLight]:
    """A grid of square panels just below each ceiling area, emitting downwards, none touching a
    box in `avoid` (frames of glass walls), at least one per area where one fits."""
    if fixed:
        spacing, size, radiance = 2.5, 0.5, 10.0 * light_color(4000.0)
    else:
        spacing, size = config.ceiling_light_spacing_m.sample(rng), config.ceiling_light_size_m.sample(rng)
        color = light_color(config.color_temperature_k.sample(rng))
        radiance = config.ceiling_light_radiance.sample(rng) * color
    lights = []
    bounds = _box_bounds(avoid)
    for area in areas:
        x0, x1, z0, z1 = area.x0, area.x1, area.z0, area.z1
        columns, rows = max(1, round((x1 - x0) / spacing)), max(1, round((z1 - z0) / spacing))
        cell_x, cell_z = (x1 - x0) / columns, (z1 - z0) / rows
        half = max(0.05, min(size, cell_x - 0.2, cell_z - 0.2)) / 2
        for i in range(columns):
            for j in range(rows):
                center = [x0 + (i + 0.5) * cell_x, area.y - 0.01, z0 + (j + 0.5) * cell_z]
                rect = Rect(center, [1, 0, 0], [0, 0, 1], half, half)  # normal (0, -1, 0): downwards
                if _clear_of(rect, bounds):
                    lights.append(AreaLight(rect, tuple(float(c) for c in radiance)))
    return lights


def street_lights(heads: list[np.ndarray], radiance: float) -> list[AreaLight]:
    """A downward panel of 0.5 x 0.3 m under each street-lamp head position."""
    color = radiance * light_color(3200.0)
    return [AreaLight(Rect(np.asarray(head) - [0.0, 0.01, 0.0], [1, 0, 0], [0, 0, 1], 0.25, 0.15),
                      tuple(float(c) for c in color)) for head in heads]


def _sun_heading(rng: np.random.Generator, config: LightingConfig, outer: list[GlassElement]) -> np.ndarray:
    """Horizontal unit direction the sunlight travels: in through a vertical outer element when
    asked to, else from a random azimuth."""
    vertical = [e for e in outer if abs(e.wall.inward[1]) < 0.5]
    if vertical and bernoulli(rng, config.sun_through_window_probability):
        inward = vertical[int(rng.integers(len(vertical)))].wall.inward
        turn = config.sun_turn_rad.sample(rng)
        heading = np.array([inward[0] * np.cos(turn) - inward[2] * np.sin(turn), 0.0,
                            inward[0] * np.sin(turn) + inward[2] * np.cos(turn)])
        return heading / np.linalg.norm(heading)
    azimuth = rng.uniform(-np.pi, np.pi)
    return np.array([np.sin(azimuth), 0.0, np.cos(azimuth)])


# Below this ratio of outer glass area to lit floor area a room is too dark without its lamps.
DAYLIT_GLASS_RATIO = 0.1
def _daylight_glass(area: LampArea, outer: list[GlassElement]) -> float:
    """Area of outer glass on the boundary of (or over) a lamp area's floor: panes whose centres lie
    within 0.5 m of its x, z bounds."""
    return sum(4 * p.rect.half_u * p.rect.half_v for e in outer for p in e.panes
               if area.x0 - 0.5 <= p.rect.center[0] <= area.x1 + 0.5
               and area.z0 - 0.5 <= p.rect.center[2] <= area.z1 + 0.5)


# The sun of `randomize.lighting: false`: 45 degrees up, travelling towards this world azimuth.
FIXED_SUN_AZIMUTH = 2.3


def sample_lights(config: LightingConfig, rng: np.random.Generator, lamp_areas: list[LampArea],
                  elements: list[GlassElement], avoid: list[Box] = (), fixed: bool = False,
                  plain_sky: bool = False, street_lamp_heads: list[np.ndarray] = ()
                  ) -> tuple[str, list[Light], dict]:
    """(lighting mode, lights, info).

    day: sky and sun (the sun comes in through an outer element when asked to); overcast: a bright
    grey sky; in both, lamps by chance, else only in the lamp areas whose own outer glass is under
    DAYLIT_GLASS_RATIO of their floor; night: a dark sky, lamps and street lamps on.
    fixed (`randomize.lighting: false`): always the same day (see config.RandomizeConfig).
    plain_sky (`randomize.exterior: false`): a constant sky radiance.
    """
    outer = [e for e in elements if e.exterior]
    info: dict = {}
    lights: list[Light] = []
    if fixed:
        mode, sky_radiance = "day", 1.0
        image = sky_image(rng, sky_radiance, "clear")
        elevation = np.radians(45.0)
        heading = np.array([np.sin(FIXED_SUN_AZIMUTH), 0.0, np.cos(FIXED_SUN_AZIMUTH)])
        irradiance = 6.0 * light_color(5500.0)
        lamps_on = True
    else:
        mode = config.mode.sample(rng)
        if mode == "day":
            sky_radiance = config.sky_radiance.sample(rng)
            image = sky_image(rng, sky_radiance, "day", config)
            elevation = np.radians(config.sun_elevation_deg.sample(rng))
            heading = _sun_heading(rng, config, outer)
            strength = config.sun_irradiance.sample(rng)
            irradiance = strength * light_color(config.sun_color_temperature_k.sample(rng))
        elif mode == "overcast":
            sky_radiance = config.overcast_sky_radiance.sample(rng)
            image = sky_image(rng, sky_radiance, "overcast")
        else:
            sky_radiance = config.night_sky_radiance.sample(rng)
            image = sky_image(rng, sky_radiance, "night")
        # Lamps burn at night and by chance in daylight; in daylight the areas that little glass
        # lets daylight into (a room's far side beyond a partition) have them on anyway.
        lamps_on = mode == "night" or bernoulli(rng, config.lights_on_by_day_probability)
        if not lamps_on:
            lit_areas = [area for area in lamp_areas if _daylight_glass(area, outer)
                         < DAYLIT_GLASS_RATIO * (area.x1 - area.x0) * (area.z1 - area.z0)]
    lights.append(SkyLight(radiance=(sky_radiance,) * 3, image=None if plain_sky else image))
    info["sky_radiance"] = float(sky_radiance)
    if mode == "day":
        direction = np.cos(elevation) * heading - np.sin(elevation) * UP
        lights.append(SunLight(direction, tuple(float(c) for c in irradiance)))
        info["sun_elevation_deg"] = float(np.degrees(elevation))
    lit_areas = lamp_areas if fixed or lamps_on else lit_areas
    if lit_areas:
        lights.extend(ceiling_lights(config, rng, lit_areas, list(avoid), fixed))
    if mode == "night" and street_lamp_heads:
        radiance = 40.0 if fixed else config.ceiling_light_radiance.sample(rng) * 3.0
        lights.extend(street_lights(list(street_lamp_heads), radiance))
    info["ceiling_lights"] = sum(isinstance(light, AreaLight) for light in lights)
    return mode, lights, info
