"""`synthglass validate`: check every sample of a native run or a GS3D root."""

from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

from synthglass.errors import UserError
from synthglass.formats import validation

_NUMBER = re.compile(r"\d+(\.\d+)?(e[+-]?\d+)?")

NAME = "validate"
HELP = "check every sample of a native run or a GS3D root; exit 1 when any breaks the format"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("path", type=Path, help="native run folder or GS3D root (with train/, test/)")
    parser.add_argument("--depth-rtol", type=float, default=None,
                        help="relative tolerance of depth vs plane (default 1e-5 native, 1e-3 GS3D)")
    parser.add_argument("--depth-atol", type=float, default=None,
                        help="absolute tolerance of depth vs plane in metres "
                             "(default 1e-6 native, 1e-4 GS3D)")
    parser.add_argument("--show-notes", action="store_true",
                        help="list notes (allowed by the format, worth knowing) per sample, "
                             "not only their counts")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def run(args: argparse.Namespace) -> int:
    kind = validation.detect_kind(args.path)
    tolerances = validation.NATIVE_TOLERANCES if kind == "native" else validation.GS3D_TOLERANCES
    tolerances = validation.Tolerances(
        rtol=tolerances.rtol if args.depth_rtol is None else args.depth_rtol,
        atol=tolerances.atol if args.depth_atol is None else args.depth_atol,
    )
    if not (tolerances.rtol >= 0 and tolerances.atol >= 0):
        raise UserError("--depth-rtol and --depth-atol must be >= 0")
    progress = None
    if not args.no_progress:
        from tqdm import tqdm

        def progress(items):
            return tqdm(items, desc="validate", unit="sample", file=sys.stderr)

    report = validation.validate(args.path, tolerances, progress)
    shown = report.problems if args.show_notes else report.errors
    if shown:
        print(validation.format_table(shown))
        print()
    bad_samples = len({p.sample for p in report.errors})
    print(f"{kind} {args.path}: checked {report.checked} samples; depth vs plane within "
          f"{tolerances.rtol:g} z + {tolerances.atol:g} m; "
          f"{len(report.errors)} errors in {bad_samples} samples")
    if report.notes and not args.show_notes:
        # One line per kind of note: the message with its numbers replaced by N.
        kinds: dict[str, list[str]] = {}
        for note in report.notes:
            kinds.setdefault(f"{note.check}: {_NUMBER.sub('N', note.message)}", []).append(note.sample)
        for what, samples in sorted(kinds.items()):
            print(f"note: {what} ({len(samples)} samples, e.g. {samples[0]}; --show-notes lists them)")
    return 1 if report.errors else 0
