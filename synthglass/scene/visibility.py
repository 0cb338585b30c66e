"""Few-ray visibility queries for the builders: is glass really in view, how many glass planes does
the camera see, does a ray cross two panes, what does the exposure meter see. World frame, numpy.

Rect sets and the intersection rule are `synthglass.scene.raycast`'s (`RectSet.batched`, whose
boxes are built all at once, `RectSet.hit_matrix` and `intersect_rays`): the builders ask a few
hundred rays at a time against a whole scene, one matrix product per chunk of rays.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from synthglass import geometry
from synthglass.scene.raycast import RectSet, intersect_rays
from synthglass.scene.types import Box, Camera, Pane, Rect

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


# Panes whose planes (unit normals, offsets in metres) agree to this share a plane.
COPLANAR_TOLERANCE = 1e-6


def plane_indices(panes: list[Pane], viewpoint) -> np.ndarray:
    """(P,) int64 plane of each pane seen from `viewpoint` (the camera centre, world frame): 0, 1,
    ... in order of first appearance. The one rule for "coplanar" (the labels' plane ids and the
    builders' plane counts both come from here).

    A pane's plane is that of its labelled face (`Pane.labelled_face`: a sheet itself, a slab's face
    on the viewpoint's side). Two panes share a plane when, with one of the two signs, their unit
    normals and their offsets measured from the viewpoint agree to COPLANAR_TOLERANCE (Euclidean
    norm, so every component does). Neither depends on the camera's rotation, so panes grouped
    here also agree componentwise in the canonical camera-frame planes of planes.json.
    """
    if not panes:
        return np.zeros(0, dtype=np.int64)
    normals = np.array([pane.rect.normal for pane in panes])
    centers = np.array([pane.rect.center for pane in panes])
    along = np.einsum("ij,ij->i", np.asarray(viewpoint, dtype=np.float64) - centers, normals)
    # The labelled face (as Pane.labelled_face picks it): the mid-plane moved half the thickness
    # towards the viewpoint, its normal facing the viewpoint.
    normals *= np.where(along >= 0, 1.0, -1.0)[:, None]
    offsets = np.abs(along) - np.array([pane.thickness / 2 for pane in panes])
    same = np.zeros((len(panes), len(panes)), dtype=bool)
    for sign in (1.0, -1.0):
        normal_gap = np.linalg.norm(normals[:, None, :] - sign * normals[None, :, :], axis=2)
        same |= (normal_gap <= COPLANAR_TOLERANCE) & (np.abs(offsets[:, None] - sign * offsets[None, :])
                                                       <= COPLANAR_TOLERANCE)
    representatives: list[int] = []  # the first pane of each plane
    indices = np.zeros(len(panes), dtype=np.int64)
    for k in range(len(panes)):
        match = next((i for i, first in enumerate(representatives) if same[k, first]), None)
        if match is None:
            match = len(representatives)
            representatives.append(k)
        indices[k] = match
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
    indexes, as `plane_indices` gives from the camera's origin; None: every pane its own plane)."""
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

