"""Exact ray casting against a scene's rectangles (numpy, float64, no renderer).

Everything solid in a `Scene` is a `Rect` or a `Box` (six rects), so one primitive suffices: a
two-sided planar rectangle. `RectSet` holds many of them as arrays, remembering for each rect which
shape it came from (`primitive`, the index in the list of shapes) and which face (`face`: 0 for a
Rect, 0..5 for a Box in `Box.faces()` order: +x, -x, +y, -y, +z, -z).

Every cast uses one intersection rule (hit when t > t_min, |a| <= half_u and |b| <= half_v with
(a, b) the hit's coordinates along the rect's axes; ties go to the lower rect index):
- `RectSet.hit_matrix`: t of every ray against every rect, a chunk of rays at a time (one matrix
  product per chunk; one shared origin is cheaper). The scene builders' few-ray queries
  (`synthglass.scene.visibility`, the exposure meter, the camera's lines of sight in
  `synthglass.scene.viewpoint`: a segment is the ray start + t (end - start), t <= 1) use it.
- `intersect_rays`: the nearest hit of arbitrary rays (origins, directions) in any frame, from
  `hit_matrix`.
- `cast_pixel_rays`: the rays r = K^-1 [u, v, 1] through every pixel centre from the camera centre,
  rects in the camera frame (the labels). Each rect is tested only on the pixels inside the
  bounding box of its image (its corners projected after clipping it to the part in front of the
  camera that rays can reach), with a running nearest-t buffer. With K's last row (0, 0, 1), t is
  the z-depth.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import Sequence

import numpy as np

from synthglass import geometry
from synthglass.scene.types import Box, Rect

# Rects closer than this to the camera centre (metres) are tested on every pixel: no bounding box.
_NEAR_DISTANCE = 1e-9
# Pixels of slack around each projected bounding box, against rounding in the projection.
_BOX_MARGIN = 1
# Rays per chunk of `RectSet.hit_matrix` (a chunk costs chunk x rects floats of memory).
_CHUNK = 512
# The camera frame's optical axis.
_FORWARD = np.array([0.0, 0.0, 1.0])


@dataclass(frozen=True, eq=False)
class RectSet:
    """M rectangles as arrays (float64): centres, unit axes (M, 3); half sizes (M,).

    `primitive` (M,) int64 is the index of the shape each rect came from, `face` (M,) int64 its
    face within that shape (0 for a Rect, Box.faces() order for a Box).
    """

    centers: np.ndarray
    axes_u: np.ndarray
    axes_v: np.ndarray
    half_u: np.ndarray
    half_v: np.ndarray
    primitive: np.ndarray
    face: np.ndarray

    @classmethod
    def from_shapes(cls, shapes: Sequence[Rect | Box]) -> "RectSet":
        """Flatten Rects (one rect each) and Boxes (six each, `Box.faces()`) into one set, shape by
        shape."""
        rects: list[Rect] = []
        primitive: list[int] = []
        face: list[int] = []
        for index, shape in enumerate(shapes):
            if not isinstance(shape, (Box, Rect)):
                raise TypeError(f"cannot ray cast a {type(shape).__name__}: only Rect and Box")
            faces = shape.faces() if isinstance(shape, Box) else [shape]
            rects.extend(faces)
            primitive.extend([index] * len(faces))
            face.extend(range(len(faces)))
        return cls.from_rects(rects, primitive, face)

    @classmethod
    def from_rects(cls, rects: Sequence[Rect], primitive=None, face=None) -> "RectSet":
        """A set of the given rects; primitive defaults to 0..M-1 and face to 0."""
        count = len(rects)

        def stack(values) -> np.ndarray:
            return np.array(values, dtype=np.float64).reshape(count, 3)

        return cls(
            centers=stack([r.center for r in rects]),
            axes_u=stack([r.axis_u for r in rects]),
            axes_v=stack([r.axis_v for r in rects]),
            half_u=np.array([r.half_u for r in rects], dtype=np.float64),
            half_v=np.array([r.half_v for r in rects], dtype=np.float64),
            primitive=np.arange(count) if primitive is None else np.asarray(primitive, dtype=np.int64),
            face=np.zeros(count, np.int64) if face is None else np.asarray(face, dtype=np.int64),
        )

    @classmethod
    def batched(cls, shapes: Sequence[Rect | Box]) -> "RectSet":
        """The rects of `shapes` as `from_shapes` gives them (the same geometry and `primitive`,
        `face`, to rounding), built for all boxes at once: fast, for the scene builders, which ask
        this of every candidate scene. The order differs: the Rects first, then the boxes' faces
        face by face (every box's +x face, then every -x face, ...)."""
        rects = [(i, s) for i, s in enumerate(shapes) if isinstance(s, Rect)]
        boxes = [(i, s) for i, s in enumerate(shapes) if isinstance(s, Box)]
        if len(rects) + len(boxes) != len(shapes):
            other = next(s for s in shapes if not isinstance(s, (Box, Rect)))
            raise TypeError(f"cannot ray cast a {type(other).__name__}: only Rect and Box")
        parts = []
        if rects:
            parts.append((np.array([r.center for _, r in rects]), np.array([r.axis_u for _, r in rects]),
                          np.array([r.axis_v for _, r in rects]), np.array([r.half_u for _, r in rects]),
                          np.array([r.half_v for _, r in rects]), np.array([i for i, _ in rects]),
                          np.zeros(len(rects), np.int64)))
        if boxes:
            center = np.array([b.center for _, b in boxes])  # (B, 3)
            rotation = np.array([b.rotation for _, b in boxes])  # (B, 3, 3), columns = box axes
            half = np.array([b.half_extents for _, b in boxes])  # (B, 3)
            index = np.array([i for i, _ in boxes])
            for axis in range(3):  # Box.faces(): the faces normal to each axis, + then -
                a, b = (axis + 1) % 3, (axis + 2) % 3
                offset = rotation[:, :, axis] * half[:, axis:axis + 1]
                for number, sign in enumerate((1.0, -1.0)):
                    parts.append((center + sign * offset, rotation[:, :, a], sign * rotation[:, :, b],
                                  half[:, a], half[:, b], index, np.full(len(boxes), 2 * axis + number)))
        if not parts:
            return cls.from_rects([])
        centers, axes_u, axes_v, half_u, half_v, primitive, face = (np.concatenate(c) for c in zip(*parts))
        axes_u = axes_u / np.linalg.norm(axes_u, axis=1, keepdims=True)
        axes_v = axes_v / np.linalg.norm(axes_v, axis=1, keepdims=True)
        return cls(centers.astype(np.float64), axes_u, axes_v, half_u.astype(np.float64),
                   half_v.astype(np.float64), primitive.astype(np.int64), face.astype(np.int64))

    def __len__(self) -> int:
        return len(self.half_u)

    @cached_property
    def normals(self) -> np.ndarray:
        """(M, 3) unit normals axis_u x axis_v."""
        return np.cross(self.axes_u, self.axes_v).reshape(-1, 3)

    def subset(self, mask: np.ndarray) -> "RectSet":
        """The rects selected by a boolean mask (or an index array), their primitive and face kept."""
        subset = RectSet(self.centers[mask], self.axes_u[mask], self.axes_v[mask], self.half_u[mask],
                         self.half_v[mask], self.primitive[mask], self.face[mask])
        if "normals" in self.__dict__:  # carry the cached normals over
            subset.__dict__["normals"] = self.normals[mask]
        return subset

    def in_cone(self, apex: np.ndarray, directions: np.ndarray) -> "RectSet":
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

    def hit_matrix(self, origins, directions, t_min: float = 0.0) -> np.ndarray:
        """(R, M) parameter t of every ray X = o + t d against every rect, inf where it misses (the
        module's rule: t > t_min, within the half sizes; t in units of |d|).

        origins: (R, 3), or (3,) when all rays start at one point (cheaper: its dot products with
        the rects' axes are per rect, not per ray); directions: (R, 3).
        """
        directions = np.asarray(directions, dtype=np.float64).reshape(-1, 3)
        out = np.full((len(directions), len(self)), np.inf)
        if len(self) == 0:
            return out
        normals, axes_u, axes_v = self.normals, self.axes_u, self.axes_v
        # The rects' centres along their own axes; minus the origins' gives the per-ray offsets.
        center_n = np.einsum("ij,ij->i", self.centers, normals)
        center_u = np.einsum("ij,ij->i", self.centers, axes_u)
        center_v = np.einsum("ij,ij->i", self.centers, axes_v)
        origins = np.asarray(origins, dtype=np.float64)
        shared = origins.ndim == 1
        if shared:
            base_n, base_u, base_v = (center_n - normals @ origins, center_u - axes_u @ origins,
                                      center_v - axes_v @ origins)
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            for start in range(0, len(directions), _CHUNK):
                d = directions[start:start + _CHUNK]
                if not shared:
                    o = origins[start:start + _CHUNK]
                    base_n, base_u, base_v = (center_n - o @ normals.T, center_u - o @ axes_u.T,
                                              center_v - o @ axes_v.T)
                t = base_n / (d @ normals.T)
                inside = (np.abs(t * (d @ axes_u.T) - base_u) <= self.half_u) \
                    & (np.abs(t * (d @ axes_v.T) - base_v) <= self.half_v) & (t > t_min)
                out[start:start + _CHUNK] = np.where(inside, t, np.inf)
        return out

    def corners(self) -> np.ndarray:
        """(M, 4, 3) corners in Rect.corners() order: (-u,-v), (+u,-v), (+u,+v), (-u,+v)."""
        u = self.axes_u * self.half_u[:, None]
        v = self.axes_v * self.half_v[:, None]
        c = self.centers
        return np.stack([c - u - v, c + u - v, c + u + v, c - u + v], axis=1)

    def transformed(self, transform) -> "RectSet":
        """The same rects after the 4x4 rigid transform X' = R X + t (e.g. world_to_camera)."""
        rotation = np.asarray(transform, dtype=np.float64)[:3, :3]
        return RectSet(
            centers=geometry.transform_points(transform, self.centers),
            axes_u=self.axes_u @ rotation.T,
            axes_v=self.axes_v @ rotation.T,
            half_u=self.half_u,
            half_v=self.half_v,
            primitive=self.primitive,
            face=self.face,
        )


@dataclass(frozen=True, eq=False)
class Hits:
    """Nearest hit per ray, all of the rays' shape: t (float64, inf where nothing is hit), rect,
    primitive and face (int64, -1 where nothing is hit)."""

    t: np.ndarray
    rect: np.ndarray
    primitive: np.ndarray
    face: np.ndarray

    @property
    def hit(self) -> np.ndarray:
        return self.rect >= 0


def _hits(rects: RectSet, t: np.ndarray, rect: np.ndarray) -> Hits:
    # rect -1 (no hit) picks the appended -1.
    primitive = np.append(rects.primitive, -1)[rect]
    face = np.append(rects.face, -1)[rect]
    return Hits(t=t, rect=rect, primitive=primitive, face=face)


def intersect_rays(rects: RectSet, origins, directions, t_min: float = 0.0) -> Hits:
    """Nearest hit of each ray X = o + t d with t > t_min (rays and rects in the same frame).

    origins: (3,) for rays from one point, else (..., 3) broadcast against directions (..., 3)
    (directions need not be unit, t is in units of |d|). Every ray is tested against every rect
    (`RectSet.hit_matrix`, a chunk of rays at a time): O(rays x rects).
    """
    origins = np.asarray(origins, dtype=np.float64)
    directions = np.asarray(directions, dtype=np.float64)
    if origins.ndim == 1:
        shape = directions.shape[:-1]
    else:
        origins, directions = np.broadcast_arrays(origins, directions)
        shape = origins.shape[:-1]
        origins = origins.reshape(-1, 3)
    directions = directions.reshape(-1, 3)
    nearest = np.full(len(directions), np.inf)
    index = np.full(len(directions), -1, dtype=np.int64)
    if len(rects):
        for start in range(0, len(directions), _CHUNK):
            chunk = slice(start, start + _CHUNK)
            t = rects.hit_matrix(origins if origins.ndim == 1 else origins[chunk], directions[chunk], t_min)
            first = np.argmin(t, axis=1)  # the lowest index among equal t
            nearest[chunk] = t[np.arange(len(t)), first]
            index[chunk] = np.where(np.isfinite(nearest[chunk]), first, -1)
    return _hits(rects, nearest.reshape(shape), index.reshape(shape))


def pixel_boxes(rects: RectSet, K, width: int, height: int) -> np.ndarray:
    """(M, 4) int64 pixel boxes [u0, u1, v0, v1) (exclusive ends) that contain every pixel whose
    centre ray r = K^-1 [u, v, 1], t > 0, can hit each rect (rects in the camera frame).

    A hit X = t r on a rect at distance D from the camera centre has z = |X| / |r| >= D / max|r|,
    so clipping the rect to z >= D / max|r| loses no hit, and the clipped polygon projects to a
    bounded convex region. A rect that nothing reaches gets an empty box.
    """
    K = np.asarray(K, dtype=np.float64)
    boxes = np.tile(np.array([0, width, 0, height], dtype=np.int64), (len(rects), 1))
    if len(rects) == 0:
        return boxes
    image_corners = np.array([[0, 0, 1], [width - 1, 0, 1], [0, height - 1, 1], [width - 1, height - 1, 1]])
    corner_rays = image_corners @ np.linalg.inv(K).T
    longest_ray = np.linalg.norm(corner_rays, axis=1).max()
    if np.any(corner_rays[:, 2] <= 0):
        return boxes  # not a forward-looking pinhole K: test every pixel
    # Distance from the camera centre to each rect: clamp the centre's in-plane coordinates.
    a = np.clip(-np.einsum("ij,ij->i", rects.centers, rects.axes_u), -rects.half_u, rects.half_u)
    b = np.clip(-np.einsum("ij,ij->i", rects.centers, rects.axes_v), -rects.half_v, rects.half_v)
    closest = rects.centers + a[:, None] * rects.axes_u + b[:, None] * rects.axes_v
    z_min = np.linalg.norm(closest, axis=1) / longest_ray * (1.0 - 1e-9)
    corners = rects.corners()
    far = z_min * longest_ray >= _NEAR_DISTANCE  # else the rect (almost) touches the camera: every pixel
    whole = far & (corners[:, :, 2].min(axis=1) >= z_min)  # wholly in front: no clipping
    # Each corner's pixel, from one projection of all the unclipped rects at once.
    low = np.full((len(rects), 2), np.inf)
    high = np.full((len(rects), 2), -np.inf)
    pixels = geometry.project_points(K, corners[whole])
    low[whole], high[whole] = pixels.min(axis=1), pixels.max(axis=1)
    for k in np.flatnonzero(far & ~whole):
        polygon = geometry.clip_polygon(corners[k], _FORWARD, -z_min[k])  # the part z >= z_min
        if len(polygon):
            pixels = geometry.project_points(K, polygon)
            low[k], high[k] = pixels.min(axis=0), pixels.max(axis=0)
    reached = far & np.isfinite(low[:, 0])  # (a rect wholly behind z_min has nothing left)
    low = np.clip(np.floor(low[reached]) - _BOX_MARGIN, 0, [width, height])
    high = np.maximum(np.clip(np.ceil(high[reached]) + _BOX_MARGIN + 1, 0, [width, height]), low)
    boxes[far & ~reached] = 0
    boxes[reached] = np.stack([low[:, 0], high[:, 0], low[:, 1], high[:, 1]], axis=1).astype(np.int64)
    return boxes


def cast_pixel_rays(rects: RectSet, K, width: int, height: int) -> Hits:
    """Nearest hit (t > 0) of the ray r = K^-1 [u, v, 1] from the camera centre through every pixel
    centre. rects are in the camera frame. Returns Hits of shape (height, width); t is the parameter
    along r, i.e. the z-depth when K's last row is (0, 0, 1).

    r is affine in (u, v), so every dot product with r is a row term plus a column term: each rect
    costs a few broadcast operations on the pixels of its bounding box.
    """
    inverse = np.linalg.inv(np.asarray(K, dtype=np.float64))
    du, dv, base = inverse[:, 0], inverse[:, 1], inverse[:, 2]  # r = du u + dv v + base
    columns = np.arange(width, dtype=np.float64)
    rows = np.arange(height, dtype=np.float64)
    nearest = np.full((height, width), np.inf)
    index = np.full((height, width), -1, dtype=np.int64)
    normals = rects.normals
    boxes = pixel_boxes(rects, K, width, height)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        for k in range(len(rects)):
            u0, u1, v0, v1 = boxes[k]
            if u0 >= u1 or v0 >= v1:
                continue
            us, vs = columns[u0:u1][None, :], rows[v0:v1][:, None]

            def along(axis: np.ndarray) -> np.ndarray:
                # axis . r for the box's pixels, (v1 - v0, u1 - u0)
                return (axis @ du) * us + ((axis @ dv) * vs + axis @ base)

            center = rects.centers[k]
            t = (normals[k] @ center) / along(normals[k])
            axis_u, axis_v = rects.axes_u[k], rects.axes_v[k]
            closer = (t > 0.0) & (t < nearest[v0:v1, u0:u1])
            closer &= np.abs(t * along(axis_u) - axis_u @ center) <= rects.half_u[k]
            closer &= np.abs(t * along(axis_v) - axis_v @ center) <= rects.half_v[k]
            nearest[v0:v1, u0:u1][closer] = t[closer]
            index[v0:v1, u0:u1][closer] = k
    return _hits(rects, nearest, index)
