"""Every geometric convention of synthglass, in one place (numpy only).

See CONVENTIONS.md: OpenCV camera frame (x right, y down, z forward), world y up, planes
n . X + d = 0 with |n| = 1 in the camera frame, canonical sign n_z <= 0, angles
theta1 = asin(n_y), theta2 = atan2(n_x, -n_z), z-depth (never ray length), pixel centres at
integer coordinates. Functions accept a single vector or arrays of shape (..., 3).
"""

from __future__ import annotations

import numpy as np

# Tolerance under which a normal component counts as zero for the sign ties of the canonical form.
_TIE_EPS = 1e-12


def canonical_plane(normal, offset):
    """Unit normal and offset of the plane n . X + d = 0 in canonical sign.

    n_z < 0 wins; for n_z = 0 the sign making d > 0 (the normal faces the camera's side); for
    n_z = d = 0, n_x > 0, then n_y > 0. Returns (normal (..., 3), offset (...)) as float64.
    Raises ValueError for a zero normal.
    """
    normal = np.asarray(normal, dtype=np.float64)
    offset = np.asarray(offset, dtype=np.float64)
    length = np.linalg.norm(normal, axis=-1)
    if np.any(~np.isfinite(length)) or np.any(length < _TIE_EPS):
        raise ValueError("plane normal is zero or not finite")
    normal = normal / length[..., None]
    offset = offset / length
    # Components within the tie tolerance are exactly zero, so n_z <= 0 holds strictly.
    normal = np.where(np.abs(normal) <= _TIE_EPS, 0.0, normal)
    offset = np.where(np.abs(offset) <= _TIE_EPS, 0.0, offset)
    nx, ny, nz = normal[..., 0], normal[..., 1], normal[..., 2]
    zero_z = np.abs(nz) <= _TIE_EPS
    zero_d = np.abs(offset) <= _TIE_EPS
    zero_x = np.abs(nx) <= _TIE_EPS
    flip = np.where(
        ~zero_z,
        nz > 0,
        np.where(~zero_d, offset < 0, np.where(~zero_x, nx < 0, ny < 0)),
    )
    sign = np.where(flip, -1.0, 1.0)
    normal = normal * sign[..., None]
    offset = offset * sign
    # -0.0 would send atan2 to the other branch.
    return normal + 0.0, offset + 0.0


def angles_from_normal(normal):
    """(theta1, theta2) of a unit normal: theta1 = asin(n_y), theta2 = atan2(n_x, -n_z).

    The normal is used as given (canonicalise first for the paper's ranges). At the pole
    (n_x = n_z = 0) theta2 is 0 by definition.
    """
    normal = np.asarray(normal, dtype=np.float64)
    nx, ny, nz = (normal[..., i] + 0.0 for i in range(3))
    theta1 = np.arcsin(np.clip(ny, -1.0, 1.0))
    at_pole = (np.abs(nx) <= _TIE_EPS) & (np.abs(nz) <= _TIE_EPS)
    theta2 = np.where(at_pole, 0.0, np.arctan2(nx, -nz))
    return theta1 + 0.0, theta2 + 0.0


def normal_from_angles(theta1, theta2):
    """Unit normal (cos t1 sin t2, sin t1, -cos t1 cos t2); (0, 0) is (0, 0, -1)."""
    theta1 = np.asarray(theta1, dtype=np.float64)
    theta2 = np.asarray(theta2, dtype=np.float64)
    return np.stack(
        [np.cos(theta1) * np.sin(theta2), np.sin(theta1), -np.cos(theta1) * np.cos(theta2)],
        axis=-1,
    )


# ----------------------------------------------------------------------------- intrinsics


def intrinsics_from_fov(width: int, height: int, fov_x_deg: float) -> np.ndarray:
    """K of a Mitsuba perspective sensor with fov_axis x: fx = fy = W / (2 tan(fov_x/2))."""
    focal = width / (2.0 * np.tan(np.radians(fov_x_deg) / 2.0))
    return np.array(
        [[focal, 0.0, width / 2.0 - 0.5], [0.0, focal, height / 2.0 - 0.5], [0.0, 0.0, 1.0]]
    )


def scale_intrinsics(K, scale_x: float, scale_y: float) -> np.ndarray:
    """K after resizing the image by (scale_x, scale_y): pixel edges scale, centres sit at +0.5."""
    K = np.array(K, dtype=np.float64)
    K[0, 0] *= scale_x
    K[1, 1] *= scale_y
    K[0, 2] = (K[0, 2] + 0.5) * scale_x - 0.5
    K[1, 2] = (K[1, 2] + 0.5) * scale_y - 0.5
    return K


def flip_intrinsics(K, width: int, height: int, horizontal: bool) -> np.ndarray:
    """K after mirroring the image left-right (horizontal) or top-bottom: u' = W - 1 - u."""
    K = np.array(K, dtype=np.float64)
    if horizontal:
        K[0, 2] = width - 1 - K[0, 2]
    else:
        K[1, 2] = height - 1 - K[1, 2]
    return K


def flip_angles(theta1, theta2, horizontal: bool):
    """Plane angles after an image flip: horizontal negates theta2, vertical negates theta1."""
    theta1 = np.asarray(theta1, dtype=np.float64)
    theta2 = np.asarray(theta2, dtype=np.float64)
    if horizontal:
        return theta1 + 0.0, -theta2 + 0.0
    return -theta1 + 0.0, theta2 + 0.0


