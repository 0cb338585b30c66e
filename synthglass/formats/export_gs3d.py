"""Export a native run in the GS3D layout, so tools that read the real dataset read renders.

`<out>/{train,test}/<scene family>/<index:06d>/<index:06d>_*`, frames split by the index's split
key (`splits.index_split`, the same key native datasets use), images and K as stored.
`<out>/synthglass_export.json` records the source run, the test fraction and the frames of each
split (GS3D readers only look inside train/ and test/).

Re-running into an existing export of the same run (same config.yaml bytes, or the same run
folder when it has none, and the same test fraction) keeps the frames already there and writes
the missing ones, so an export can follow a growing run. Any other non-empty --out is refused
before anything is written. Frames are written to a hidden temporary folder and renamed.
"""

from __future__ import annotations

import hashlib
import os
import shutil
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from synthglass.errors import DataError, UserError
from synthglass.formats import gs3d, jsonio, native
from synthglass.formats.splits import index_split

RECORD_FILE = "synthglass_export.json"
RECORD_FORMAT = "synthglass-gs3d-export/1"


@dataclass(eq=False)
class ExportSummary:
    written: dict[str, list[int]] = field(default_factory=lambda: {"train": [], "test": []})
    kept: dict[str, list[int]] = field(default_factory=lambda: {"train": [], "test": []})
    skipped: dict[int, str] = field(default_factory=dict)
    renumbered: list[int] = field(default_factory=list)


def run_identity(run_dir: Path) -> dict:
    """What makes two exports come from the same run."""
    config = run_dir / "config.yaml"
    if config.is_file():
        return {"config_sha256": hashlib.sha256(config.read_bytes()).hexdigest()}
    return {"run": str(run_dir.resolve())}


def frame_of_sample(sample: native.NativeSample) -> tuple[dict, bool]:
    """(gs3d.write_frame keyword arguments, whether plane ids had to be renumbered).

    Plane ids are kept when every visible one fits the 8-bit mask (<= 155); otherwise the
    visible planes are renumbered 1..P in plane id order. plane.json lists visible planes only.
    """
    plane_ids = sample.plane_ids()
    visible = sorted(set(np.unique(plane_ids).tolist()) - {0})
    planes = {}
    for pane in sample.planes:
        plane_id = int(pane["plane_id"])
        if plane_id in visible and plane_id not in planes:
            planes[plane_id] = (np.asarray(pane["normal"], dtype=np.float64), float(pane["d"]))
    renumbered = bool(visible) and visible[-1] > gs3d.MAX_PLANE_ID
    if renumbered:
        if len(visible) > gs3d.MAX_PLANE_ID:
            raise DataError(
                f"{sample.folder}: {len(visible)} visible planes, the GS3D 8-bit mask holds at most "
                f"{gs3d.MAX_PLANE_ID}"
            )
        lookup = np.zeros(visible[-1] + 1, dtype=np.int64)
        lookup[visible] = np.arange(1, len(visible) + 1)
        plane_ids = lookup[plane_ids]
        planes = {int(lookup[old]): planes[old] for old in visible}
    frame = {
        "image": sample.rgb,
        "plane_ids": plane_ids,
        "planes": planes,
        "glass_depth": sample.glass_depth,
        "centerness": sample.centerness,
        "K": sample.K,
    }
    return frame, renumbered


def _frame_complete(folder: Path) -> bool:
    return folder.is_dir() and all(path.is_file() for path in gs3d.frame_files(folder).values())


def check_target(run_dir: Path, out_dir: Path, test_fraction: float) -> dict:
    """Refuse bad input before writing anything; returns the record to write. UserError."""
    if not run_dir.is_dir():
        raise UserError(f"run folder {run_dir} does not exist")
    if not 0.0 <= test_fraction <= 1.0:
        raise UserError(f"--test-fraction must be in [0, 1], got {test_fraction}")
    if not native.list_samples(run_dir):
        raise UserError(f"{run_dir} holds no sample folders (<index:06d>/): not a synthglass run")
    record = {"format": RECORD_FORMAT, "source": run_identity(run_dir), "test_fraction": test_fraction}
    if out_dir.exists() and not out_dir.is_dir():
        raise UserError(f"--out {out_dir} is an existing file")
    if out_dir.is_dir() and any(out_dir.iterdir()):
        previous = None
        if (out_dir / RECORD_FILE).is_file():
            try:
                previous = jsonio.read_json(out_dir / RECORD_FILE)
            except DataError:
                previous = None
        same = isinstance(previous, dict) and all(previous.get(key) == value for key, value in record.items())
        if not same:
            raise UserError(
                f"--out {out_dir} is not empty and is not an export of this run with "
                f"--test-fraction {test_fraction}"
            )
    return record


def export_run(
    run_dir: Path | str,
    out_dir: Path | str,
    test_fraction: float = 0.1,
    skip_bad: bool = False,
    progress=None,
) -> ExportSummary:
    """Export every complete sample of `run_dir` to `out_dir` in the GS3D layout.

    A sample that cannot be read raises its DataError, or with `skip_bad` is counted in
    `summary.skipped` (index -> message). `progress`, if given, wraps the index iterable.
    """
    run_dir, out_dir = Path(run_dir), Path(out_dir)
    record = check_target(run_dir, out_dir, test_fraction)
    indices = native.list_samples(run_dir)
    summary = ExportSummary()
    for split in gs3d.SPLITS:
        (out_dir / split).mkdir(parents=True, exist_ok=True)
    for index in progress(indices) if progress else indices:
        split = index_split(index, test_fraction)
        try:
            sample = native.read_sample(native.sample_folder(run_dir, index))
            family = gs3d.safe_name(sample.scene_family, f"scene family of sample {index:06d}")
            name = f"{index:06d}"
            final = out_dir / split / family / name
            if _frame_complete(final):
                summary.kept[split].append(index)
                continue
            frame, renumbered = frame_of_sample(sample)
        except (DataError, ValueError) as error:
            if not skip_bad:
                raise DataError(str(error)) from None
            summary.skipped[index] = str(error)
            continue
        final.parent.mkdir(parents=True, exist_ok=True)
        temporary = final.parent / f".tmp-{name}-{os.getpid()}"
        shutil.rmtree(temporary, ignore_errors=True)
        temporary.mkdir()
        try:
            gs3d.write_frame(temporary, frame=name, **frame)
            if final.exists():
                shutil.rmtree(final)  # an incomplete frame left by an interrupted export
            os.rename(temporary, final)
        except BaseException:
            shutil.rmtree(temporary, ignore_errors=True)
            raise
        summary.written[split].append(index)
        if renumbered:
            summary.renumbered.append(index)
    record["frames"] = {
        split: sorted(summary.written[split] + summary.kept[split]) for split in gs3d.SPLITS
    }
    record["skipped"] = {f"{index:06d}": message for index, message in sorted(summary.skipped.items())}
    jsonio.write_json(out_dir / RECORD_FILE, record)
    return summary
