"""Hand-made samples with exact labels, for tests and benchmarks (no renderer needed; kept out
of the package, which never uses them).

Each pane is an image-space rectangle of pixels lying on a plane in the camera frame; its depth
is that plane's exact z-depth (geometry.depth_from_plane), its corners the rectangle's corner
pixels back-projected onto the plane. Panes can share a plane (coplanar panes).
"""

from __future__ import annotations

import numpy as np

from synthglass import geometry
from synthglass.formats.native import FORMAT


def _rectangle_centerness(height: int, width: int, top: int, left: int, bottom: int,
                          right: int) -> np.ndarray:
    """sqrt(d_min / d_max) inside a pixel rectangle (its border pixels are the contour)."""
    v, u = np.mgrid[top:bottom, left:right].astype(np.float64)
    d_min = np.minimum.reduce([v - top, bottom - 1 - v, u - left, right - 1 - u])
    corners = [(top, left), (top, right - 1), (bottom - 1, left), (bottom - 1, right - 1)]
    d_max = np.max([np.hypot(v - cv, u - cu) for cv, cu in corners], axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        inner = np.where(d_max > 0, np.sqrt(d_min / np.maximum(d_max, 1e-12)), 0.0)
    centerness = np.zeros((height, width))
    centerness[top:bottom, left:right] = inner
    return centerness


def random_plane(rng: np.random.Generator, max_tilt_rad: float = 0.6) -> tuple[np.ndarray, float]:
    """A canonical plane facing the camera within `max_tilt_rad`, 1.5 to 6 m away."""
    theta1, theta2 = rng.uniform(-max_tilt_rad, max_tilt_rad, size=2)
    normal = geometry.normal_from_angles(theta1, theta2)
    return normal, float(rng.uniform(1.5, 6.0))  # n_z < 0 and d > 0: the plane is in front


def example_sample(
    rng: np.random.Generator,
    width: int = 80,
    height: int = 64,
    n_panes: int = 3,
    fov_x_deg: float = 54.0,
    index: int = 0,
    scene: str = "example",
) -> dict:
    """Keyword arguments of `native.write_sample` for a sample of `n_panes` rectangles.

    Pane k occupies a random rectangle of its own column band (panes never overlap); panes 1
    and 2 share plane id 1 when n_panes >= 3, so coplanar panes are exercised.
    """
    K = geometry.intrinsics_from_fov(width, height, fov_x_deg)
    rays = geometry.pixel_rays(K, width, height)
    instances = np.zeros((height, width), dtype=np.uint16)
    glass_depth = np.zeros((height, width))
    centerness = np.zeros((height, width))
    # The scene behind the glass: a wall facing the camera, 8 m away, slightly tilted.
    wall_normal, _ = geometry.canonical_plane([0.05, -0.03, -1.0], 0.0)
    scene_depth = geometry.depth_from_plane(wall_normal, 8.0, rays)

    planes_by_id: dict[int, tuple[np.ndarray, float]] = {}
    planes = []
    band = width // max(n_panes, 1)
    for pane_id in range(1, n_panes + 1):
        plane_id = 1 if (n_panes >= 3 and pane_id <= 2) else len(planes_by_id) + 1
        if plane_id not in planes_by_id:
            planes_by_id[plane_id] = random_plane(rng)
        normal, offset = planes_by_id[plane_id]
        left = (pane_id - 1) * band + int(rng.integers(0, max(band // 4, 1)))
        right = min(pane_id * band - int(rng.integers(0, max(band // 4, 1))), width)
        top = int(rng.integers(0, height // 4))
        bottom = height - int(rng.integers(0, height // 4))
        instances[top:bottom, left:right] = pane_id
        inside = (slice(top, bottom), slice(left, right))
        glass_depth[inside] = geometry.depth_from_plane(normal, offset, rays[inside])
        centerness += _rectangle_centerness(height, width, top, left, bottom, right)
        corner_pixels = np.array(
            [[left, top], [right - 1, top], [right - 1, bottom - 1], [left, bottom - 1]], dtype=np.float64
        )
        corner_rays = np.concatenate([corner_pixels, np.ones((4, 1))], axis=1) @ np.linalg.inv(K).T
        corners = corner_rays * geometry.depth_from_plane(normal, offset, corner_rays)[:, None]
        theta1, theta2 = geometry.angles_from_normal(normal)
        planes.append(
            {
                "id": pane_id,
                "plane_id": plane_id,
                "kind": "window",
                "normal": normal.tolist(),
                "d": offset,
                "theta": [float(theta1), float(theta2)],
                "corners": corners.tolist(),
                "pixels": int((instances == pane_id).sum()),
            }
        )
    scene_depth = np.maximum(scene_depth, glass_depth + 0.5)
    rgb = rng.integers(0, 256, size=(height, width, 3), dtype=np.uint8)
    rgb[instances > 0] //= 2
    world_to_camera = np.eye(4)
    camera = {"K": K, "width": width, "height": height, "world_to_camera": world_to_camera,
              "fov_x_deg": fov_x_deg}
    meta = {
        "format": FORMAT,
        "index": index,
        "seed": int(rng.integers(0, 2**31)),
        "scene": scene,
        "config_sha256": "0" * 64,
        "render": {"spp": 4, "variant": "none", "width": width, "height": height},
        "lighting": "day",
        "versions": {"synthglass": "0.1.0"},
    }
    return {
        "rgb": rgb,
        "instances": instances,
        "glass_depth": glass_depth.astype(np.float32),
        "scene_depth": scene_depth.astype(np.float32),
        "centerness": centerness.astype(np.float32),
        "planes": planes,
        "camera": camera,
        "meta": meta,
    }
