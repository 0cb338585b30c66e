"""How well a scene family covers the real dataset's variety, from labels alone (no rendering).

    python benchmarks/scene_coverage.py [--n 200] [--scene mix] [--seed 0] [--width 160 --height 128]
                                        [--csv per_image.csv]

Builds samples 0..n-1 of a run exactly as `synthglass render` does (`build_scene(config,
scene_rng(seed, i))`), computes their exact labels with `labels.compute_labels` at a small size
and counts per image what `synthglass stats` counts (synthglass/formats/stats.py): planes = distinct plane
ids among panes with visible pixels, the glass depth range over pixels with glass depth > 0,
lighting and environment. Prints a per-family table and the histogram of planes per image, next
to the real dataset's numbers (stats.PAPER_REFERENCE: 1-10 planes, 0.07-17.76 m, 21/50 night).

Planes per image depend a little on the image size (a plane seen by a few pixels at 630x504 may
get none at 160x128), so compare runs at the same size. `--csv` writes the per-image rows in the
columns of `synthglass stats`' per_image.csv (glass_pixels included), so that a real render run of
the same size and seed can be compared line by line.
"""

from __future__ import annotations

import argparse
import csv
import datetime
import os
import platform
import statistics
import time
from collections import Counter, defaultdict

import numpy as np

from synthglass import family_config, resources
from synthglass.formats.stats import CSV_COLUMNS, PAPER_REFERENCE
from synthglass.labels.compute import compute_labels
from synthglass.scene import build_scene, scene_rng

MAX_PLANES_SHOWN = 12


def image_record(scene, width: int, height: int) -> dict:
    """The per-image quantities of stats.native_image_stats, from labels computed in memory."""
    labels = compute_labels(scene, width, height)
    visible = [plane for plane in labels.planes if plane["pixels"] > 0]
    depth = labels.glass_depth[np.isfinite(labels.glass_depth) & (labels.glass_depth > 0)]
    return {
        "family": scene.family,
        "glass_pixels": int(np.count_nonzero(labels.instances)),
        "planes": len({plane["plane_id"] for plane in visible}),
        "panes": len(visible),
        "depth_min_m": float(depth.min()) if depth.size else None,
        "depth_max_m": float(depth.max()) if depth.size else None,
        "lighting": scene.lighting,
        "environment": scene.environment,
    }


def summary_row(name: str, records: list[dict], build_ms: list[float]) -> str:
    planes = [r["planes"] for r in records]
    count = len(records)
    with_depth = [r for r in records if r["depth_min_m"] is not None]
    low = min((r["depth_min_m"] for r in with_depth), default=float("nan"))
    high = max((r["depth_max_m"] for r in with_depth), default=float("nan"))
    night = sum(r["lighting"] == "night" for r in records) / count
    indoor = sum(r["environment"] == "indoor" for r in records) / count
    return (f"| {name} | {count} | {min(planes)}-{max(planes)} | {statistics.mean(planes):.2f} | "
            f"{100 * sum(p == 1 for p in planes) / count:.0f}% | "
            f"{100 * sum(2 <= p <= 3 for p in planes) / count:.0f}% | "
            f"{100 * sum(4 <= p <= 6 for p in planes) / count:.0f}% | "
            f"{100 * sum(7 <= p <= 10 for p in planes) / count:.0f}% | "
            f"{100 * sum(p > 10 for p in planes) / count:.0f}% | "
            f"{100 * sum(p == 0 for p in planes) / count:.0f}% | "
            f"{low:.2f}-{high:.2f} | {100 * night:.0f}% | {100 * indoor:.0f}% | "
            f"{statistics.median(build_ms):.0f} |")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--n", type=int, default=200, help="samples 0..n-1")
    parser.add_argument("--scene", default="mix", help="scene family: a YAML file or a packaged name (synthglass families)")
    parser.add_argument("--seed", type=int, default=0, help="run seed")
    parser.add_argument("--width", type=int, default=160)
    parser.add_argument("--height", type=int, default=128)
    parser.add_argument("--csv", default=None,
                        help="also write per-image rows (the columns of stats' per_image.csv)")
    args = parser.parse_args()
    if args.n < 1 or args.width < 1 or args.height < 1:
        parser.error("--n, --width and --height must be positive")
    scene_file = resources.scene_file(args.scene)
    config = family_config.load_family(scene_file)

    records, build_ms = [], defaultdict(list)
    load_at_start = os.getloadavg()[0]
    start = time.perf_counter()
    for index in range(args.n):
        begin = time.perf_counter()
        scene = build_scene(config, scene_rng(args.seed, index))
        build_ms[scene.family].append(1e3 * (time.perf_counter() - begin))
        records.append({"name": f"{index:06d}", **image_record(scene, args.width, args.height)})
    elapsed = time.perf_counter() - start

    print(f"# scene coverage: {scene_file} samples 0..{args.n - 1}, seed {args.seed}, labels at "
          f"{args.width}x{args.height}")
    now = datetime.datetime.now(datetime.timezone.utc)
    print(f"machine: {platform.machine()} {platform.processor() or ''}, {os.cpu_count()} cores, "
          f"python {platform.python_version()}; {now:%Y-%m-%d %H:%M} UTC; {elapsed:.1f} s; load average "
          f"{load_at_start:.1f} at the start, {os.getloadavg()[0]:.1f} at the end\n")
    print("| family | images | planes | mean | 1 | 2-3 | 4-6 | 7-10 | >10 | 0 | glass depth (m) | night "
          "| indoor | build (ms, median) |")
    print("| --- | ---: | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | --- | ---: | ---: | ---: |")
    by_family = defaultdict(list)
    for record in records:
        by_family[record["family"]].append(record)
    for family in sorted(by_family):
        print(summary_row(family, by_family[family], build_ms[family]))
    print(summary_row("**all**", records, [t for times in build_ms.values() for t in times]))

    histogram = Counter(r["planes"] for r in records)
    top = max(max(histogram), 10)
    print("\nplanes per image (all images):\n")
    print("| planes | " + " | ".join(str(k) for k in range(top + 1)) + " |")
    print("| --- |" + " ---: |" * (top + 1))
    print("| images | " + " | ".join(str(histogram.get(k, 0)) for k in range(top + 1)) + " |")
    spans = [r["depth_max_m"] - r["depth_min_m"] for r in records if r["depth_min_m"] is not None]
    print(f"\nper-image glass depth span: median {statistics.median(spans):.2f} m, max {max(spans):.2f} m")
    reference = PAPER_REFERENCE
    low, high = reference["glass_depth_m"]["min"], reference["glass_depth_m"]["max"]
    near = sum(r["depth_min_m"] is not None and r["depth_min_m"] < 2 * low for r in records)
    far = sum(r["depth_max_m"] is not None and r["depth_max_m"] > high for r in records)
    print(f"images with glass nearer than {2 * low:.2f} m: {near}; farther than {high} m: {far}")
    if args.csv:
        with open(args.csv, "w", newline="", encoding="utf-8") as handle:
            writer = csv.writer(handle, lineterminator="\n")
            writer.writerow(CSV_COLUMNS)
            for record in records:
                writer.writerow(["" if record[key] is None else record[key] for key in CSV_COLUMNS])
    planes = reference["planes_per_image"]
    print(f"real dataset (paper): planes {planes['min']}-{planes['max']}, glass depth {low}-{high} m, "
          f"night {100 * reference['night_share_of_scenes']:.0f}% of scenes")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
