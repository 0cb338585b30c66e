"""Plane formulas in torch: the single torch twin of `synthglass.geometry` (numpy).

Conventions (CONVENTIONS.md "Planes", "Depth"): OpenCV camera frame, a plane is n . X + d = 0
with |n| = 1, angles theta1 = asin(n_y), theta2 = atan2(n_x, -n_z), inverse
n = (cos t1 sin t2, sin t1, -cos t1 cos t2); pixel rays r = K^-1 [u, v, 1]^T with pixel centres at
integer (u, v), so r_z = 1 and the z-depth of a point t * r is t.

Everything here is differentiable and finite for every input: where the numpy reference returns
inf or nan (a ray parallel to the plane), these functions clamp, as documented per function.
"""

from __future__ import annotations

import torch


def normal_from_angles(theta1: torch.Tensor, theta2: torch.Tensor) -> torch.Tensor:
    """Unit normals (..., 3) from angles (...) in radians; (0, 0) is (0, 0, -1)."""
    cos1 = torch.cos(theta1)
    return torch.stack([cos1 * torch.sin(theta2), torch.sin(theta1), -cos1 * torch.cos(theta2)], -1)


def angles_from_normal(normal: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """(theta1, theta2) of unit normals (..., 3), as given (canonicalise the sign first).

    At the pole (n_x = n_z = 0) theta2 is 0, as atan2(0, 0) = 0 in torch.
    """
    theta1 = torch.asin(normal[..., 1].clamp(-1.0, 1.0))
    theta2 = torch.atan2(normal[..., 0], -normal[..., 2])
    return theta1, theta2


def plane_map_to_normal_offset(plane_map: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Per-pixel plane map (B, 3, H, W) of (theta1, theta2, d) -> normals (B, H, W, 3), d (B, H, W)."""
    normal = normal_from_angles(plane_map[:, 0], plane_map[:, 1])
    return normal, plane_map[:, 2]


def pixel_rays(K: torch.Tensor, height: int, width: int) -> torch.Tensor:
    """Rays (B, H, W, 3) r = K^-1 [u, v, 1]^T through pixel centres of an H x W image.

    K is (B, 3, 3) for the image as given; r_z = 1, so a point t * r has z-depth t. The rays
    have K's dtype (computed in float64).
    """
    dtype = K.dtype
    K = K.to(torch.float64)  # invert in double: fx ~ 1e3 makes float32 inverses lose digits
    u = torch.arange(width, dtype=torch.float64, device=K.device)
    v = torch.arange(height, dtype=torch.float64, device=K.device)
    grid_v, grid_u = torch.meshgrid(v, u, indexing="ij")
    pixels = torch.stack([grid_u, grid_v, torch.ones_like(grid_u)], dim=-1)  # (H, W, 3)
    return torch.einsum("bij,hwj->bhwi", torch.linalg.inv(K), pixels).to(dtype)


def ray_plane_depth(
    normal: torch.Tensor,
    offset: torch.Tensor,
    rays: torch.Tensor,
    min_cosine: float = 1e-6,
    max_depth: float = 1e3,
) -> torch.Tensor:
    """Ray parameter t = -d / (n . r) where rays (..., 3) meet planes (n (..., 3), d (...)).

    With r_z = 1 this is the z-depth (paper eq. 4 with eq. 2's sign). Finite for every input:
    |n . r| is raised to at least `min_cosine * |r|` (keeping its sign, 0 counting as positive),
    then t is clamped to [-max_depth, max_depth]. Negative t means the plane is met behind the
    camera. Gradients are zero where a clamp is active, never nan.
    """
    cosine = (normal * rays).sum(-1)
    floor = min_cosine * rays.norm(dim=-1)
    sign = torch.where(cosine < 0, -1.0, 1.0).to(cosine.dtype)
    safe_cosine = torch.where(cosine.abs() < floor, sign * floor, cosine)
    return (-offset / safe_cosine).clamp(-max_depth, max_depth)
