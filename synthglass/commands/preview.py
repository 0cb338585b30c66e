"""`synthglass preview`: a contact sheet of a run's first samples, to check a dataset by eye."""

from __future__ import annotations

import argparse
from pathlib import Path

from synthglass import atomic, viz
from synthglass.errors import UserError
from synthglass.formats import native

NAME = "preview"
HELP = "write a contact sheet (RGB, glass overlay, glass depth, centerness) of a run's first samples"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("run", type=Path, help="a run folder written by synthglass render")
    parser.add_argument("--out", type=Path, default=None, help="PNG file (default: RUN/preview.png)")
    parser.add_argument("--count", type=int, default=8, help="number of samples (default 8)")
    parser.add_argument("--width", type=int, default=240, help="tile width in pixels (default 240)")


def run(args: argparse.Namespace) -> int:
    if not args.run.is_dir():
        raise UserError(f"{args.run} is not a run folder")
    if args.count < 1:
        raise UserError(f"--count must be at least 1, got {args.count}")
    finished = native.list_samples(args.run)
    indices = finished[: args.count]
    if not indices:
        raise UserError(f"{args.run} holds no finished samples")
    out = args.out if args.out is not None else args.run / "preview.png"
    if out.suffix.lower() != ".png":
        raise UserError(f"--out must be a .png file, got {out}")
    samples = [native.read_sample(args.run / f"{index:06d}") for index in indices]
    depth_max = max([float(s.glass_depth.max()) for s in samples] + [1.0])
    rows, labels = [], []
    for index, sample in zip(indices, samples):
        rows.append(viz.sample_row(sample.rgb, sample.instances, sample.glass_depth, sample.centerness, depth_max))
        panes = len([p for p in sample.planes if p["pixels"] > 0])
        planes = len({p["plane_id"] for p in sample.planes if p["pixels"] > 0})
        labels.append(f"#{index}  {sample.meta.get('scene', '?')}  {sample.meta.get('lighting', '')}"
                      f"  panes {panes}  planes {planes}")
    titles = ["RGB", "glass panes", f"glass depth 0-{depth_max:.1f} m", "centerness"]
    sheet = viz.contact_sheet(rows, labels, titles, tile_width=args.width)
    out.parent.mkdir(parents=True, exist_ok=True)
    with atomic.replacing(out, suffix=".tmp.png") as temporary:
        sheet.save(temporary)
    shown = (f"showing {len(samples)} of {len(finished)} samples; --count N to change"
             if len(samples) < len(finished) else f"{len(samples)} sample{'s' if len(samples) != 1 else ''}")
    print(f"wrote {out} ({shown})")
    return 0
