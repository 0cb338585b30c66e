"""`synthglass configs`: the packaged training and study configs, and copies of them to edit."""

from __future__ import annotations

import argparse
from pathlib import Path

from synthglass import resources
from synthglass.commands.families import list_or_copy

NAME = "configs"
HELP = "list the packaged training and study configs (--config NAME); --copy DIR copies them to edit"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--copy", type=Path, default=None, metavar="DIR",
                        help="copy every config into DIR (a copied study finds its base_train beside it)")


def run(args: argparse.Namespace) -> int:
    return list_or_copy(resources.CONFIGS, args.copy, "--config")
