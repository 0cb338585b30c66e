"""Exact labels of a Scene: one ray through each pixel centre plus the panes' analytic planes.

CONVENTIONS (Depth, Instances and masks, Centerness, Planes) in short:
- A pixel is glass pane k when the first surface its centre ray hits is pane k's geometry as the
  renderer has it: the sheet, or any of a slab's six faces (its thin edges included). An opaque
  Surface or an area light in front of the pane (a decal 1 mm in front, a frame, a lamp) makes the
  pixel not glass. An exact tie between glass and an opaque surface goes to the opaque surface.
- A pane's plane is that of its labelled face (`Pane.labelled_face`: the sheet, or a slab's
  camera-facing face). glass_depth: -d / (n . r) of that camera-frame plane, 0 off glass. A slab
  hit on another face where that plane lies farther along the ray from the hit than the slab's
  thickness (a grazing view of an edge; or the plane is behind the camera, or parallel to the
  ray) is glass with depth 0: no depth label.
- scene_depth: z-depth of the first opaque surface or area light with every pane removed, 0
  where the ray escapes.
- Rays start at the camera centre: there is no near clip.

Which panes are listed in `planes`: every pane of the scene, in pane id order, with
id = Pane.id (the scene's panes must be numbered 1..N) and `pixels` = its visible pixel count,
which may be 0 for a pane outside the view or hidden. Plane ids 1..P go to the distinct planes of
those panes in pane id order (`scene.visibility.plane_indices` from the camera centre, the one
coplanarity rule of the project), so the pane -> plane map depends on the scene and the camera's
position alone, not on visibility.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from synthglass import geometry
from synthglass.labels.centerness import centerness_map
from synthglass.scene.raycast import RectSet, cast_pixel_rays
from synthglass.scene.types import AreaLight, Pane, Scene
from synthglass.scene.visibility import pane_shapes, plane_indices


LABEL_RULE = 2
"""Version of what the labels mean, recorded in every render run's config and study pool's
identity, so that samples labelled by an older rule are never resumed into or reused:
1 = the rule before 2026-12-16 (slabs and area lights labelled unlike what the render shows);
2 = the rule above (labels equal what the render shows: docs/CONVENTIONS.md, BENCHMARKS.md
"Labels against Mitsuba's own first hits")."""


@dataclass(eq=False)
class Labels:
    """Per-pixel labels (H, W) and per-pane planes of one image.

    instances: uint16 pane id, 0 = not glass.  plane_ids: uint16 plane id, 0 = not glass.
    glass_depth, scene_depth: float32 z-depth in metres (0 = no label).  centerness: float32 per pane.
    planes: planes.json entries (JSON-ready Python values), one per pane in id order.
    K: (3, 3) float64 intrinsics of the image.  world_to_camera: (4, 4) float64.
    """

    instances: np.ndarray
    plane_ids: np.ndarray
    glass_depth: np.ndarray
    scene_depth: np.ndarray
    centerness: np.ndarray
    planes: list[dict]
    K: np.ndarray
    world_to_camera: np.ndarray


def _check_pane_ids(panes: list[Pane]) -> None:
    ids = sorted(p.id for p in panes)
    if ids != list(range(1, len(panes) + 1)):
        raise ValueError(f"pane ids must be 1..{len(panes)} (each once), got {ids}")
    if len(panes) > np.iinfo(np.uint16).max:
        raise ValueError(f"at most {np.iinfo(np.uint16).max} panes fit a uint16 label image")


def _pane_rects(panes: list[Pane], camera_origin) -> tuple[RectSet, np.ndarray]:
    """World-frame rects of all panes (primitive = index in `panes`) and, per rect, whether it is
    its pane's labelled face. A sheet is one rect; a slab is its box's six faces."""
    rects = RectSet.from_shapes(pane_shapes(panes))
    labelled = np.zeros(len(rects), dtype=bool)
    for index, pane in enumerate(panes):
        own = np.flatnonzero(rects.primitive == index)
        if pane.thickness == 0:
            labelled[own] = True
            continue
        # The labelled face is the box's +z or -z face (faces 4, 5): the one on the camera's side.
        face_center = pane.labelled_face(camera_origin).center
        caps = own[4:6]
        labelled[caps[np.argmin(np.linalg.norm(rects.centers[caps] - face_center, axis=1))]] = True
    return rects, labelled


def _pane_plane(pane: Pane, camera_origin, world_to_camera: np.ndarray):
    """Canonical camera-frame plane (normal (3,), d) and (4, 3) camera-frame corners of the
    pane's labelled face."""
    face = pane.labelled_face(camera_origin)
    normal, offset = geometry.transform_plane(world_to_camera, face.normal, -face.normal @ face.center)
    normal, offset = geometry.canonical_plane(normal, offset)
    return normal, float(offset), geometry.transform_points(world_to_camera, face.corners())


