"""Labels against the renderer's own first hits: where `instances` and glass depth follow the rule.

CONVENTIONS (Instances and masks): a pixel is pane k exactly when its centre ray's first hit in the
rendered scene is pane k's geometry, any face of a slab included. Here that first hit comes from
Mitsuba (`render.mitsuba.pixel_hits`: float32 triangles and rays), the labels from float64
rectangles, so the two may part only where a pixel centre lies at an edge between two surfaces.
That tolerance band is measured, not assumed:

- band: pixel centres whose first hit (the shape: a pane, an opaque surface, an area light or
  nothing; float64 rays and rectangles, `edge_band`) differs from the first hit at one of
  BAND_DIRECTIONS points BAND_RADIUS_PX pixels away from it. Every centre closer than
  BAND_RADIUS_PX cos(pi / BAND_DIRECTIONS) to a straight edge between two surfaces is in it.
- depth band: glass pixels of a slab where the distance along the ray from the first hit to the
  slab's plane is within DEPTH_BAND_M of the slab's thickness (the depth rule's own edge).

`compare` gives, per pixel, where instances disagree with Mitsuba and where glass depth breaks the
rule; callers count them outside the bands. numpy only: the Mitsuba hits come in as a dict.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from synthglass import geometry
from synthglass.scene.raycast import RectSet, cast_pixel_rays
from synthglass.scene.types import AreaLight, Scene
from synthglass.scene.visibility import pane_shapes

BAND_RADIUS_PX = 1e-3
BAND_DIRECTIONS = 8
DEPTH_BAND_M = 1e-5
# Glass depth is stored as float32: it matches the rule to this relative error.
DEPTH_RTOL = 1e-6


@dataclass(eq=False)
class Agreement:
    """(H, W) bool maps of one image; `counts` sums them."""

    disagree: np.ndarray  # instances != the pane of Mitsuba's first hit (0 for anything else)
    band: np.ndarray  # centres at an edge between two surfaces (module doc)
    depth_wrong: np.ndarray  # both say pane k, and glass depth is not what the rule gives
    depth_band: np.ndarray  # slab pixels at the depth rule's own edge (module doc)

    def counts(self) -> dict[str, int]:
        """Pixel counts: disagreeing (all, outside the band), band, depth errors outside both bands."""
        return {
            "pixels": int(self.disagree.size),
            "disagree": int(self.disagree.sum()),
            "disagree_outside_band": int((self.disagree & ~self.band).sum()),
            "band": int(self.band.sum()),
            "depth_wrong_outside_band": int((self.depth_wrong & ~self.band & ~self.depth_band).sum()),
            "depth_band": int(self.depth_band.sum()),
        }


def _shapes(scene: Scene) -> list:
    """What the renderer intersects, in Mitsuba's shape order: panes by id, surfaces, area lights."""
    panes = sorted(scene.panes, key=lambda p: p.id)
    lamps = [light.rect for light in scene.lights if isinstance(light, AreaLight)]
    return pane_shapes(panes) + [s.shape for s in scene.surfaces] + lamps


def edge_band(scene: Scene, width: int, height: int, radius_px: float = BAND_RADIUS_PX) -> np.ndarray:
    """(H, W) bool: pixel centres whose first hit (float64, the index of the shape in Mitsuba's
    order, -1 for none) differs from that at one of BAND_DIRECTIONS points `radius_px` pixels away
    (each a cast of every pixel with the principal point moved the other way)."""
    K = scene.camera.intrinsics(width, height)
    rects = RectSet.from_shapes(_shapes(scene)).transformed(scene.camera.world_to_camera())
    # Only rects in the cone around the image's corner rays can be hit: drop the others once.
    corners = np.array([[-1, -1, 1], [width, -1, 1], [-1, height, 1], [width, height, 1]], dtype=np.float64)
    rects = rects.in_cone(np.zeros(3), corners @ np.linalg.inv(K).T)
    centre = cast_pixel_rays(rects, K, width, height).primitive
    band = np.zeros((height, width), dtype=bool)
    for angle in np.arange(BAND_DIRECTIONS) * (2.0 * np.pi / BAND_DIRECTIONS):
        shifted = K.copy()
        shifted[:2, 2] -= radius_px * np.array([np.cos(angle), np.sin(angle)])
        band |= cast_pixel_rays(rects, shifted, width, height).primitive != centre
    return band


def mitsuba_instances(scene: Scene, hits: dict) -> np.ndarray:
    """(H, W) int64 pane id of Mitsuba's first hit (shape `pane_<k>`), 0 for anything else."""
    ids = np.array([int(name[5:]) if name.startswith("pane_") else 0 for name in hits["ids"]] + [0])
    return ids[hits["index"]]


def expected_glass_depth(scene: Scene, instances: np.ndarray, hit_points: np.ndarray,
                         width: int, height: int) -> tuple[np.ndarray, np.ndarray]:
    """The rule's glass depth (H, W) at first hits `hit_points` (world, (H, W, 3)) on the panes
    `instances` says, and the depth band (H, W) bool (module doc).

    A sheet's depth is where the ray meets it; a slab's, where the ray meets its labelled face's
    plane, unless that point lies farther along the ray from the first hit than the slab's
    thickness (or behind the camera, or nowhere): then 0.
    """
    world_to_camera = scene.camera.world_to_camera()
    rays = geometry.pixel_rays(scene.camera.intrinsics(width, height), width, height)
    points = geometry.transform_points(world_to_camera, hit_points)
    expected = np.zeros((height, width))
    depth_band = np.zeros((height, width), dtype=bool)
    for pane in scene.panes:
        own = instances == pane.id
        if not own.any():
            continue
        face = pane.labelled_face(scene.camera.origin)
        normal, offset = geometry.transform_plane(world_to_camera, face.normal, -face.normal @ face.center)
        depth = geometry.depth_from_plane(normal, offset, rays[own])
        if pane.thickness == 0:
            expected[own] = depth
            continue
        with np.errstate(invalid="ignore"):
            gap = np.linalg.norm(depth[:, None] * rays[own] - points[own], axis=1)
            expected[own] = np.where((depth > 0) & (gap <= pane.thickness), depth, 0.0)
            depth_band[own] = np.abs(gap - pane.thickness) <= DEPTH_BAND_M
    return expected, depth_band


def compare(scene: Scene, instances: np.ndarray, glass_depth: np.ndarray, hits: dict) -> Agreement:
    """Labels (`instances`, `glass_depth`, (H, W)) of `scene` against Mitsuba's first hits `hits`
    (`pixel_hits` at the same size)."""
    height, width = instances.shape
    found = mitsuba_instances(scene, hits)
    both = (instances > 0) & (instances == found)
    expected, depth_band = expected_glass_depth(scene, np.where(both, found, 0), hits["position"],
                                                width, height)
    stored = glass_depth.astype(np.float64)
    depth_wrong = both & ~(np.abs(stored - expected) <= DEPTH_RTOL * expected)
    return Agreement(
        disagree=instances.astype(np.int64) != found,
        band=edge_band(scene, width, height),
        depth_wrong=depth_wrong,
        depth_band=depth_band & both,
    )
