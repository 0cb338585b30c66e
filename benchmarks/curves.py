"""Validation curves of training runs beside the trivial baselines of their validation split.

    python benchmarks/curves.py RUN[=LABEL] [RUN[=LABEL] ...] --out curves.png [--metrics iou,abs_rel]
                               [--md table.md]

Every run must have trained on the same single data source (a render run or a GS3D root) with the
same split settings; the baselines (everything glass, everything background, a constant glass
depth equal to the training split's median: `synthglass.study.baselines`) are measured on that
source's validation split at the first run's training size, by the evaluation code of the study.
Draws validation metric against training images seen (`synthglass.study.plots`), and writes a
markdown table of each run's best validation row (by its select_metric) and of the baselines.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import torch
import yaml

from synthglass.study import baselines
from synthglass.study import plots


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+", help="training run folders, each optionally =LABEL")
    parser.add_argument("--out", type=Path, required=True, help="PNG of the curves")
    parser.add_argument("--md", type=Path, default=None, help="markdown table of the best rows and baselines")
    parser.add_argument("--metrics", default="iou,abs_rel")
    parser.add_argument("--title", default="validation curves")
    args = parser.parse_args(argv)
    metrics = args.metrics.split(",")
    runs = []
    for text in args.runs:
        folder, _, label = text.partition("=")
        config = yaml.safe_load((Path(folder) / "config.yaml").read_text(encoding="utf-8"))
        runs.append((Path(folder), label or Path(folder).name, config))
    data = runs[0][2]["data"]
    root = Path(data["sources"][0]["root"])
    size = (data["width"], data["height"], data["val_fraction"], data["native_test_fraction"])
    for folder, _, config in runs[1:]:
        other = config["data"]
        if (Path(other["sources"][0]["root"]), other["val_fraction"], other["native_test_fraction"]) != (
                root, size[2], size[3]):
            print(f"{folder}: trained on another source or split than {runs[0][0]}", file=sys.stderr)
            return 2
    width, height, val_fraction, test_fraction = size
    median = baselines.median_glass_depth(root, width, height, val_fraction, test_fraction)
    levels = {}
    for name, predictor in (("everything glass", baselines.ConstantPredictor(True)),
                            ("everything background", baselines.ConstantPredictor(False)),
                            (f"median depth {median:.2f} m", baselines.ConstantPredictor(True, median))):
        result = baselines.evaluate_predictor(predictor, root, width, height, 8, val_fraction, torch.device("cpu"),
                                              split="val", test_fraction=test_fraction)
        levels[name] = result["metrics"]
        images = result["test_images"]
    curves = {label: plots.validation_curve(folder / "val.csv", config["data"]["batch_size"])
              for folder, label, config in runs}
    plots.plot_learning_curves(args.out, curves, metrics, args.title, levels)
    lines = [f"Validation split of {root}: {images} images at {width} x {height}.", "",
             "| run | best after (images) | " + " | ".join(metrics) + " |",
             "| --- | ---: | " + " | ".join("---:" for _ in metrics) + " |"]
    for folder, label, config in runs:
        select = config["train"]["select_metric"].removeprefix("val/")
        lower = config["train"]["select_mode"] == "min"
        points = [(images, values) for images, values in curves[label] if not math.isnan(values.get(select, math.nan))]
        images_seen, best = (min if lower else max)(points, key=lambda point: point[1][select])
        lines.append(f"| {label} | {images_seen} | " + " | ".join(f"{best.get(m, math.nan):.3f}" for m in metrics) + " |")
    for name, values in levels.items():
        lines.append(f"| baseline: {name} | – | " + " | ".join(f"{values.get(m, math.nan):.3f}" for m in metrics) + " |")
    table = "\n".join(lines) + "\n"
    print(table)
    if args.md is not None:
        args.md.write_text(table, encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
