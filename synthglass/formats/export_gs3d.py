"""Export a native run in the GS3D layout, so tools that read the real dataset read renders.

`<out>/{train,test}/<sequence>/<index:06d>/<index:06d>_*`, frames split by the index's split
key (`splits.index_split`, the same key native datasets use), images and K as stored.
Sequences: by default one per scene family and split (`<family>`); with `frames_per_sequence`
N, the frames of each (split, family), in index order, are cut into runs of N consecutive
frames, `<family>-<split><k:03d>` (the last one may be shorter), as the real dataset's
recordings are: every sequence lies wholly in train/ or test/, so validation and real-fraction
subsets by whole sequences work on the export.
`<out>/synthglass_export.json` records the source run, the test fraction, the sequence length
and the frames of each split (GS3D readers only look inside train/ and test/).

Re-running into an existing export of the same run (same config.yaml bytes, or the same run
folder when it has none, and the same test fraction and sequence length) keeps the frames
already there and writes the missing ones, so an export can follow a growing run; a frame whose
sequence changed (a sample that was missing before shifts the ones after it) is moved. Any
other non-empty --out is refused before anything is written. Frames are written to a hidden
temporary folder and renamed.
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


def check_frames_per_sequence(value) -> int | None:
    """`value` when it is None or a whole number >= 1, else UserError."""
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
        raise UserError(f"--frames-per-sequence must be a whole number >= 1, got {value!r}")
    return int(value)


def check_target(run_dir: Path, out_dir: Path, test_fraction: float, frames_per_sequence: int | None = None) -> dict:
    """Refuse bad input before writing anything; returns the record to write. UserError."""
    frames_per_sequence = check_frames_per_sequence(frames_per_sequence)
    if not run_dir.is_dir():
        raise UserError(f"run folder {run_dir} does not exist")
    if not 0.0 <= test_fraction <= 1.0:
        raise UserError(f"--test-fraction must be in [0, 1], got {test_fraction}")
    if not native.list_samples(run_dir):
        raise UserError(f"{run_dir} holds no sample folders (<index:06d>/): not a synthglass run")
    # An export made before sequences could be set has no such key: get() gives None, its default.
    record = {"format": RECORD_FORMAT, "source": run_identity(run_dir), "test_fraction": test_fraction,
              "frames_per_sequence": frames_per_sequence}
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
            length = "" if frames_per_sequence is None else f" --frames-per-sequence {frames_per_sequence}"
            raise UserError(
                f"--out {out_dir} is not empty and is not an export of this run with "
                f"--test-fraction {test_fraction}{length}"
            )
    return record


def _family_of(run_dir: Path, index: int) -> str:
    """The scene family of a sample (its folder name in the export), from meta.json alone.
    DataError or ValueError for a sample that cannot be placed."""
    meta = jsonio.read_json(native.sample_folder(run_dir, index) / native.META_FILE)
    if not isinstance(meta, dict):
        raise DataError(f"{native.sample_folder(run_dir, index) / native.META_FILE}: expected an object")
    return gs3d.safe_name(str(meta.get("scene", "")), f"scene family of sample {index:06d}")


def assign_sequences(placed: dict[int, tuple[str, str]], frames_per_sequence: int | None) -> dict[int, str]:
    """index -> sequence name, from index -> (split, family).

    None: the family. N: the indices of each (split, family) in order, cut into runs of N,
    named `<family>-<split><k:03d>`."""
    if frames_per_sequence is None:
        return {index: family for index, (_, family) in placed.items()}
    positions: dict[tuple[str, str], int] = {}
    sequences = {}
    for index in sorted(placed):
        split, family = placed[index]
        position = positions.get((split, family), 0)
        positions[(split, family)] = position + 1
        sequences[index] = f"{family}-{split}{position // frames_per_sequence:03d}"
    return sequences


def _existing_frames(out_dir: Path) -> dict[str, Path]:
    """Frame name -> folder of every frame already in the export."""
    frames = {}
    for split in gs3d.SPLITS:
        if (out_dir / split).is_dir():
            frames.update({folder.name: folder for _, folder in gs3d.list_frames(out_dir, split)})
    return frames


def _remove_empty_sequences(out_dir: Path) -> None:
    for split in gs3d.SPLITS:
        for sequence in (out_dir / split).iterdir():
            if sequence.is_dir() and not sequence.name.startswith(".") and not any(sequence.iterdir()):
                sequence.rmdir()


def export_run(
    run_dir: Path | str,
    out_dir: Path | str,
    test_fraction: float = 0.1,
    skip_bad: bool = False,
    progress=None,
    frames_per_sequence: int | None = None,
) -> ExportSummary:
    """Export every complete sample of `run_dir` to `out_dir` in the GS3D layout.

    A sample that cannot be read raises its DataError, or with `skip_bad` is counted in
    `summary.skipped` (index -> message). `progress`, if given, wraps the index iterable.
    `frames_per_sequence`: None (one sequence per scene family) or N >= 1 (runs of N
    consecutive frames per split and family, see the module docstring).
    """
    run_dir, out_dir = Path(run_dir), Path(out_dir)
    record = check_target(run_dir, out_dir, test_fraction, frames_per_sequence)
    indices = native.list_samples(run_dir)
    summary = ExportSummary()
    # First the place of every sample (split and family: meta.json only), so that sequences are
    # cut from the whole run; a sample whose pixels turn out unreadable below keeps its place.
    placed = {}
    for index in indices:
        try:
            placed[index] = (index_split(index, test_fraction), _family_of(run_dir, index))
        except (DataError, ValueError) as error:
            if not skip_bad:
                raise DataError(str(error)) from None
            summary.skipped[index] = str(error)
    sequences = assign_sequences(placed, record["frames_per_sequence"])
    for split in gs3d.SPLITS:
        (out_dir / split).mkdir(parents=True, exist_ok=True)
    existing = _existing_frames(out_dir)
    for index in progress(indices) if progress else indices:
        if index not in placed:
            continue
        split = placed[index][0]
        name = f"{index:06d}"
        final = out_dir / split / sequences[index] / name
        previous = existing.get(name)
        if previous is not None and previous != final:
            if _frame_complete(previous) and not final.exists():
                final.parent.mkdir(parents=True, exist_ok=True)
                os.rename(previous, final)  # its sequence changed: a sample before it appeared
            else:
                shutil.rmtree(previous)
        if _frame_complete(final):
            summary.kept[split].append(index)
            continue
        try:
            sample = native.read_sample(native.sample_folder(run_dir, index))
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
    _remove_empty_sequences(out_dir)
    record["frames"] = {
        split: sorted(summary.written[split] + summary.kept[split]) for split in gs3d.SPLITS
    }
    record["skipped"] = {f"{index:06d}": message for index, message in sorted(summary.skipped.items())}
    jsonio.write_json(out_dir / RECORD_FILE, record)
    return summary
