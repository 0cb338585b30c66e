"""Few-ray visibility queries for the builders: is glass really in view, how many glass planes does
the camera see, does a ray cross two panes, what does the exposure meter see. World frame, numpy.

Rect sets and the intersection rule are `synthglass.raycast`'s (`RectSet.batched`, whose boxes are
built all at once, `RectSet.hit_matrix` and `intersect_rays`): the builders ask a few hundred rays
at a time against a whole scene, one matrix product per chunk of rays.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from synthglass import geometry
from synthglass.raycast import RectSet, intersect_rays
from synthglass.scene.types import AreaLight, Box, Camera, Pane, Rect, Surface

# Rays start on surfaces (shadow and bounce rays): hits nearer than this are the surface itself.
T_MIN = 1e-6


def nearest_hits(rects: RectSet, origins: np.ndarray, directions: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray]:
    """(t (R,), rect index (R,), -1 where nothing is hit) of the nearest hit (t > T_MIN) of each
    ray; origins (R, 3), or (3,) for rays from one point."""
    hits = intersect_rays(rects, origins, directions, T_MIN)
    return hits.t, hits.rect


def camera_rays(camera: Camera, width: int, height: int) -> np.ndarray:
    """(height * width, 3) world directions of the pixel-centre rays of a width x height image."""
    world_to_camera = camera.world_to_camera()
    rays = geometry.pixel_rays(camera.intrinsics(width, height), width, height)
    return rays.reshape(-1, 3) @ world_to_camera[:3, :3]


def pane_shapes(panes: list[Pane]) -> list[Rect | Box]:
    """A sheet is its rect, a slab its box (as the labels see them)."""
    return [pane.rect if pane.thickness == 0 else pane.box() for pane in panes]


# Panes whose world mid-planes agree to this share a plane (as labels.COPLANAR_TOLERANCE does).
PLANE_TOLERANCE = 1e-6


def plane_indices(panes: list[Pane]) -> np.ndarray:
    """(P,) int64 plane of each pane, 0, 1, ... in order of first appearance: panes whose world
    mid-planes agree to PLANE_TOLERANCE (unit normal with a positive first non-zero component,
    offset n . x) share one, as coplanar panes share a plane id in the labels."""
    if not panes:
        return np.zeros(0, dtype=np.int64)
    normals = np.cross(np.array([p.rect.axis_u for p in panes]), np.array([p.rect.axis_v for p in panes]))
    first = np.argmax(np.abs(normals) > 1e-9, axis=1)  # the first non-zero component
    normals *= np.where(normals[np.arange(len(panes)), first] > 0, 1.0, -1.0)[:, None]
    planes = np.column_stack([normals, np.einsum("ij,ij->i", normals, [p.rect.center for p in panes])])
    representatives: list[int] = []  # the first pane of each plane
    indices = np.zeros(len(panes), dtype=np.int64)
    for k in range(len(panes)):
        if representatives:
            match = np.flatnonzero(np.abs(planes[representatives] - planes[k]).max(axis=1) <= PLANE_TOLERANCE)
            if len(match):
                indices[k] = match[0]
                continue
        indices[k] = len(representatives)
        representatives.append(k)
    return indices


@dataclass(eq=False)
class GlassView:
    """What a camera sees of the glass, from a small grid of pixel-centre rays."""

    glass: float  # fraction of rays whose first hit is glass
    layered: float  # fraction of rays that cross two or more panes before anything opaque
    planes: int  # distinct glass planes that are the first hit of at least one ray


def glass_view(camera: Camera, opaque: RectSet, panes: RectSet, plane_of_pane: np.ndarray | None = None,
               width: int = 20, height: int = 16) -> GlassView:
    """Fractions of pixel rays whose first hit is a pane, and that cross >= 2 distinct panes; the
    number of planes seen first (plane_of_pane: the plane of each pane that `panes.primitive`
    indexes, as `plane_indices` gives; None: every pane its own plane)."""
    directions = camera_rays(camera, width, height)
    origin = camera.origin
    panes = panes.in_cone(origin, directions)
    if len(panes) == 0:
        return GlassView(0.0, 0.0, 0)
    pane_t = panes.hit_matrix(origin, directions, T_MIN)
    # Per pane (primitive), the nearest of its faces.
    owners = np.unique(panes.primitive)
    per_pane = np.stack([pane_t[:, panes.primitive == k].min(axis=1) for k in owners], axis=1)
    # Only rays that meet glass need the opaque surfaces.
    opaque_t = np.full(len(directions), np.inf)
    reaching = np.isfinite(per_pane).any(axis=1)
    if reaching.any():
        rays = directions[reaching]
        opaque_t[reaching] = nearest_hits(opaque.in_cone(origin, rays), origin, rays)[0]
    in_front = per_pane < opaque_t[:, None]
    first_glass = in_front.any(axis=1)
    first_pane = owners[np.argmin(per_pane, axis=1)[first_glass]]
    seen = first_pane if plane_of_pane is None else np.asarray(plane_of_pane)[first_pane]
    return GlassView(float(first_glass.mean()), float((in_front.sum(axis=1) >= 2).mean()),
                     int(len(np.unique(seen))))


def scene_rects(surfaces: list[Surface], panes: list[Pane], lights) -> tuple[RectSet, RectSet, RectSet]:
    """(opaque surfaces, panes, area lights) as rect sets; primitives index the given lists."""
    lamps = [light.rect for light in lights if isinstance(light, AreaLight)]
    return (RectSet.batched([s.shape for s in surfaces]), RectSet.batched(pane_shapes(panes)),
            RectSet.batched(lamps))
