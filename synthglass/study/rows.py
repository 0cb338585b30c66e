"""One cell and seed as a study's outputs show it (`CellRow`), read from the cell's folder
(`read_cell_outcome`) or from a line of results.csv and its results_by_group.csv lines
(`row_from_csv`, `add_group_scores`: what a row file keeps of cells whose folders are gone).

Everything that writes or aggregates the outputs (`results_csv`, `aggregate`, `results_md`,
`plots`) works on these plain rows, so it is tested with made-up metrics.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

from synthglass.study.stored_paths import relative_path, study_path


@dataclass
class CellRow:
    """One cell (one seed) as the outputs show it; metrics empty unless status is finished."""

    cell_id: str
    group_id: str
    source: str
    seed: int
    real_fraction: float | None = None
    synthetic_size: int | None = None
    knob_off: str | None = None
    mix_ratio: float | None = None
    status: str = "pending"
    """finished, failed or pending (not run yet)."""
    error: str = ""
    metrics: dict[str, float] = field(default_factory=dict)
    info: dict = field(default_factory=dict)
    """train_steps, train_seconds, pretrain_seconds, eval_seconds, test_images, checkpoint, config
    (the two paths relative to the study folder, `stored_paths.relative_path`)."""
    test_groups: dict[str, dict[str, float]] = field(default_factory=dict)
    """Per test group of the eval report (a GS3D sequence, a render family): the flat metrics, and
    "images" and "depth_images" (how many images each kind of metric is a mean over)."""
    pretraining: str | None = None
    """The id of the pretraining job the cell starts from or, without a run of its own, is (None:
    no pretraining): cells of one group that share it differ only in what follows it."""
    own_run: bool = True
    """Whether the cell trains a run of its own (from scratch or fine-tuning its pretraining);
    False for a pretraining evaluated as it is, and for the baselines."""


def flat_metrics(overall: dict) -> dict[str, float]:
    """The eval report's overall metrics as flat names (engine.evaluate.METRIC_NAMES); nan where
    the report holds null or no depth section."""
    from synthglass.engine.evaluate import DEPTH_NAMES, SEGMENTATION_NAMES  # deferred: loads torch

    flat = {}
    for section, names in (("segmentation", SEGMENTATION_NAMES), ("depth", DEPTH_NAMES)):
        values = overall.get(section) or {}
        for key, name in names.items():
            value = values.get(key)
            flat[name] = math.nan if value is None else float(value)
    return flat


def read_cell_outcome(row: CellRow, folder: Path, study: Path) -> CellRow:
    """Fill `row` from the cell's folder in the study folder `study`: finished (metrics.json: the
    metrics, timings, checkpoint, per-test-group scores), failed (error.txt: its first line) or
    left pending. The config column is the folder's cell.json."""
    row.info["config"] = relative_path(folder / "cell.json", study)
    if (folder / "metrics.json").is_file():
        record = json.loads((folder / "metrics.json").read_text(encoding="utf-8"))
        row.status, row.metrics = "finished", record["metrics"]
        checkpoint = record.get("checkpoint")
        if checkpoint is not None:  # an absolute path of an older record becomes relative too
            checkpoint = relative_path(study_path(checkpoint, study), study)
        row.info.update(record.get("info", {}), checkpoint=checkpoint)
        row.test_groups = {name: {**flat_metrics(scores), "images": scores["images"],
                                  "depth_images": scores.get("depth_images", 0)}
                           for name, scores in record.get("eval", {}).get("groups", {}).items()}
    elif (folder / "error.txt").is_file():
        row.status = "failed"
        row.error = (folder / "error.txt").read_text(encoding="utf-8").splitlines()[0]
    return row


INT_INFO = ("train_steps", "test_images")
"""results.csv's info columns that hold whole numbers (the other timings are seconds)."""
FLOAT_INFO = ("train_seconds", "pretrain_seconds", "eval_seconds")
PATH_INFO = ("checkpoint", "config")


def _number(text: str, kind):
    return None if text == "" else kind(text)


def row_from_csv(line: dict[str, str], metric_names: list[str]) -> CellRow:
    """The CellRow a results.csv line (a `csv.DictReader` dict) was written from: its fields,
    outcome, timings, paths (as stored: relative to the study folder) and metrics, with the values
    results_csv writes back to the same text. What results.csv does not hold (the pretraining
    job, `own_run`, the per-test-group scores) is left at its default: the caller knows it from
    the config (`outputs.cell_rows`) and the results_by_group.csv lines (`add_group_scores`)."""
    info = {name: _number(line.get(name, ""), int) for name in INT_INFO}
    info.update({name: _number(line.get(name, ""), float) for name in FLOAT_INFO})
    info.update({name: line.get(name) or None for name in PATH_INFO})
    status = line["status"]
    metrics = ({name: float(line[name]) for name in metric_names if line.get(name, "") != ""}
               if status == "finished" else {})
    return CellRow(cell_id=line["cell_id"], group_id=line["group_id"], source=line["source"],
                   seed=int(line["seed"]), real_fraction=_number(line["real_fraction"], float),
                   synthetic_size=_number(line["synthetic_size"], int), knob_off=line["knob_off"] or None,
                   mix_ratio=_number(line["mix_ratio"], float), status=status, error=line["error"],
                   metrics=metrics, info={key: value for key, value in info.items() if value is not None})


def add_group_scores(rows: dict[str, CellRow], lines: list[dict[str, str]], metric_names: list[str]) -> None:
    """Put the scores of results_by_group.csv lines into the test groups of `rows` (by cell id);
    lines of cells not in `rows` are left out."""
    for line in lines:
        row = rows.get(line["cell_id"])
        if row is None:
            continue
        scores = {name: float(line[name]) for name in metric_names if line.get(name, "") != ""}
        scores.update(images=int(line["images"]), depth_images=int(line["depth_images"]))
        row.test_groups[line["test_group"]] = scores
