"""`synthglass export`: write a native run in another dataset layout (the real dataset's: gs3d)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from synthglass.errors import UserError
from synthglass.formats.export_gs3d import export_run
from synthglass.formats.webdataset import export_webdataset


def _progress(args: argparse.Namespace, unit: str):
    """A tqdm wrapper for an iterable, or None with --no-progress."""
    if args.no_progress:
        return None
    from tqdm import tqdm

    return lambda items: tqdm(items, desc="export", unit=unit, file=sys.stderr)


def _export_gs3d(args: argparse.Namespace) -> int:
    progress = _progress(args, "frame")
    summary = export_run(args.run, args.out, test_fraction=args.test_fraction, skip_bad=args.skip_bad,
                         progress=progress, frames_per_sequence=args.frames_per_sequence)
    written = {split: len(indices) for split, indices in summary.written.items()}
    kept = sum(len(indices) for indices in summary.kept.values())
    print(f"exported {written['train']} train and {written['test']} test frames to {args.out}"
          + (f"; kept {kept} already exported" if kept else ""))
    if summary.renumbered:
        print(f"{len(summary.renumbered)} frame(s) had plane ids above 155 and were renumbered")
    if summary.skipped:
        print(f"skipped {len(summary.skipped)} bad sample(s):", file=sys.stderr)
        for index, message in sorted(summary.skipped.items()):
            print(f"  {index:06d}: {message}", file=sys.stderr)
        return 1
    return 0


def _export_webdataset(args: argparse.Namespace) -> int:
    if args.frames_per_sequence is not None:
        raise UserError("--frames-per-sequence applies to --to gs3d only (webdataset has no sequences)")
    if args.samples_per_shard < 1:
        raise UserError(f"--samples-per-shard must be at least 1, got {args.samples_per_shard}")
    shards = export_webdataset(args.run, args.out, samples_per_shard=args.samples_per_shard,
                               progress=_progress(args, "shard"))
    print(f"exported {args.run} to {len(shards)} tar shard(s) in {args.out}")
    return 0


def _frames_per_sequence(text: str) -> int:
    """argparse type of --frames-per-sequence: a whole number >= 1 (one-line error otherwise)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a whole number >= 1, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be a whole number >= 1, got {value}")
    return value


EXPORTERS = {"gs3d": _export_gs3d, "webdataset": _export_webdataset}

NAME = "export"
HELP = "export a native run in another layout (gs3d: the real dataset's; webdataset: tar shards)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("run", type=Path, help="native run folder (renders/<family>)")
    parser.add_argument("--to", required=True, choices=sorted(EXPORTERS), help="target layout")
    parser.add_argument("--out", type=Path, required=True,
                        help="output folder: new, empty, or an earlier export of the same run "
                             "(then completed)")
    parser.add_argument("--test-fraction", type=float, default=0.1,
                        help="fraction of frames, chosen by a hash of the index, put in test/ (default 0.1)")
    parser.add_argument("--frames-per-sequence", type=_frames_per_sequence, default=None, metavar="N",
                        help="gs3d: group consecutive frames of each split and scene family into "
                             "sequences of N frames (default: one sequence per family)")
    parser.add_argument("--samples-per-shard", type=int, default=1000,
                        help="webdataset: samples per tar shard (default 1000)")
    parser.add_argument("--skip-bad", action="store_true",
                        help="skip unreadable samples (listed, exit status 1) instead of stopping "
                             "at the first")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def run(args: argparse.Namespace) -> int:
    return EXPORTERS[args.to](args)
