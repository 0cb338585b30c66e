"""`synthglass eval`: every segmentation and depth metric of a checkpoint on a dataset split."""

from __future__ import annotations

import argparse
import math
import warnings
from pathlib import Path

from synthglass.errors import UserError

NAME = "eval"
HELP = ("evaluate a checkpoint on a render run or GS3D root: all metrics, overall, per family/sequence "
        "and per image")
FEW_IMAGES = 10
"""Below this many images a mean metric is an anecdote, not a result: eval warns."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--ckpt", type=Path, required=True, help="checkpoint written by synthglass train (best.pt, last.pt)")
    parser.add_argument("--data", type=Path, required=True, help="a render run folder or a GS3D root")
    parser.add_argument("--split", default="test", choices=["test", "val", "train", "all"],
                        help="split to evaluate (default test: GS3D test/, or a run's held-out test indices)")
    parser.add_argument("--out", type=Path, default=None, help="report JSON (default: print only)")
    parser.add_argument("--batch-size", type=int, default=2, help="images per forward pass (default 2)")
    parser.add_argument("--workers", type=int, default=0, help="data loading processes (default 0)")
    parser.add_argument("--device", default="auto", choices=["auto", "cpu", "cuda"])
    parser.add_argument("--threads", type=int, default=None, help="torch CPU threads (default all cores)")


def run(args: argparse.Namespace) -> int:
    import torch

    from synthglass.engine import evaluate  # deferred: loads torch

    if args.batch_size < 1 or args.workers < 0:
        raise UserError("--batch-size must be >= 1 and --workers >= 0")
    if args.threads is not None:
        if args.threads < 1:
            raise UserError(f"--threads must be >= 1, got {args.threads}")
        torch.set_num_threads(args.threads)
    report = evaluate.evaluate_checkpoint(args.ckpt, args.data, args.split, args.batch_size, args.workers, args.device)
    overall = report["overall"]
    parts = [f"{'depth_' if section == 'depth' and key == 'mae' else ''}{key} {value:.4f}"
             for section in ("segmentation", "depth")
             for key, value in overall.get(section, {}).items() if not math.isnan(value)]
    images = overall["images"]
    counted = f"{images} image{'s' if images != 1 else ''}"
    print(f"{report['split']} split of {args.data}: {counted}; " + ", ".join(parts))
    if images < FEW_IMAGES:
        warnings.warn(f"these metrics rest on {counted} only: too few to compare models or report "
                      f"(evaluate at least {FEW_IMAGES})", stacklevel=1)
    if args.out is not None:
        evaluate.write_report(report, args.out)
        print(f"wrote {args.out}")
    return 0
