"""Centerness against the brute-force definition (CONVENTIONS, Centerness)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from synthglass.labels.centerness import centerness, centerness_map, contour


def brute_force_centerness(mask: np.ndarray) -> np.ndarray:
    """The definition, literally: loops over instance pixels and contour pixels."""
    height, width = mask.shape

    def inside(row: int, column: int) -> bool:
        return 0 <= row < height and 0 <= column < width and bool(mask[row, column])

    edge = [
        (row, column)
        for row in range(height)
        for column in range(width)
        if mask[row, column]
        and not all(
            inside(row + dr, column + dc) for dr, dc in ((1, 0), (-1, 0), (0, 1), (0, -1))
        )
    ]
    edge_set = set(edge)
    result = np.zeros(mask.shape)
    for row in range(height):
        for column in range(width):
            if not mask[row, column] or (row, column) in edge_set:
                continue
            distances = [math.hypot(row - r, column - c) for r, c in edge]
            d_min, d_max = min(distances), max(distances)
            result[row, column] = math.sqrt(d_min / d_max) if d_max > 0 else 0.0
    return result


def random_blobs(rng: np.random.Generator, height: int, width: int) -> np.ndarray:
    """A mask of a few random discs, rectangles and lines (several components, border contact)."""
    mask = np.zeros((height, width), dtype=bool)
    rows, columns = np.mgrid[:height, :width]
    for _ in range(rng.integers(1, 4)):
        kind = rng.integers(0, 3)
        r0, c0 = rng.integers(-2, height + 2), rng.integers(-2, width + 2)
        if kind == 0:
            radius = rng.uniform(0.5, max(height, width) / 2)
            mask |= (rows - r0) ** 2 + (columns - c0) ** 2 <= radius**2
        elif kind == 1:
            r1, c1 = r0 + rng.integers(1, height + 1), c0 + rng.integers(1, width + 1)
            mask[max(r0, 0) : r1, max(c0, 0) : c1] = True
        else:
            mask[np.clip(r0, 0, height - 1), :] |= columns[0] < rng.integers(1, width + 1)
    return mask


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), height=st.integers(1, 18), width=st.integers(1, 22))
def test_centerness_equals_brute_force_on_random_masks(seed, height, width):
    mask = random_blobs(np.random.default_rng(seed), height, width)
    expected = brute_force_centerness(mask)
    np.testing.assert_allclose(centerness(mask), expected, rtol=0, atol=1e-12)


@pytest.mark.parametrize(
    "mask",
    [
        np.ones((1, 1), bool),
        np.ones((1, 9), bool),
        np.ones((7, 1), bool),
        np.ones((2, 5), bool),
        np.eye(6, dtype=bool),
        np.zeros((4, 4), bool),
        np.pad(np.ones((3, 3), bool), 2),
        np.ones((5, 8), bool),  # the whole image
    ],
    ids=["pixel", "row", "column", "two-rows", "diagonal", "empty", "3x3", "full-image"],
)
def test_centerness_degenerate_masks(mask):
    np.testing.assert_allclose(centerness(mask), brute_force_centerness(mask), rtol=0, atol=1e-12)


def test_centerness_of_3x3_square_by_hand():
    # Only the centre is interior: d_min = 1 (edge midpoints), d_max = sqrt(2) (corners).
    mask = np.pad(np.ones((3, 3), bool), 1)
    result = centerness(mask)
    assert result[2, 2] == pytest.approx(math.sqrt(1 / math.sqrt(2)), abs=1e-15)
    result[2, 2] = 0
    assert not result.any()


def test_lines_and_single_pixels_are_all_contour():
    mask = np.zeros((6, 7), bool)
    mask[1, 1:6] = True
    mask[4, 3] = True
    assert np.array_equal(contour(mask), mask)
    assert not centerness(mask).any()


def test_image_border_is_contour():
    mask = np.ones((4, 5), bool)
    edge = contour(mask)
    assert edge[0].all() and edge[-1].all() and edge[:, 0].all() and edge[:, -1].all()
    assert not edge[1:-1, 1:-1].any()


def test_centerness_map_treats_instances_separately():
    rng = np.random.default_rng(7)
    instances = np.zeros((20, 24), dtype=np.uint16)
    instances[2:12, 1:10] = 3  # touches instance 1 along a shared edge
    instances[12:19, 4:20] = 1
    instances[0:6, 15:24] = 5  # touches the image border; id 2 and 4 absent
    instances[rng.random(instances.shape) < 0.05] = 0  # holes make extra contour
    result = centerness_map(instances)
    assert result.dtype == np.float32
    expected = np.zeros(instances.shape)
    for pane_id in (1, 3, 5):
        expected += brute_force_centerness(instances == pane_id)
    np.testing.assert_allclose(result, expected.astype(np.float32), rtol=0, atol=0)
    assert result[instances == 0].max() == 0
    assert result.max() > 0.5


def test_centerness_map_of_no_glass_is_zero():
    assert not centerness_map(np.zeros((5, 6), np.uint16)).any()
