"""`synthglass stats`: the dataset statistics of a run or a GS3D root (JSON, CSV and a figure)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from synthglass.formats.stats import write_stats

NAME = "stats"
HELP = ("dataset statistics of a run or a GS3D root: planes per image, glass depth range, pane kinds, "
        "day/night, indoor/outdoor (stats.json, per_image.csv, stats.png)")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("run", type=Path,
                        help="native run folder (renders/<family>) or GS3D root (train/, test/)")
    parser.add_argument("--out", type=Path, default=None, help="output folder (default: RUN/stats)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def run(args: argparse.Namespace) -> int:
    progress = None
    if not args.no_progress:
        from tqdm import tqdm

        def progress(items):
            return tqdm(items, desc="stats", unit="image", file=sys.stderr)

    summary = write_stats(args.run, args.out, progress=progress)
    out = args.out if args.out is not None else args.run / "stats"
    planes = summary["planes_per_image"]
    depth = summary["glass_depth_m"]
    shares = summary["lighting"]["shares"]
    night = f"{100 * shares.get('night', 0.0):.0f}% night" if set(shares) != {"unknown"} else "lighting unknown"
    depth_text = (f"glass depth {depth['min']:.2f}-{depth['max']:.2f} m" if depth["min"] is not None
                  else "no glass depth")
    print(f"{summary['images']} images ({summary['format']}): {planes['min']}-{planes['max']} planes "
          f"per image, {depth_text}, {night}; wrote {out}/stats.json, per_image.csv, stats.png")
    return 0
