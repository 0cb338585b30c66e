"""Time the exact labels (pixel-centre ray cast, planes, centerness) of one image.

    python benchmarks/labels.py [--width 630] [--height 504] [--repeats 5] [--seed 0]

Builds a furnished room of about 200 rectangles with hand-placed random content (no scene
builder involved, so the number measures the labeller alone) and prints the median time of
`compute_labels` and of its two costly parts, with the machine it ran on.
"""

from __future__ import annotations

import argparse
import platform
import statistics
import time

import numpy as np

from synthglass import geometry
from synthglass.labels.centerness import centerness_map
from synthglass.labels.compute import compute_labels
from synthglass.scene.raycast import RectSet, cast_pixel_rays
from synthglass.scene.types import Box, Camera, Material, Pane, Rect, Scene, Surface

X, Y, Z = np.eye(3)


def yaw(angle: float) -> np.ndarray:
    """Rotation about the vertical axis (columns = local axes in world)."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def benchmark_scene(rng: np.random.Generator) -> Scene:
    """A 10 x 3 x 8 m room: shell, 10 furniture boxes, 10 panes (4 slabs), frames on every other
    pane, stickers."""
    width, height, depth = 10.0, 3.0, 8.0
    shell = [
        Rect([0, 0, 0], X, -Z, width / 2, depth / 2),  # floor
        Rect([0, height, 0], X, Z, width / 2, depth / 2),  # ceiling
        Rect([0, height / 2, depth / 2], X, Y, width / 2, height / 2),
        Rect([0, height / 2, -depth / 2], -X, Y, width / 2, height / 2),
        Rect([width / 2, height / 2, 0], Z, Y, depth / 2, height / 2),
        Rect([-width / 2, height / 2, 0], -Z, Y, depth / 2, height / 2),
    ]
    surfaces = [Surface(f"shell_{i}", rect, Material()) for i, rect in enumerate(shell)]
    for i in range(10):
        half = rng.uniform([0.2, 0.2, 0.2], [0.8, 0.6, 0.8])
        center = np.array([rng.uniform(-4, 4), half[1], rng.uniform(-3.5, 3.5)])
        box = Box(center, yaw(rng.uniform(0, np.pi)), half)
        surfaces.append(Surface(f"box_{i}", box, Material(), "furniture"))
    panes = []
    for i in range(10):
        angle = rng.uniform(-0.6, 0.6)
        rotation = yaw(angle)
        center = np.array([rng.uniform(-4, 4), rng.uniform(1.0, 2.0), rng.uniform(0.5, 3.5)])
        half_u, half_v = rng.uniform(0.3, 0.9), rng.uniform(0.3, 0.9)
        rect = Rect(center, rotation[:, 0], rotation[:, 1], half_u, half_v)
        thickness = 0.012 if i % 3 == 0 else 0.0
        panes.append(Pane(i + 1, "window", rect, thickness=thickness))
        if i % 2 == 1:
            continue
        # A frame: four thin bars around the pane, and a sticker 1 mm in front of the glass.
        for sign in (-1, 1):
            side_u = center + sign * (half_u + 0.02) * rotation[:, 0]
            side_v = center + sign * (half_v + 0.02) * rotation[:, 1]
            for name, bar in (("u", Box(side_u, rotation, [0.02, half_v + 0.04, 0.03])),
                              ("v", Box(side_v, rotation, [half_u, 0.02, 0.03]))):
                surfaces.append(Surface(f"frame_{i}_{sign}_{name}", bar, Material(), "frame"))
        # The camera looks along +z and the panes' normals point roughly along +z.
        in_front = center - (thickness / 2 + 0.001) * rotation[:, 2]
        sticker = Rect(in_front, rotation[:, 0], rotation[:, 1], 0.05, 0.05)
        surfaces.append(Surface(f"sticker_{i}", sticker, Material(), "decal"))
    camera = Camera(origin=[0.0, 1.5, -3.5], target=[rng.uniform(-1, 1), 1.4, 4.0], up=Y, fov_x_deg=54.0)
    return Scene("benchmark", camera, panes, surfaces, [])


def rect_count(scene: Scene) -> int:
    shapes = [s.shape for s in scene.surfaces] + [p.box() if p.thickness > 0 else p.rect for p in scene.panes]
    return len(RectSet.from_shapes(shapes))


def median_seconds(function, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        function()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--width", type=int, default=630)
    parser.add_argument("--height", type=int, default=504)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()

    scene = benchmark_scene(np.random.default_rng(args.seed))
    labels = compute_labels(scene, args.width, args.height)  # warm-up, and for the statistics
    world_to_camera = scene.camera.world_to_camera()
    K = geometry.intrinsics_from_fov(args.width, args.height, scene.camera.fov_x_deg)
    opaque = RectSet.from_shapes([s.shape for s in scene.surfaces]).transformed(world_to_camera)

    total = median_seconds(lambda: compute_labels(scene, args.width, args.height), args.repeats)
    cast = median_seconds(lambda: cast_pixel_rays(opaque, K, args.width, args.height), args.repeats)
    centerness = median_seconds(lambda: centerness_map(labels.instances), args.repeats)
    visible = sum(1 for p in labels.planes if p["pixels"] > 0)
    glass_fraction = float((labels.instances > 0).mean())

    print(f"machine: {platform.processor() or platform.machine()}, {platform.system()}, "
          f"python {platform.python_version()}, numpy {np.__version__}")
    print(f"image {args.width}x{args.height}, {rect_count(scene)} rects, {len(scene.panes)} panes "
          f"({visible} visible, {glass_fraction:.1%} of pixels glass), median of {args.repeats}")
    print(f"compute_labels          {total * 1e3:8.1f} ms")
    print(f"  opaque ray cast       {cast * 1e3:8.1f} ms")
    print(f"  centerness            {centerness * 1e3:8.1f} ms")


if __name__ == "__main__":
    main()
