"""A study's CSV files: results.csv (one line per cell and seed) and results_by_group.csv (one line
per finished cell and test group), from `rows.CellRow`s."""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path

from synthglass import atomic
from synthglass.study.rows import CellRow

CSV_FIELDS = ("cell_id", "group_id", "source", "real_fraction", "synthetic_size", "knob_off", "mix_ratio",
              "seed", "target", "status", "error", "train_steps", "train_seconds", "pretrain_seconds",
              "eval_seconds", "test_images", "checkpoint", "config")
"""results.csv's columns before the metrics; checkpoint and config are relative to the study
folder (`stored_paths.relative_path`)."""
GROUP_CSV_FIELDS = ("cell_id", "group_id", "source", "real_fraction", "synthetic_size", "knob_off",
                    "mix_ratio", "seed", "test_group", "images", "depth_images")
"""results_by_group.csv's columns before the metrics."""


def _text(value) -> str:
    if value is None:
        return ""
    if isinstance(value, float):
        return "nan" if math.isnan(value) else repr(value)
    return str(value)


def _cell_fields(row: CellRow) -> dict:
    """The fields that say which cell and seed a CSV line is about."""
    return {"cell_id": row.cell_id, "group_id": row.group_id, "source": row.source,
            "real_fraction": row.real_fraction, "synthetic_size": row.synthetic_size,
            "knob_off": row.knob_off, "mix_ratio": row.mix_ratio, "seed": row.seed}


def _write_csv_lines(path: Path, header: list[str], lines: list[list[str]]) -> None:
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(header)
    writer.writerows(lines)
    atomic.write_text(path, buffer.getvalue())


def write_csv(path: Path, rows: list[CellRow], metric_names: list[str], target: str) -> None:
    """results.csv: the fields of CSV_FIELDS, then every metric (empty unless finished)."""
    lines = []
    for row in rows:
        base = {**_cell_fields(row), "target": target, "status": row.status,
                "error": row.error.splitlines()[0] if row.error else "", **row.info}
        finished = row.status == "finished"
        lines.append([_text(base.get(name)) for name in CSV_FIELDS]
                     + [_text(row.metrics.get(name)) if finished else "" for name in metric_names])
    _write_csv_lines(path, list(CSV_FIELDS) + list(metric_names), lines)


def write_group_csv(path: Path, rows: list[CellRow], metric_names: list[str]) -> None:
    """results_by_group.csv: one row per finished cell and test group, every metric."""
    lines = []
    for row in rows:
        if row.status != "finished":
            continue
        for name, scores in sorted(row.test_groups.items()):
            base = {**_cell_fields(row), "test_group": name, "images": scores.get("images"),
                    "depth_images": scores.get("depth_images")}
            lines.append([_text(base[field]) for field in GROUP_CSV_FIELDS]
                         + [_text(scores.get(metric)) for metric in metric_names])
    _write_csv_lines(path, list(GROUP_CSV_FIELDS) + list(metric_names), lines)