def _floats(values) -> list[float]:
    """JSON-ready Python floats (-0.0 written as 0.0)."""
    return [float(x) + 0.0 for x in np.asarray(values, dtype=np.float64).ravel()]


def compute_labels(scene: Scene, width: int, height: int) -> Labels:
    """All exact labels of `scene` seen by its camera at width x height pixels."""
    if width <= 0 or height <= 0:
        raise ValueError(f"image size must be positive, got {width}x{height}")
    panes = sorted(scene.panes, key=lambda p: p.id)
    _check_pane_ids(panes)
    if any(p.thickness < 0 for p in panes):
        raise ValueError("pane thickness must be >= 0")
    origin = scene.camera.origin
    world_to_camera = scene.camera.world_to_camera()
    K = scene.camera.intrinsics(width, height)

    # Area lights are rectangles in the rendered scene too: they hide what lies behind them.
    lamps = [light.rect for light in scene.lights if isinstance(light, AreaLight)]
    opaque = RectSet.from_shapes([s.shape for s in scene.surfaces] + lamps).transformed(world_to_camera)
    glass_rects, labelled = _pane_rects(panes, origin)
    opaque_hits = cast_pixel_rays(opaque, K, width, height)
    glass_hits = cast_pixel_rays(glass_rects.transformed(world_to_camera), K, width, height)

    rays = geometry.pixel_rays(K, width, height)
    is_glass = glass_hits.hit & (glass_hits.t < opaque_hits.t)
    # Index -1 (no hit) picks the appended entry: pane id 0.
    pane_ids = np.array([p.id for p in panes] + [0], dtype=np.uint16)
    instances = np.where(is_glass, pane_ids[glass_hits.primitive], 0).astype(np.uint16)

    escaped = ~np.isfinite(opaque_hits.t)
    scene_depth = np.where(escaped, 0.0, opaque_hits.t * rays[..., 2])

    pane_planes = [_pane_plane(p, origin, world_to_camera) for p in panes]
    plane_of_pane = (plane_indices(panes, origin) + 1).tolist()
    pixel_counts = np.bincount(instances.ravel(), minlength=len(panes) + 1)

    glass_pixels = np.nonzero(instances)
    glass_ids = instances[glass_pixels]
    glass_rays = rays[glass_pixels]
    hit_depth = glass_hits.t[glass_pixels]
    on_labelled_face = np.append(labelled, False)[glass_hits.rect[glass_pixels]]
    depth_on_glass = np.zeros(len(glass_ids))
    plane_ids = np.zeros((height, width), dtype=np.uint16)
    plane_ids[glass_pixels] = np.array([0] + plane_of_pane, dtype=np.uint16)[glass_ids]
    planes = []
    for pane, (normal, offset, corners), plane_id in zip(panes, pane_planes, plane_of_pane):
        own = glass_ids == pane.id
        depth = geometry.depth_from_plane(normal, offset, glass_rays[own])
        # Ray parameter t is z-depth (r_z = 1): the plane lies |dz| |r| metres along the ray from the hit.
        gap = np.abs(depth - hit_depth[own]) * np.linalg.norm(glass_rays[own], axis=1)
        with np.errstate(invalid="ignore"):
            labelled_depth = on_labelled_face[own] | ((depth > 0) & (gap <= pane.thickness))
        depth_on_glass[own] = np.where(labelled_depth, depth, 0.0)
        theta1, theta2 = geometry.angles_from_normal(normal)
        planes.append(
            {
                "id": int(pane.id),
                "plane_id": int(plane_id),
                "kind": str(pane.kind),
                "normal": _floats(normal),
                "d": float(offset) + 0.0,
                "theta": _floats([theta1, theta2]),
                "corners": [_floats(corner) for corner in corners],
                "pixels": int(pixel_counts[pane.id]),
            }
        )

    glass_depth = np.zeros((height, width), dtype=np.float32)
    glass_depth[glass_pixels] = depth_on_glass
    return Labels(
        instances=instances,
        plane_ids=plane_ids,
        glass_depth=glass_depth,
        scene_depth=scene_depth.astype(np.float32),
        centerness=centerness_map(instances),
        planes=planes,
        K=K,
        world_to_camera=world_to_camera,
    )
