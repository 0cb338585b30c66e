"""Paths as a study's records store them (results.csv's checkpoint and config columns, a cell's
metrics.json): relative to the study folder (the `--out` folder), with forward slashes, so that
the records hold no path of one machine and a study folder moved or copied elsewhere still
resolves them. Whatever reads a stored path back joins it to the study folder (`study_path`).
"""

from __future__ import annotations

import os
from pathlib import Path, PurePath


def relative_path(path: Path | str, study: Path | str) -> str:
    """`path` relative to the study folder `study`, with forward slashes: `cells/<id>/cell.json`.

    A path outside the study folder (a `cache` folder elsewhere) is relative too, by
    `os.path.relpath` (`../shared-cache/pretrain/<id>/train/best.pt`): it resolves wherever the
    study folder and that folder keep their places relative to each other. Only where there is
    no relative path (another drive, on Windows) it stays absolute. Neither path needs to exist;
    symbolic links are not followed."""
    absolute, base = os.path.abspath(path), os.path.abspath(study)
    try:
        return PurePath(os.path.relpath(absolute, base)).as_posix()
    except ValueError:  # no common root: another drive
        return PurePath(absolute).as_posix()


def study_path(stored: str, study: Path | str) -> Path:
    """The path to open for a path `relative_path` stored: joined to the study folder. An
    absolute one (written before records held relative paths) is taken as it is."""
    return Path(study) / stored
