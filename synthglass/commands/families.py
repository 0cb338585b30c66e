"""`synthglass families`: the packaged scene families, and copies of them to edit."""

from __future__ import annotations

import argparse
from pathlib import Path

from synthglass import resources

NAME = "families"
HELP = "list the packaged scene families (--scene NAME); --copy DIR copies them to edit"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--copy", type=Path, default=None, metavar="DIR",
                        help="copy every family file into DIR (a copied mix finds its members beside it)")


def run(args: argparse.Namespace) -> int:
    return list_or_copy(resources.FAMILIES, args.copy, "--scene")


def list_or_copy(kind: str, copy: Path | None, option: str) -> int:
    """Print the packaged files of `kind`, one line each, or copy them into `copy`."""
    if copy is not None:
        copied = resources.copy_to(kind, copy)
        print(f"copied {len(copied)} files to {copy}; use one with {option} {copied[0]}")
        return 0
    folder = resources.folder(kind)
    rows = resources.describe(kind)
    width = max(len(name) for name, _ in rows)
    print(f"{folder} ({option} NAME; --copy DIR to edit copies):")
    for name, description in rows:
        shown = description if len(description) <= 90 else description[:87] + "..."
        print(f"  {name:<{width}}  {shown}")
    return 0
