"""One cell and seed as a study's outputs show it (`CellRow`), read from the cell's folder.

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
