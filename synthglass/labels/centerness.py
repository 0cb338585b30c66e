"""Centerness of glass instances (paper eq. 6), exact.

For the pixels p of one instance: C(p) = sqrt(d_min(p) / d_max(p)), with d_min and d_max the
shortest and longest Euclidean distances (in pixels, between pixel centres) from p to the
instance's contour: the instance pixels with a 4-neighbour outside the instance or outside the
image. C = 0 on the contour, outside the instance and where d_max = 0.

d_min is an exact Euclidean distance transform to the contour pixels. d_max is attained at a
vertex of the contour's convex hull (the squared distance is convex), so only the hull vertices
are visited. Both are square roots of exact integer squared distances, hence equal to the
brute-force definition to the last bit.
"""

from __future__ import annotations

import numpy as np


def contour(instance_mask) -> np.ndarray:
    """(H, W) bool: pixels of the mask with a 4-neighbour outside the mask or the image."""
    mask = np.asarray(instance_mask, dtype=bool)
    padded = np.pad(mask, 1, constant_values=False)
    interior = (
        mask & padded[:-2, 1:-1] & padded[2:, 1:-1] & padded[1:-1, :-2] & padded[1:-1, 2:]
    )
    return mask & ~interior


def _hull_vertices(points: np.ndarray) -> np.ndarray:
    """(V, 2) int64 vertices of the convex hull of integer points (N, 2), N >= 1 (monotone chain;
    collinear points dropped; one or two points for degenerate sets)."""
    # A hull vertex is the extreme of its row and of its column: drop everything else first.
    order = np.lexsort((points[:, 0], points[:, 1]))
    points = points[order]
    first_of_row = np.r_[True, points[1:, 1] != points[:-1, 1]]
    last_of_row = np.r_[points[1:, 1] != points[:-1, 1], True]
    points = points[first_of_row | last_of_row]
    order = np.lexsort((points[:, 1], points[:, 0]))
    points = points[order]
    first_of_column = np.r_[True, points[1:, 0] != points[:-1, 0]]
    last_of_column = np.r_[points[1:, 0] != points[:-1, 0], True]
    candidates = [tuple(p) for p in points[first_of_column | last_of_column].tolist()]
    if len(candidates) <= 2:
        return np.array(candidates, dtype=np.int64)

    def cross(o, a, b) -> int:
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    def chain(sequence) -> list:
        kept: list = []
        for p in sequence:
            while len(kept) >= 2 and cross(kept[-2], kept[-1], p) <= 0:
                kept.pop()
            kept.append(p)
        return kept

    # candidates are sorted by (x, y), as the monotone chain needs.
    lower, upper = chain(candidates), chain(reversed(candidates))
    return np.array(lower[:-1] + upper[:-1], dtype=np.int64)


def _centerness_of_mask(mask: np.ndarray) -> np.ndarray:
    """Centerness (float64, mask's shape) of one instance given as a bool mask."""
    result = np.zeros(mask.shape, dtype=np.float64)
    edge = contour(mask)
    inner = mask & ~edge
    if not inner.any():
        return result
    from scipy import ndimage  # deferred: about a second to import, and the CLI's parser loads labels

    # Distance to the nearest zero of ~edge, i.e. to the nearest contour pixel.
    d_min = ndimage.distance_transform_edt(~edge)[inner]
    edge_rows, edge_columns = np.nonzero(edge)
    hull = _hull_vertices(np.stack([edge_columns, edge_rows], axis=1).astype(np.int64))
    rows, columns = np.nonzero(inner)
    rows, columns = rows.astype(np.float64), columns.astype(np.float64)
    d_max_squared = np.zeros(len(rows))
    for x, y in hull.astype(np.float64):
        np.maximum(d_max_squared, (columns - x) ** 2 + (rows - y) ** 2, out=d_max_squared)
    result[inner] = np.sqrt(d_min / np.sqrt(d_max_squared))
    return result


def centerness(instance_mask) -> np.ndarray:
    """(H, W) float64 centerness of one instance given as an (H, W) bool mask."""
    mask = np.asarray(instance_mask, dtype=bool)
    result = np.zeros(mask.shape, dtype=np.float64)
    if not mask.any():
        return result
    # The contour lies inside the mask's bounding box, and so do all distances that matter;
    # a crop edge that is not an image edge borders non-instance pixels, just like padding.
    rows = np.flatnonzero(mask.any(axis=1))
    columns = np.flatnonzero(mask.any(axis=0))
    box = np.s_[rows[0] : rows[-1] + 1, columns[0] : columns[-1] + 1]
    result[box] = _centerness_of_mask(mask[box])
    return result


def centerness_map(instances) -> np.ndarray:
    """(H, W) float32 centerness of every instance of an (H, W) integer id map (0 = none)."""
    instances = np.asarray(instances)
    if not np.issubdtype(instances.dtype, np.integer):
        raise TypeError(f"instance ids must be integers, got {instances.dtype}")
    result = np.zeros(instances.shape, dtype=np.float64)
    if instances.size == 0 or instances.max() <= 0:
        return result.astype(np.float32)
    if instances.min() < 0:
        raise ValueError("instance ids must be >= 0")
    from scipy import ndimage  # deferred: about a second to import, and the CLI's parser loads labels

    for offset, box in enumerate(ndimage.find_objects(instances.astype(np.int64))):
        if box is None:
            continue
        mask = instances[box] == offset + 1
        result[box][mask] = _centerness_of_mask(mask)[mask]
    return result.astype(np.float32)
