"""An exposure meter: the log-average radiance a camera will see, estimated by casting a few rays.

Every family needs an exposure that lands the rendered image near `lighting.exposure_key`, and the
families differ too much (rooms, a street at night, a sunlit atrium) for one radiosity formula. So
the meter looks through the camera: a grid of pixel-centre rays finds the first opaque surface
(glass is crossed with a transmittance and adds a reflection of the surroundings); each hit is lit
by the sun and its strongest lamps (with shadow rays), the sky (a few fixed rays over the
hemisphere find how open it is), the other lamps, and an ambient term for interreflections. Lamps
and sky seen directly count with their own radiance. Highlight protection then keeps a lit
ceiling or a sunlit sky from blowing out.

Calibration (INFLOW_WEIGHT, METER_CORRECTION): 8 scenes of each of the ten families of synthglass/families/,
path traced at 64 x 52 px, 32 spp, exposure 0, log-average of 4 x 4 pixel means, against the meter:
log2(rendered / metered) had mean +0.14 and standard deviation 0.59 over the 80 scenes (per family
means from -0.45, atrium, to +0.87, curtain wall; default family +0.07, sd 0.26). The previous
room-only radiosity estimate reached a standard deviation of 0.85 on default rooms.
"""

from __future__ import annotations

import numpy as np

from synthglass.scene.lighting import luminance
from synthglass.scene.raycast import RectSet
from synthglass.scene.types import AreaLight, Camera, Light, Pane, SkyLight, SunLight, Surface
from synthglass.scene.visibility import T_MIN, camera_rays, nearest_hits, pane_shapes

METER_WIDTH, METER_HEIGHT = 10, 8
# Rendered over metered log-average (module docstring): the fit left no correction to apply.
METER_CORRECTION = 1.0
_FLOOR = 1e-4
# At most this share of the metered pixels may come out brighter than HIGHLIGHT_LEVEL (1.0 = white).
HIGHLIGHT_SHARE = 0.15
HIGHLIGHT_LEVEL = 2.0
# Shadow rays go to this many of each point's strongest lamps (the rest count unshadowed).
_SHADOWED_LAMPS = 6
# Rects smaller than this (m^2) are ignored by secondary rays.
_OCCLUDER_AREA = 0.2
# Weight of the flux-balance estimate of the ambient light (fitted, module docstring).
INFLOW_WEIGHT = 0.3
# Cosine-weighted directions around +z (local frame of a hit's normal), fixed so the meter is
# deterministic: four at 45 degrees from the normal in the four quadrants, one along it.
_HEMISPHERE = np.array([[0.0, 0.0, 1.0]] + [[np.cos(a) * 0.7071, np.sin(a) * 0.7071, 0.7071]
                                             for a in (0.4, 0.4 + np.pi / 2, 0.4 + np.pi, 0.4 + 1.5 * np.pi)])


