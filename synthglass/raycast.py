"""Exact ray casting against a scene's rectangles (numpy, float64, no renderer).

Everything solid in a `Scene` is a `Rect` or a `Box` (six rects), so one primitive suffices: a
two-sided planar rectangle. `RectSet` holds many of them as arrays, remembering for each rect which
shape it came from (`primitive`, the index in the list of shapes) and which face (`face`: 0 for a
Rect, 0..5 for a Box in `Box.faces()` order: +x, -x, +y, -y, +z, -z).

Two casts share one intersection rule (hit when t > t_min, |a| <= half_u and |b| <= half_v with
(a, b) the hit's coordinates along the rect's axes; ties go to the lower rect index):
- `intersect_rays`: arbitrary rays (origins, directions) in any frame, every ray against every rect.
- `cast_pixel_rays`: the rays r = K^-1 [u, v, 1] through every pixel centre from the camera centre,
  rects in the camera frame. Each rect is tested only on the pixels inside the bounding box of its
  image (its corners projected after clipping it to the part in front of the camera that rays can
  reach), with a running nearest-t buffer. With K's last row (0, 0, 1), t is the z-depth.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

from synthglass import geometry
from synthglass.scene.types import Box, Rect

# Rects closer than this to the camera centre (metres) are tested on every pixel: no bounding box.
_NEAR_DISTANCE = 1e-9
# Pixels of slack around each projected bounding box, against rounding in the projection.
_BOX_MARGIN = 1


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
        """Flatten Rects (one rect each) and Boxes (six each) into one set."""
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

    def __len__(self) -> int:
        return len(self.half_u)

    @property
    def normals(self) -> np.ndarray:
        """(M, 3) unit normals axis_u x axis_v."""
        return np.cross(self.axes_u, self.axes_v)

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

    origins, directions: (..., 3) (broadcast against each other; directions need not be unit, t is
    in units of |d|). Every ray is tested against every rect: O(rays x rects).
    """
    origins, directions = np.broadcast_arrays(
        np.asarray(origins, dtype=np.float64), np.asarray(directions, dtype=np.float64)
    )
    shape = origins.shape[:-1]
    origins = origins.reshape(-1, 3)
    directions = directions.reshape(-1, 3)
    nearest = np.full(len(origins), np.inf)
    index = np.full(len(origins), -1, dtype=np.int64)
    normals = rects.normals
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        for k in range(len(rects)):
            to_center = rects.centers[k] - origins
            t = (to_center @ normals[k]) / (directions @ normals[k])
            offset = t[:, None] * directions - to_center
            inside = (np.abs(offset @ rects.axes_u[k]) <= rects.half_u[k]) & (
                np.abs(offset @ rects.axes_v[k]) <= rects.half_v[k]
            )
            closer = inside & (t > t_min) & (t < nearest)
            nearest[closer] = t[closer]
            index[closer] = k
    return _hits(rects, nearest.reshape(shape), index.reshape(shape))


def _clip_in_front(polygon: np.ndarray, z_min: float) -> np.ndarray:
    """The part z >= z_min of a convex polygon (n, 3), by Sutherland-Hodgman against one plane."""
    kept = []
    for i in range(len(polygon)):
        current, following = polygon[i], polygon[(i + 1) % len(polygon)]
        current_in, following_in = current[2] >= z_min, following[2] >= z_min
        if current_in:
            kept.append(current)
        if current_in != following_in:
            s = (z_min - current[2]) / (following[2] - current[2])
            kept.append(current + s * (following - current))
    return np.array(kept).reshape(-1, 3)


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
    for k in range(len(rects)):
        if z_min[k] * longest_ray < _NEAR_DISTANCE:
            continue  # the rect (almost) touches the camera centre: every pixel
        polygon = corners[k]
        if polygon[:, 2].min() < z_min[k]:
            polygon = _clip_in_front(polygon, z_min[k])
            if len(polygon) == 0:
                boxes[k] = (0, 0, 0, 0)
                continue
        pixels = geometry.project_points(K, polygon)
        low = np.clip(np.floor(pixels.min(axis=0)) - _BOX_MARGIN, 0, [width, height])
        high = np.clip(np.ceil(pixels.max(axis=0)) + _BOX_MARGIN + 1, 0, [width, height])
        boxes[k] = (low[0], max(high[0], low[0]), low[1], max(high[1], low[1]))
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
