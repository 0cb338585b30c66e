"""Few-ray visibility queries for the builders: is glass really in view, does a ray cross two panes,
what does the exposure meter see. World frame, numpy, vectorised over rays and rectangles.

The intersection rule is `synthglass.raycast`'s (two-sided rects, hit when t > t_min and the hit
lies within the half sizes); this module only trades its per-rect loop for one matrix product per
chunk of rays, because builders ask a few hundred rays at a time.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from synthglass import geometry
from synthglass.scene.types import AreaLight, Box, Camera, Pane, Rect, Surface

_CHUNK = 512


@dataclass(frozen=True, eq=False)
class Rects:
    """M rects as arrays: centres, unit axes and normals (M, 3), half sizes (M,), and `owner` (M,),
    the index of the shape each rect came from."""

    centers: np.ndarray
    axes_u: np.ndarray
    axes_v: np.ndarray
    normals: np.ndarray
    half_u: np.ndarray
    half_v: np.ndarray
    owner: np.ndarray

    @staticmethod
    def of(shapes: list[Rect | Box]) -> "Rects":
        """Rects of Rects (one each) and Boxes (six faces each, computed for all boxes at once)."""
        rects = [(i, s) for i, s in enumerate(shapes) if isinstance(s, Rect)]
        boxes = [(i, s) for i, s in enumerate(shapes) if isinstance(s, Box)]
        parts = []
        if rects:
            parts.append((np.array([r.center for _, r in rects]), np.array([r.axis_u for _, r in rects]),
                          np.array([r.axis_v for _, r in rects]), np.array([r.half_u for _, r in rects]),
                          np.array([r.half_v for _, r in rects]), np.array([i for i, _ in rects])))
        if boxes:
            center = np.array([b.center for _, b in boxes])  # (B, 3)
            rotation = np.array([b.rotation for _, b in boxes])  # (B, 3, 3), columns = box axes
            half = np.array([b.half_extents for _, b in boxes])  # (B, 3)
            index = np.array([i for i, _ in boxes])
            for axis in range(3):  # the two faces normal to each box axis
                a, b = (axis + 1) % 3, (axis + 2) % 3
                offset = rotation[:, :, axis] * half[:, axis:axis + 1]
                for sign in (1.0, -1.0):
                    parts.append((center + sign * offset, rotation[:, :, a], rotation[:, :, b], half[:, a],
                                  half[:, b], index))
        if not parts:
            empty = np.zeros((0, 3))
            return Rects(empty, empty, empty, empty, np.zeros(0), np.zeros(0), np.zeros(0, np.int64))
        centers, axes_u, axes_v, half_u, half_v, owner = (np.concatenate(column) for column in zip(*parts))
        axes_u = axes_u / np.linalg.norm(axes_u, axis=1, keepdims=True)
        axes_v = axes_v / np.linalg.norm(axes_v, axis=1, keepdims=True)
        return Rects(centers.astype(np.float64), axes_u, axes_v, np.cross(axes_u, axes_v),
                     half_u.astype(np.float64), half_v.astype(np.float64), owner.astype(np.int64))

    def __len__(self) -> int:
        return len(self.half_u)

    def subset(self, mask: np.ndarray) -> "Rects":
        return Rects(self.centers[mask], self.axes_u[mask], self.axes_v[mask], self.normals[mask],
                     self.half_u[mask], self.half_v[mask], self.owner[mask])

    def in_cone(self, apex: np.ndarray, directions: np.ndarray) -> "Rects":
        """The rects whose bounding spheres meet the cone from `apex` around `directions` (N, 3):
        the only ones rays from apex along those directions can hit."""
        unit = directions / np.linalg.norm(directions, axis=1, keepdims=True)
        axis = unit.mean(axis=0)
        axis /= np.linalg.norm(axis)
        cos_half = float(np.clip((unit @ axis).min(), -1.0, 1.0))
        if cos_half <= 0.0 or len(self) == 0:
            return self
        sin_half = np.sqrt(1.0 - cos_half**2)
        radius = np.hypot(self.half_u, self.half_v)
        offset = self.centers - apex
        along = offset @ axis
        across = np.linalg.norm(offset - along[:, None] * axis, axis=1)
        # Distance from each centre to the cone's surface (negative inside), against the radius.
        return self.subset((across * cos_half - along * sin_half <= radius) & (along >= -radius))

    def hits(self, origins: np.ndarray, directions: np.ndarray, t_min: float = 1e-6) -> np.ndarray:
        """(R, M) ray parameter t of every ray against every rect, inf where it misses.

        origins: (R, 3), or (3,) when all rays start at one point (cheaper); directions: (R, 3).
        """
        out = np.full((len(directions), len(self)), np.inf)
        if len(self) == 0:
            return out
        center_n = np.einsum("ij,ij->i", self.centers, self.normals)
        center_u = np.einsum("ij,ij->i", self.centers, self.axes_u)
        center_v = np.einsum("ij,ij->i", self.centers, self.axes_v)
        origins = np.asarray(origins, dtype=np.float64)
        if origins.ndim == 1:  # one origin: its dot products are per rect, not per ray
            base_n = center_n - self.normals @ origins
            base_u = center_u - self.axes_u @ origins
            base_v = center_v - self.axes_v @ origins
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            for start in range(0, len(directions), _CHUNK):
                d = directions[start:start + _CHUNK]
                if origins.ndim == 1:
                    bn, bu, bv = base_n, base_u, base_v
                else:
                    o = origins[start:start + _CHUNK]
                    bn, bu, bv = (center_n - o @ self.normals.T, center_u - o @ self.axes_u.T,
                                  center_v - o @ self.axes_v.T)
                t = bn / (d @ self.normals.T)
                inside = (np.abs(t * (d @ self.axes_u.T) - bu) <= self.half_u) \
                    & (np.abs(t * (d @ self.axes_v.T) - bv) <= self.half_v) & (t > t_min)
                out[start:start + _CHUNK] = np.where(inside, t, np.inf)
        return out
        # float32: millimetre precision at a hundred metres is plenty for visibility questions.
        normals, axes_u, axes_v = (a.astype(np.float32) for a in (self.normals, self.axes_u, self.axes_v))
        half_u, half_v = self.half_u.astype(np.float32), self.half_v.astype(np.float32)
        center_n = np.einsum("ij,ij->i", self.centers, self.normals).astype(np.float32)
        center_u = np.einsum("ij,ij->i", self.centers, self.axes_u).astype(np.float32)
        center_v = np.einsum("ij,ij->i", self.centers, self.axes_v).astype(np.float32)
        directions = np.asarray(directions, dtype=np.float32)
        origins = np.asarray(origins, dtype=np.float64)
        if origins.ndim == 1:  # one origin: its dot products are per rect, not per ray
            base_n = (center_n - self.normals @ origins).astype(np.float32)
            base_u = (center_u - self.axes_u @ origins).astype(np.float32)
            base_v = (center_v - self.axes_v @ origins).astype(np.float32)
        else:
            origins = origins.astype(np.float32)
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            for start in range(0, len(directions), _CHUNK):
                d = directions[start:start + _CHUNK]
                if origins.ndim == 1:
                    bn, bu, bv = base_n, base_u, base_v
                else:
                    o = origins[start:start + _CHUNK]
                    bn, bu, bv = center_n - o @ normals.T, center_u - o @ axes_u.T, center_v - o @ axes_v.T
                t = bn / (d @ normals.T)
                inside = (np.abs(t * (d @ axes_u.T) - bu) <= half_u) \
                    & (np.abs(t * (d @ axes_v.T) - bv) <= half_v) & (t > t_min)
                out[start:start + _CHUNK] = np.where(inside, t, np.inf)
        return out

    def nearest(self, origins: np.ndarray, directions: np.ndarray, t_min: float = 1e-6):
        """(t (R,), rect index (R,), -1 where nothing is hit) of the nearest hit of each ray (origins
        as in `hits`)."""
        t = self.hits(origins, directions, t_min)
        if t.shape[1] == 0:
            return np.full(len(directions), np.inf), np.full(len(directions), -1)
        index = np.argmin(t, axis=1)
        nearest = t[np.arange(len(t)), index]
        return nearest, np.where(np.isfinite(nearest), index, -1)


def camera_rays(camera: Camera, width: int, height: int) -> np.ndarray:
    """(height * width, 3) world directions of the pixel-centre rays of a width x height image."""
    world_to_camera = camera.world_to_camera()
    rays = geometry.pixel_rays(camera.intrinsics(width, height), width, height)
    return rays.reshape(-1, 3) @ world_to_camera[:3, :3]


def pane_shapes(panes: list[Pane]) -> list[Rect | Box]:
    """A sheet is its rect, a slab its box (as the labels see them)."""
    return [pane.rect if pane.thickness == 0 else pane.box() for pane in panes]


@dataclass(eq=False)
class GlassView:
    """What a camera sees of the glass: fractions of a small grid of pixel-centre rays."""

    glass: float  # first hit is glass
    layered: float  # the ray crosses two or more panes before anything opaque


def glass_view(camera: Camera, opaque: Rects, panes: Rects, width: int = 20, height: int = 16) -> GlassView:
    """Fractions of pixel rays whose first hit is a pane, and that cross >= 2 distinct panes."""
    directions = camera_rays(camera, width, height)
    origin = camera.origin
    opaque_t, _ = opaque.in_cone(origin, directions).nearest(origin, directions)
    panes = panes.in_cone(origin, directions)
    if len(panes) == 0:
        return GlassView(0.0, 0.0)
    pane_t = panes.hits(origin, directions)
    # Per pane (owner), the nearest of its faces.
    owners = np.unique(panes.owner)
    per_pane = np.stack([pane_t[:, panes.owner == k].min(axis=1) for k in owners], axis=1)
    in_front = per_pane < opaque_t[:, None]
    first_glass = in_front.any(axis=1)
    return GlassView(float(first_glass.mean()), float((in_front.sum(axis=1) >= 2).mean()))


def scene_rects(surfaces: list[Surface], panes: list[Pane], lights) -> tuple[Rects, Rects, Rects]:
    """(opaque surfaces, panes, area lights) as Rects; owners index the given lists."""
    lamps = [light.rect for light in lights if isinstance(light, AreaLight)]
    return Rects.of([s.shape for s in surfaces]), Rects.of(pane_shapes(panes)), Rects.of(lamps)
