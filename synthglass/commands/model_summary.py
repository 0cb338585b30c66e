"""`synthglass model-summary`: parameter counts of a MonoGlass3D variant, by part."""

from __future__ import annotations

import argparse
import json

from synthglass.errors import UserError

NAME = "model-summary"
HELP = "print the parameter counts of a MonoGlass3D variant by part (backbone, fusion, attention, heads)"

_PAPER_TOTALS_M = {"full": 52.43, "seg-only": 34.0}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--variant", default="full",
        help="full (the paper's model), seg-only (plane layers disabled) or tiny (tests); default full",
    )
    parser.add_argument("--json", action="store_true", help="print one JSON object instead of a table")


def run(args) -> int:
    # deferred: loads torch and timm, only when the command runs, not when the CLI lists commands
    from synthglass.model.network import VARIANTS, MonoGlass3D

    if args.variant not in VARIANTS:
        raise UserError(f"unknown --variant {args.variant!r}; choose one of {', '.join(VARIANTS)}")
    model = MonoGlass3D(VARIANTS[args.variant]())  # random weights: only the shapes matter here
    counts = model.parameter_counts()
    if args.json:
        result = {"variant": args.variant, "total_params": counts["total"]}
        result.update({f"{part}_params": count for part, count in counts.items() if part != "total"})
        if args.variant in _PAPER_TOTALS_M:
            result["paper_total_params_millions"] = _PAPER_TOTALS_M[args.variant]
        print(json.dumps(result, indent=2))
        return 0
    print(f"MonoGlass3D {args.variant}")
    print("| part | parameters | millions |")
    print("| --- | ---: | ---: |")
    for part, count in counts.items():
        print(f"| {part} | {count:,} | {count / 1e6:.2f}M |")
    if args.variant in _PAPER_TOTALS_M:
        print(f"paper: {_PAPER_TOTALS_M[args.variant]:.2f}M in total")
    return 0
