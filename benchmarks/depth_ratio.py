"""How far off in scale each checkpoint's glass depth is, for near and far panes.

    python benchmarks/depth_ratio.py CKPT[=LABEL] [CKPT[=LABEL] ...] --data ROOT [--split test]
                                     [--near 1.5] [--md table.md]

Per frame of the split (a GS3D root or a render run, read by the evaluation code at each
checkpoint's training size): the median, over the labelled glass pixels where the predicted plane
depth is finite and positive, of predicted / labelled depth. Then, per checkpoint, the median of
that ratio over all frames, over the frames whose median labelled glass depth is under `--near`
metres and over the others. Above 1 the model puts the glass too far. A mean Abs. Rel. is moved by
a few frames with large errors; this shows where the typical frame lies.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import torch

from synthglass.engine import loaders
from synthglass.engine import evaluate


def frame_ratios(checkpoint: Path, data: Path, split: str) -> list[tuple[float, float]]:
    """(median labelled glass depth, median predicted/labelled ratio) of each frame with glass depth."""
    model, payload = evaluate.load_model(checkpoint, torch.device("cpu"))
    width, height = evaluate.training_size(payload, checkpoint)
    kind = loaders.detect_kind(data)
    dataset, _ = loaders.evaluation_dataset(kind, data, split, width, height, 0.1, 0.1)
    frames = []
    for index in range(len(dataset)):
        item = loaders.collate([dataset[index]])
        with torch.no_grad():
            output = evaluate.float_outputs(model(item["image"]))
        predicted = evaluate.plane_depth(output["plane"], item["K"])[0].numpy()
        label = torch.where(item["depth_valid"], item["glass_depth"], 0.0)[0].numpy()
        usable = (label > 0) & np.isfinite(predicted) & (predicted > 0)
        if usable.any():
            frames.append((float(np.median(label[usable])),
                           float(np.median(predicted[usable] / label[usable]))))
    return frames


def _median(values: list[float]) -> str:
    return f"{np.median(values):.2f}" if values else "–"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("checkpoints", nargs="+", help="best.pt or last.pt files, each optionally =LABEL")
    parser.add_argument("--data", type=Path, required=True, help="a GS3D root or a render run folder")
    parser.add_argument("--split", default="test", choices=["train", "val", "test", "all"])
    parser.add_argument("--near", type=float, default=1.5, help="metres: frames nearer than this are near")
    parser.add_argument("--md", type=Path, default=None, help="also write the table here")
    args = parser.parse_args(argv)
    lines = [f"| checkpoint | all frames | near (< {args.near:g} m) | far |", "| --- | ---: | ---: | ---: |"]
    for text in args.checkpoints:
        path, _, label = text.partition("=")
        if not Path(path).is_file():
            print(f"{path}: checkpoint not found", file=sys.stderr)
            return 2
        frames = frame_ratios(Path(path), args.data, args.split)
        near = [ratio for depth, ratio in frames if depth < args.near]
        far = [ratio for depth, ratio in frames if depth >= args.near]
        lines.append(f"| {label or path} | {_median([r for _, r in frames])} ({len(frames)}) | "
                     f"{_median(near)} ({len(near)}) | {_median(far)} ({len(far)}) |")
    table = "\n".join(lines)
    print(table)
    if args.md is not None:
        args.md.write_text(table + "\n", encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
