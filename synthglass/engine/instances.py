"""Glass instances and their planes from a predicted probability map and per-pixel plane map.

Method (numpy and scipy, no torch):
1. Glass = probability >= 0.5. Connected components of glass (8-neighbourhood); components with
   fewer than max(`min_pixels`, `min_area_fraction` x H x W) pixels are kept as glass but form
   no instance.
2. Inside a component, pixels are clustered by their predicted plane (n, d): a seed is the pixel
   whose plane agrees with the most others (agreement: normals within `angle_tol_deg` and
   offsets within `offset_tol_m + offset_tol_rel |d|`, counted on a fixed subsample); its
   cluster is every remaining pixel that agrees with the seed, re-centred once on the cluster's
   median plane. Clusters of at least `min_pixels` become instances; the rest of the component
   is taken again until no such cluster remains. (Two panes of one connected region at different
   angles become two instances; coplanar panes of one region stay one, as plane ids do.)
3. Each instance's plane is fitted robustly to its pixels' 3D points (pixel ray x predicted
   z-depth): RANSAC over three-point planes (inliers within `inlier_tol_rel` x z + 1 cm of the
   plane, a seeded generator, fixed iterations), then a least-squares refit on the inliers
   (`geometry.fit_plane`, canonical sign).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from synthglass import geometry

METHOD = ("connected components (8-neighbourhood) of probability >= 0.5, greedy clustering of the "
          "per-pixel predicted planes within each component, RANSAC plane fit to the back-projected "
          "pixels of each cluster with a least-squares refit on the inliers")


@dataclass(frozen=True)
class InstanceSettings:
    """Thresholds of the instance extraction (see the module docstring)."""

    threshold: float = 0.5
    min_pixels: int = 50
    min_area_fraction: float = 0.0005
    """An instance needs max(min_pixels, min_area_fraction x H x W) pixels."""
    angle_tol_deg: float = 10.0
    offset_tol_m: float = 0.10
    offset_tol_rel: float = 0.05
    inlier_tol_rel: float = 0.02
    ransac_iterations: int = 64
    max_points: int = 4000
    seed: int = 0


@dataclass
class GlassInstances:
    """instances (H, W) int32 instance id (0: not glass or in no instance); glass (H, W) bool;
    depth (H, W) float32 z-depth in metres from each instance's fitted plane, from the per-pixel
    plane on glass outside instances, 0 elsewhere; planes: one dict per instance."""

    instances: np.ndarray
    glass: np.ndarray
    depth: np.ndarray
    planes: list[dict]


def per_pixel_depth(plane_map: np.ndarray, rays: np.ndarray) -> np.ndarray:
    """z-depth (H, W) of each pixel's own predicted plane; nan where not finite or not positive.

    plane_map (3, H, W) (theta1, theta2, d); rays (H, W, 3) from geometry.pixel_rays."""
    normal = geometry.normal_from_angles(plane_map[0], plane_map[1])
    cosine = np.sum(normal * rays, axis=-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        depth = -plane_map[2] / cosine
    return np.where(np.isfinite(depth) & (depth > 0), depth, np.nan)


def _agreement(normals_a, offsets_a, normals_b, offsets_b, settings: InstanceSettings) -> np.ndarray:
    """(len(a), len(b)) bool: planes within the angle and offset tolerances."""
    cos_tol = np.cos(np.radians(settings.angle_tol_deg))
    same_normal = normals_a @ normals_b.T >= cos_tol
    tolerance = settings.offset_tol_m + settings.offset_tol_rel * np.abs(offsets_a)[:, None]
    return same_normal & (np.abs(offsets_a[:, None] - offsets_b[None, :]) <= tolerance)


def _clusters(normals: np.ndarray, offsets: np.ndarray, settings: InstanceSettings,
              rng: np.random.Generator) -> list[np.ndarray]:
    """Index arrays of the plane clusters among N pixels (normals (N, 3), offsets (N,))."""
    remaining = np.arange(len(offsets))
    clusters = []
    while len(remaining) >= settings.min_pixels:
        sample = remaining if len(remaining) <= 512 else rng.choice(remaining, 512, replace=False)
        votes = _agreement(normals[sample], offsets[sample], normals[sample], offsets[sample], settings).sum(1)
        seed = sample[int(np.argmax(votes))]
        members = remaining[_agreement(normals[[seed]], offsets[[seed]], normals[remaining],
                                       offsets[remaining], settings)[0]]
        # Re-centre on the members' median plane: a seed at a cluster's edge would cut it.
        centre_normal = np.median(normals[members], axis=0)
        centre_normal /= max(np.linalg.norm(centre_normal), 1e-12)
        centre_offset = np.median(offsets[members])
        members = remaining[_agreement(centre_normal[None], np.array([centre_offset]), normals[remaining],
                                       offsets[remaining], settings)[0]]
        if len(members) < settings.min_pixels:
            break
        clusters.append(members)
        remaining = np.setdiff1d(remaining, members, assume_unique=True)
    return clusters


def robust_plane(points: np.ndarray, settings: InstanceSettings, rng: np.random.Generator):
    """(normal, d, inlier_fraction) of points (N, 3), N >= 3, by RANSAC then a least-squares
    refit on the inliers; None when no plane can be fitted (collinear points)."""
    if len(points) > settings.max_points:
        points = points[rng.choice(len(points), settings.max_points, replace=False)]
    tolerance = settings.inlier_tol_rel * points[:, 2] + 0.01
    best = None
    for _ in range(settings.ransac_iterations):
        triple = points[rng.choice(len(points), 3, replace=False)]
        normal = np.cross(triple[1] - triple[0], triple[2] - triple[0])
        length = np.linalg.norm(normal)
        if length < 1e-12:
            continue
        normal /= length
        inliers = np.abs(points @ normal - normal @ triple[0]) <= tolerance
        if best is None or inliers.sum() > best.sum():
            best = inliers
    if best is None or best.sum() < 3:
        best = np.ones(len(points), dtype=bool)
    try:
        normal, offset = geometry.fit_plane(points[best])
    except ValueError:
        return None
    return normal, float(offset), float(best.mean())


def extract_instances(probability: np.ndarray, plane_map: np.ndarray, K: np.ndarray,
                      settings: InstanceSettings = InstanceSettings()) -> GlassInstances:
    """Instances, depth and plane dicts from probability (H, W) in [0, 1], plane_map (3, H, W)
    and the intrinsics K (3, 3) of that H x W image."""
    height, width = probability.shape
    settings = dataclasses.replace(
        settings, min_pixels=max(settings.min_pixels, math.ceil(settings.min_area_fraction * height * width)))
    rng = np.random.default_rng(settings.seed)
    glass = probability >= settings.threshold
    rays = geometry.pixel_rays(K, width, height)
    pixel_depth = per_pixel_depth(plane_map, rays)
    normals_map = geometry.normal_from_angles(plane_map[0], plane_map[1])
    from scipy import ndimage  # deferred: about a second to import, and the CLI's parser loads this module

    components, count = ndimage.label(glass, structure=np.ones((3, 3), dtype=int))
    instances = np.zeros((height, width), dtype=np.int32)
    depth = np.where(glass & np.isfinite(pixel_depth), pixel_depth, 0.0)
    planes: list[dict] = []
    for component in range(1, count + 1):
        v, u = np.nonzero(components == component)
        if len(v) < settings.min_pixels:
            continue
        for members in _clusters(normals_map[v, u], plane_map[2, v, u], settings, rng):
            mv, mu = v[members], u[members]
            finite = np.isfinite(pixel_depth[mv, mu])
            points = rays[mv[finite], mu[finite]] * pixel_depth[mv[finite], mu[finite], None]
            fit = robust_plane(points, settings, rng) if len(points) >= 3 else None
            if fit is None:
                continue
            normal, offset, inlier_fraction = fit
            instance_id = len(planes) + 1
            instances[mv, mu] = instance_id
            plane_depth = geometry.depth_from_plane(normal, offset, rays[mv, mu])
            depth[mv, mu] = np.where(np.isfinite(plane_depth) & (plane_depth > 0), plane_depth, 0.0)
            theta1, theta2 = geometry.angles_from_normal(normal)
            planes.append({
                "id": instance_id,
                "component": component,
                "pixels": int(len(mv)),
                "normal": [float(x) for x in normal],
                "d": offset,
                "theta": [float(theta1), float(theta2)],
                "inlier_fraction": inlier_fraction,
                "bbox": [int(mu.min()), int(mv.min()), int(mu.max()), int(mv.max())],
                "median_depth": float(np.median(depth[mv, mu])),
            })
    return GlassInstances(instances=instances, glass=glass, depth=depth.astype(np.float32), planes=planes)