def _frames(normals: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit tangents per normal (N, 3), completing right-handed frames."""
    helper = np.where(np.abs(normals[:, 1:2]) < 0.9, [[0.0, 1.0, 0.0]], [[1.0, 0.0, 0.0]])
    tangent = np.cross(helper, normals)
    tangent /= np.linalg.norm(tangent, axis=1, keepdims=True)
    return tangent, np.cross(normals, tangent)


def sky_luminance(sky: SkyLight | None, directions: np.ndarray) -> np.ndarray:
    """(N,) luminance of the environment seen along world directions (N, 3)."""
    if sky is None:
        return np.zeros(len(directions))
    if sky.image is None:
        return np.full(len(directions), luminance(sky.radiance))
    image = np.asarray(sky.image, dtype=np.float64)
    rows = image.shape[0]
    elevation = np.arcsin(np.clip(directions[:, 1] / np.linalg.norm(directions, axis=1), -1.0, 1.0))
    row = np.clip(((np.pi / 2 - elevation) / np.pi * rows).astype(int), 0, rows - 1)
    per_row = image.mean(axis=1) @ np.array([0.2126, 0.7152, 0.0722])
    return per_row[row]


def _fibonacci_sphere(count: int) -> np.ndarray:
    """(count, 3) unit directions spread evenly over the sphere (deterministic)."""
    k = np.arange(count) + 0.5
    y = 1.0 - 2.0 * k / count
    ring = np.sqrt(1.0 - y**2)
    angle = np.pi * (3.0 - np.sqrt(5.0)) * k
    return np.stack([ring * np.cos(angle), y, ring * np.sin(angle)], axis=1)


_SURROUNDINGS = _fibonacci_sphere(48)


class _Lighting:
    """Direct light at surface points: sun and each point's strongest lamps (shadowed), the open
    sky, the other lamps (unshadowed)."""

    def __init__(self, surfaces: list[Surface], lights: list[Light]):
        self.lamps = [light for light in lights if isinstance(light, AreaLight)]
        self.sky = next((light for light in lights if isinstance(light, SkyLight)), None)
        self.suns = [light for light in lights if isinstance(light, SunLight)]
        self.opaque = RectSet.batched([s.shape for s in surfaces])
        # Secondary rays (shadows, sky, the surroundings probe) skip small rects: frames, books and
        # handles barely change how open a point is, and they are most of a busy scene's rects.
        self.occluders = self.opaque.subset(4.0 * self.opaque.half_u * self.opaque.half_v >= _OCCLUDER_AREA)
        self.lamp_rects = RectSet.batched([lamp.rect for lamp in self.lamps])
        self.lamp_area = 4.0 * self.lamp_rects.half_u * self.lamp_rects.half_v
        self.lamp_luminance = np.array([luminance(lamp.radiance) for lamp in self.lamps])
        # Metals reflect specularly; half their colour stands in for a diffuse albedo.
        self.albedo = np.array([luminance(s.material.base_color) * (0.5 if s.material.kind == "metal"
                                                                    else 1.0) for s in surfaces] + [0.0])

    def trace(self, origin: np.ndarray, directions: np.ndarray, rects: RectSet):
        """First hits from `origin`: (radiance of what is seen directly: sky, lamp front or 0;
        hit mask; t of the nearest opaque or lamp hit; hit points, normals facing the ray, albedo)."""
        t_opaque, index = nearest_hits(rects, origin, directions)
        t_lamp, lamp_index = nearest_hits(self.lamp_rects, origin, directions)
        hit = np.isfinite(t_opaque) & (t_opaque <= t_lamp)
        sees_lamp = np.isfinite(t_lamp) & (t_lamp < t_opaque)
        radiance = sky_luminance(self.sky, directions)
        if sees_lamp.any():
            front = np.einsum("ij,ij->i", self.lamp_rects.normals[lamp_index[sees_lamp]],
                              directions[sees_lamp]) < 0
            emitted = self.lamp_luminance[self.lamp_rects.primitive[lamp_index[sees_lamp]]]
            radiance[sees_lamp] = np.where(front, emitted, 0.0)
        points = origin + t_opaque[hit, None] * directions[hit]
        normals = rects.normals[index[hit]]
        normals = normals * -np.sign(np.einsum("ij,ij->i", normals, directions[hit]))[:, None]
        return radiance, hit, np.minimum(t_opaque,
                                         t_lamp), points, normals, self.albedo[rects.primitive[index[hit]]]

    def direct(self, points: np.ndarray, normals: np.ndarray, rho: np.ndarray) -> tuple[np.ndarray,
                                                                                        np.ndarray]:
        """(direct radiance (N,), fraction of the hemisphere open to the sky (N,)) at points."""
        start = points + 1e-4 * normals
        irradiance = np.zeros(len(points))
        for sun in self.suns:
            towards = -np.asarray(sun.direction, dtype=np.float64)
            towards /= np.linalg.norm(towards)
            cosine = np.clip(normals @ towards, 0.0, None)
            shadow_rays = np.broadcast_to(towards, start.shape)
            blocked = np.isfinite(nearest_hits(self.occluders, start, shadow_rays)[0])
            irradiance += luminance(sun.irradiance) * cosine * ~blocked
        tangent, bitangent = _frames(normals)
        open_fraction = np.zeros(len(points))
        for local in _HEMISPHERE:
            world = local[0] * tangent + local[1] * bitangent + local[2] * normals
            escaped = ~np.isfinite(nearest_hits(self.occluders, start, world)[0])
            open_fraction += escaped / len(_HEMISPHERE)
            irradiance += np.pi * sky_luminance(self.sky, world) * escaped / len(_HEMISPHERE)
        if self.lamps:  # every point against every lamp: (N, L)
            offset = self.lamp_rects.centers[None] - points[:, None]
            distance2 = np.maximum(np.einsum("nlj,nlj->nl", offset, offset), self.lamp_area)
            unit = offset / np.sqrt(distance2)[..., None]
            cos_surface = np.clip(np.einsum("nj,nlj->nl", normals, unit), 0.0, None)
            cos_lamp = np.clip(-np.einsum("nlj,lj->nl", unit, self.lamp_rects.normals), 0.0, None)
            contribution = cos_surface * cos_lamp / distance2 * (self.lamp_luminance * self.lamp_area)
            # Shadow rays to each point's strongest lamps (slabs between levels, walls between rooms).
            strongest = np.argsort(-contribution, axis=1)[:, :_SHADOWED_LAMPS]
            rows = np.repeat(np.arange(len(points)), strongest.shape[1])
            lamps = strongest.ravel()
            to_lamp = offset[rows, lamps]
            t, _ = nearest_hits(self.occluders, start[rows], to_lamp)
            shadowed = (t < 0.999).reshape(strongest.shape)
            contribution[np.arange(len(points))[:, None], strongest] *= ~shadowed
            irradiance += contribution.sum(axis=1)
        return rho / np.pi * irradiance, open_fraction


def _inflow(lighting: _Lighting, outer_panes: list[Pane], origin: np.ndarray, reach: float) -> float:
    """Luminous flux entering the camera's enclosure: through outer glass within `reach` (sky from
    the half of the sphere the pane faces outside, sun at its incidence) and from lamps within
    `reach` (pi L A each)."""
    flux = 0.0
    sky = luminance(lighting.sky.radiance) if lighting.sky is not None else 0.0
    for pane in outer_panes:
        if np.linalg.norm(pane.rect.center - origin) > reach:
            continue
        area = 4.0 * pane.rect.half_u * pane.rect.half_v
        normal = pane.rect.normal
        facing_sky = 0.5 + 0.5 * abs(normal[1])  # a skylight sees the whole sky, a window half of it
        flux += 0.9 * area * np.pi * sky * 0.5 * facing_sky
        for sun in lighting.suns:
            flux += 0.9 * area * luminance(sun.irradiance) * abs(float(normal @ sun.direction))
    for lamp in lighting.lamps:
        if np.linalg.norm(lamp.rect.center - origin) <= reach:
            flux += np.pi * luminance(lamp.radiance) * 4.0 * lamp.rect.half_u * lamp.rect.half_v
    return flux


def metered_radiance(camera: Camera, surfaces: list[Surface], panes: list[Pane], lights: list[Light],
                     outer_panes: list[Pane] = ()) -> np.ndarray:
    """(METER_HEIGHT * METER_WIDTH,) estimated linear luminance of a grid of pixels at exposure 0.

    A probe of rays in every direction from the camera finds the surroundings: how enclosed and
    how large they are. Their interreflected (ambient) radiance is the larger of two estimates:
    the probe points' mean direct radiance carried through the bounces, and the flux entering
    through `outer_panes` and from lamps spread over the enclosure's area. Glass reflects the mean
    radiance of the surroundings.
    """
    lighting = _Lighting(surfaces, lights)
    origin = camera.origin
    around, around_hit, t_around, points, normals, rho = lighting.trace(origin, _SURROUNDINGS,
                                                                        lighting.occluders)
    ambient = 0.0
    if around_hit.any():
        direct, open_fraction = lighting.direct(points, normals, rho)
        enclosed = float(around_hit.mean()) * (1.0 - float(open_fraction.mean()))
        mean_rho = float(rho.mean())
        bounces = enclosed / max(1.0 - mean_rho * enclosed, 0.2)
        # A sphere of the probe's mean squared distance stands in for the enclosure's surface.
        radius2 = float(np.mean(t_around[around_hit] ** 2))
        # Light sources and glass count up to a little beyond the farthest surface the probe sees.
        reach = 1.1 * float(t_around[around_hit].max()) + 1.0
        spread = INFLOW_WEIGHT * mean_rho * _inflow(lighting, list(outer_panes), origin, reach) \
            / (np.pi * 4.0 * np.pi * radius2)
        ambient = max(float(direct.mean()), spread) * bounces
        around[around_hit] = direct + rho * ambient
    surroundings = float(around.mean())

    directions = camera_rays(camera, METER_WIDTH, METER_HEIGHT)
    seen = lighting.opaque.in_cone(origin, directions)  # the rects the pixel rays can reach
    radiance, hit, t_nearest, points, normals, rho = lighting.trace(origin, directions, seen)
    if hit.any():
        direct, _ = lighting.direct(points, normals, rho)
        radiance[hit] = direct + rho * ambient
    glass = RectSet.batched(pane_shapes(panes)).in_cone(origin, directions)
    if len(glass):  # glass in front: transmitted light plus a reflection of the surroundings
        pane_t = glass.hit_matrix(origin, directions, T_MIN)
        crossed = np.zeros(len(directions))
        for k in np.unique(glass.primitive):
            crossed += pane_t[:, glass.primitive == k].min(axis=1) < t_nearest
        radiance = np.where(crossed > 0, 0.9 ** crossed * radiance + 0.08 * surroundings, radiance)
    return radiance


def metered_exposure_ev(camera: Camera, surfaces: list[Surface], panes: list[Pane], lights: list[Light],
                        key: float, jitter_ev: float = 0.0, outer_panes: list[Pane] = ()) -> float:
    """Stops that bring the metered log-average to `key`, but no more than keep all but the
    brightest HIGHLIGHT_SHARE of the image below HIGHLIGHT_LEVEL (a camera's highlight protection:
    a sunlit sky through a skylight, a lit ceiling around a night sky), plus `jitter_ev`, clipped
    to +-12."""
    radiance = METER_CORRECTION * metered_radiance(camera, surfaces, panes, lights, outer_panes)
    log_average = float(np.exp(np.mean(np.log(np.maximum(radiance, _FLOOR)))))
    highlight = float(np.quantile(radiance, 1.0 - HIGHLIGHT_SHARE))
    ev = min(np.log2(key / max(log_average, _FLOOR)), np.log2(HIGHLIGHT_LEVEL / max(highlight, _FLOOR)))
    return float(np.clip(ev + jitter_ev, -12.0, 12.0))
