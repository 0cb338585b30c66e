"""The training sample: one dict with the same keys, shapes and meaning from either source.

| key | shape, dtype | meaning |
| --- | --- | --- |
| `image` | (3, H, W) float32 | RGB; in [0, 1] until `transforms.Normalize`, then ImageNet-normalised |
| `glass_mask` | (H, W) float32 | 1 on glass, 0 elsewhere |
| `plane_id` | (H, W) int64 | plane id (the training instances, CONVENTIONS), 0 = no glass |
| `plane_map` | (3, H, W) float32 | theta1, theta2 (radians), d (metres) per pixel, 0 off glass |
| `glass_depth` | (H, W) float32 | glass z-depth in metres, 0 = no label |
| `centerness` | (H, W) float32 | centerness C in [0, 1] |
| `K` | (3, 3) float32 | intrinsics of the image as given |
| `valid` | (H, W) bool | pixels that carry labels (all pixels of an image; False only where padded) |
| `depth_valid` | (H, W) bool | glass pixels with a depth label (glass_depth > 0) |
| `source` | str | "native" or "gs3d" (or the name given to a mixture's source) |
| `name` | str | "native/<index:06d>" or "<split>/<sequence>/<frame>" |
| `skipped` | int | 1 when the requested sample was bad and this one stands in for it (skip_bad) |
"""

from __future__ import annotations

import numpy as np
import torch

from synthglass import geometry

IMAGENET_MEAN = (0.485, 0.456, 0.406)
IMAGENET_STD = (0.229, 0.224, 0.225)
LABEL_KEYS = ("glass_mask", "plane_id", "plane_map", "glass_depth", "centerness", "valid", "depth_valid")


def plane_map(plane_ids: np.ndarray, planes: dict[int, tuple[np.ndarray, float]]) -> np.ndarray:
    """(3, H, W) float32 theta1, theta2, d of each pixel's plane (0 where plane id is 0).

    planes: plane id -> (unit canonical normal, d). Every nonzero id must have a plane.
    """
    top = int(plane_ids.max(initial=0))
    table = np.zeros((3, top + 1), dtype=np.float32)  # channel x plane id: the lookup gives (3, H, W)
    for plane_id, (normal, offset) in planes.items():
        if 0 < plane_id <= top:
            theta1, theta2 = geometry.angles_from_normal(normal)
            table[:, plane_id] = (theta1, theta2, offset)
    return table[:, plane_ids]


def planes_of_native(sample) -> dict[int, tuple[np.ndarray, float]]:
    """plane id -> (normal, d) of a NativeSample, from the first pane of each plane id."""
    planes: dict[int, tuple[np.ndarray, float]] = {}
    for pane in sample.planes:
        normal = np.asarray(pane["normal"], dtype=np.float64)
        planes.setdefault(int(pane["plane_id"]), (normal, float(pane["d"])))
    return planes


def make_sample(
    *,
    rgb: np.ndarray,
    plane_ids: np.ndarray,
    planes: dict[int, tuple[np.ndarray, float]],
    glass_depth: np.ndarray,
    centerness: np.ndarray,
    K: np.ndarray,
    source: str,
    name: str,
) -> dict:
    """The schema's dict (torch tensors, image in [0, 1]) from stored arrays: rgb (H, W, 3) uint8,
    plane_ids (H, W) ints, glass_depth and centerness (H, W), K (3, 3)."""
    plane_ids = np.asarray(plane_ids, dtype=np.int64)
    glass_depth = np.asarray(glass_depth, dtype=np.float32)
    glass = plane_ids > 0
    return {
        "image": torch.from_numpy(np.ascontiguousarray(rgb.transpose(2, 0, 1))).float().div_(255.0),
        "glass_mask": torch.from_numpy(glass.astype(np.float32)),
        "plane_id": torch.from_numpy(plane_ids),
        "plane_map": torch.from_numpy(plane_map(plane_ids, planes)),
        # As stored (the reference loader does not mask it either); depth_valid says what to trust.
        "glass_depth": torch.from_numpy(glass_depth.copy()),
        "centerness": torch.from_numpy(np.asarray(centerness, dtype=np.float32).copy()),
        "K": torch.from_numpy(np.asarray(K, dtype=np.float32).copy()),
        "valid": torch.ones(plane_ids.shape, dtype=torch.bool),
        "depth_valid": torch.from_numpy(glass & (glass_depth > 0) & np.isfinite(glass_depth)),
        "source": source,
        "name": name,
        "skipped": 0,
    }


def sample_from_native(sample, source: str = "native") -> dict:
    """Schema dict of a formats.native.NativeSample."""
    return make_sample(
        rgb=sample.rgb,
        plane_ids=sample.plane_ids(),
        planes=planes_of_native(sample),
        glass_depth=sample.glass_depth,
        centerness=sample.centerness,
        K=sample.K,
        source=source,
        name=f"native/{sample.folder.name}",
    )


def sample_from_gs3d(frame, source: str = "gs3d") -> dict:
    """Schema dict of a formats.gs3d.GS3DFrame."""
    return make_sample(
        rgb=frame.image,
        plane_ids=frame.plane_ids,
        planes=frame.planes,
        glass_depth=frame.glass_depth,
        centerness=frame.centerness,
        K=frame.K,
        source=source,
        name=frame.name,
    )
