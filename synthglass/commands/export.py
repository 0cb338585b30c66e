"""`synthglass export`: write a native run in another dataset layout (the real dataset's: gs3d)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def _export_gs3d(args: argparse.Namespace) -> int:
    from synthglass.formats.export_gs3d import export_run

    progress = None
    if not args.no_progress:
        from tqdm import tqdm

        def progress(items):
            return tqdm(items, desc="export", unit="frame", file=sys.stderr)

    summary = export_run(args.run, args.out, test_fraction=args.test_fraction, skip_bad=args.skip_bad,
                         progress=progress)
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


# A later layout (e.g. webdataset) adds an entry here.
EXPORTERS = {"gs3d": _export_gs3d}

NAME = "export"
HELP = "export a native run in another dataset layout (gs3d: the real dataset's layout)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("run", type=Path, help="native run folder (renders/<family>)")
    parser.add_argument("--to", required=True, choices=sorted(EXPORTERS), help="target layout")
    parser.add_argument("--out", type=Path, required=True,
                        help="output folder: new, empty, or an earlier export of the same run "
                             "(then completed)")
    parser.add_argument("--test-fraction", type=float, default=0.1,
                        help="fraction of frames, chosen by a hash of the index, put in test/ (default 0.1)")
    parser.add_argument("--skip-bad", action="store_true",
                        help="skip unreadable samples (listed, exit status 1) instead of stopping "
                             "at the first")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def run(args: argparse.Namespace) -> int:
    return EXPORTERS[args.to](args)