# ----------------------------------------------------------------------------- rays and depth


def pixel_rays(K, width: int, height: int) -> np.ndarray:
    """(H, W, 3) rays r = K^-1 [u, v, 1] through pixel centres (r_z = 1, so z-depth = scale)."""
    u, v = np.meshgrid(np.arange(width, dtype=np.float64), np.arange(height, dtype=np.float64))
    pixels = np.stack([u, v, np.ones_like(u)], axis=-1)
    return pixels @ np.linalg.inv(np.asarray(K, dtype=np.float64)).T


def depth_from_plane(normal, offset, rays) -> np.ndarray:
    """z-depth where rays r (…, 3) meet the plane (paper eq. 4 with eq. 2's sign): -d / (n . r).

    Non-finite where the ray is parallel to the plane; negative where it meets it behind.
    """
    denominator = np.asarray(rays, dtype=np.float64) @ np.asarray(normal, dtype=np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        return -np.asarray(offset, dtype=np.float64) / denominator


def project_points(K, points) -> np.ndarray:
    """Pixel coordinates (…, 2) of camera-frame points (…, 3)."""
    points = np.asarray(points, dtype=np.float64)
    projected = points @ np.asarray(K, dtype=np.float64).T
    return projected[..., :2] / projected[..., 2:3]


def fit_plane(points):
    """Canonical (normal, offset) of the plane through camera-frame points (N, 3), N >= 3.

    Paper eq. 3: least squares of P n_hat = -1, n = n_hat / |n_hat|, d = 1 / |n_hat|. That form
    cannot express a plane through the origin (d = 0) and is ill-conditioned near it, so when the
    points' centroid is closer to the origin than their spread, or the solve is degenerate, the
    total-least-squares SVD fit is used instead. Raises ValueError for fewer than 3 points or
    collinear points.
    """
    points = np.asarray(points, dtype=np.float64)
    if points.ndim != 2 or points.shape[1] != 3 or len(points) < 3:
        raise ValueError("fit_plane needs an (N, 3) array with N >= 3")
    centroid = points.mean(axis=0)
    centred = points - centroid
    _, singular, vh = np.linalg.svd(centred, full_matrices=False)
    scale = max(singular[0], 1e-300)
    if singular[1] <= 1e-9 * scale:
        raise ValueError("points are collinear: no unique plane")
    svd_normal = vh[2]
    svd_offset = -svd_normal @ centroid
    spread = singular[0] / np.sqrt(len(points))
    if abs(svd_offset) > 1e-3 * max(spread, 1e-12):
        n_hat, *_ = np.linalg.lstsq(points, -np.ones(len(points)), rcond=None)
        length = np.linalg.norm(n_hat)
        if np.isfinite(length) and length > 0:
            return canonical_plane(n_hat / length, 1.0 / length)
    return canonical_plane(svd_normal, svd_offset)


# ----------------------------------------------------------------------------- frames


def look_at_world_to_camera(origin, target, up) -> np.ndarray:
    """4x4 world-to-OpenCV-camera transform of Mitsuba's look_at(origin, target, up).

    Mitsuba's camera columns are left = normalize(up x dir), up' = dir x left, dir; the OpenCV
    rotation has rows [-left; -up'; dir] and t = -R @ origin.
    """
    origin = np.asarray(origin, dtype=np.float64)
    direction = np.asarray(target, dtype=np.float64) - origin
    direction /= np.linalg.norm(direction)
    left = np.cross(np.asarray(up, dtype=np.float64), direction)
    left /= np.linalg.norm(left)
    new_up = np.cross(direction, left)
    rotation = np.stack([-left, -new_up, direction])
    transform = np.eye(4)
    transform[:3, :3] = rotation
    transform[:3, 3] = -rotation @ origin
    return transform


def transform_points(transform, points) -> np.ndarray:
    """Apply a 4x4 rigid transform to points (…, 3)."""
    transform = np.asarray(transform, dtype=np.float64)
    return np.asarray(points, dtype=np.float64) @ transform[:3, :3].T + transform[:3, 3]


def transform_plane(transform, normal, offset):
    """Plane n . X + d = 0 after X' = R X + t: n' = R n, d' = d - n' . t (not canonicalised)."""
    transform = np.asarray(transform, dtype=np.float64)
    new_normal = np.asarray(normal, dtype=np.float64) @ transform[:3, :3].T
    return new_normal, np.asarray(offset, dtype=np.float64) - new_normal @ transform[:3, 3]


# ----------------------------------------------------------------------------- polygons


def clip_polygon(points, normal, offset) -> np.ndarray:
    """The part normal . p + offset >= 0 of a convex polygon (N, D), in any dimension D
    (Sutherland-Hodgman against one half-space): its vertices in order, (0, D) when none is left."""
    points = np.asarray(points, dtype=np.float64)
    normal = np.asarray(normal, dtype=np.float64)
    kept = []
    count = len(points)
    for i in range(count):
        a, b = points[i], points[(i + 1) % count]
        fa, fb = a @ normal + offset, b @ normal + offset
        if fa >= 0:
            kept.append(a)
        if (fa >= 0) != (fb >= 0):
            kept.append(a + (b - a) * (fa / (fa - fb)))
    return np.array(kept).reshape(-1, points.shape[1])
