"""Check every sample of a native run or a GS3D root against the formats' rules.

Problems are errors (the data breaks a rule: unreadable files, wrong shapes, ids without planes,
non-canonical planes in native files, depth that is not its plane's depth, centerness out of
range) or notes (allowed by the format but worth knowing, e.g. GS3D mask values 1..100 that the
reference loader reads as no glass, glass pixels without a depth label). Only errors fail.

Depth vs plane (paper eq. 4, z = -d / (n . K^-1 [u, v, 1])) holds on glass pixels with a depth
label when |z_file - z_plane| <= rtol * |z_plane| + atol: by default rtol 1e-5 (float32 storage)
for native runs, and rtol 1e-3 with atol 1e-4 m for GS3D text tables (limited decimals).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from synthglass import geometry
from synthglass.errors import DataError, UserError
from synthglass.formats import gs3d, native
from synthglass.scene.visibility import COPLANAR_TOLERANCE  # panes sharing a plane id

PLANE_TOLERANCE = 1e-9  # unit length, canonical sign, theta of stored native planes
CENTERNESS_SLACK = 1e-6


@dataclass
class Problem:
    sample: str
    file: str
    check: str
    message: str
    severity: str = "error"  # or "note"


@dataclass
class Tolerances:
    """Depth vs plane: |z - z_plane| <= rtol |z_plane| + atol (metres)."""

    rtol: float
    atol: float


NATIVE_TOLERANCES = Tolerances(rtol=1e-5, atol=1e-6)
GS3D_TOLERANCES = Tolerances(rtol=1e-3, atol=1e-4)


@dataclass
class Report:
    kind: str
    checked: int = 0
    problems: list[Problem] = field(default_factory=list)

    @property
    def errors(self) -> list[Problem]:
        return [p for p in self.problems if p.severity == "error"]

    @property
    def notes(self) -> list[Problem]:
        return [p for p in self.problems if p.severity == "note"]


class _Findings:
    """Collects the problems of one sample."""

    def __init__(self, sample: str) -> None:
        self.sample = sample
        self.problems: list[Problem] = []

    def error(self, file: str, check: str, message: str) -> None:
        self.problems.append(Problem(self.sample, file, check, message, "error"))

    def note(self, file: str, check: str, message: str) -> None:
        self.problems.append(Problem(self.sample, file, check, message, "note"))

    def unreadable(self, error: DataError) -> list[Problem]:
        path, _, message = str(error).partition(": ")
        self.error(Path(path).name, "readable", message)
        return self.problems


def detect_kind(path: Path) -> str:
    """"native" (6-digit sample folders or config.yaml) or "gs3d" (train/ or test/); UserError."""
    if not path.is_dir():
        raise UserError(f"{path} is not a folder")
    if (path / "config.yaml").is_file() or native.list_samples(path):
        return "native"
    if any((path / split).is_dir() for split in gs3d.SPLITS):
        return "gs3d"
    raise UserError(f"{path} is neither a native run (<index:06d>/ folders) nor a GS3D root (train/, test/)")


def _depth_problem(stored: np.ndarray, expected: np.ndarray, where: np.ndarray,
                   tolerances: Tolerances) -> str | None:
    """A message when stored depth departs from the plane's depth on `where`, else None."""
    if not where.any():
        return None
    error = np.abs(stored[where].astype(np.float64) - expected[where])
    bad = ~(error <= tolerances.rtol * np.abs(expected[where]) + tolerances.atol)
    if not bad.any():
        return None
    worst = int(np.argmax(np.where(np.isfinite(error), error, np.inf)))
    return (f"{int(bad.sum())} of {int(where.sum())} pixels differ from the plane's depth by more than "
            f"{tolerances.rtol:g} z + {tolerances.atol:g} m "
            f"(worst {error[worst]:.4g} m at z {expected[where][worst]:.4g} m)")


def _differs(a, b, tolerance: float) -> bool:
    return bool(np.max(np.abs(np.asarray(a, dtype=np.float64) - np.asarray(b, dtype=np.float64))) > tolerance)


# ----------------------------------------------------------------------------- native


def _check_native_planes(found: _Findings, sample: native.NativeSample) -> None:
    first_of_plane: dict[int, tuple[np.ndarray, float]] = {}
    counts = np.bincount(sample.instances.ravel(), minlength=1)
    planes_file = native.PLANES_FILE
    for pane in sample.planes:
        label = f"pane {pane['id']}"
        normal, offset = np.asarray(pane["normal"], dtype=np.float64), float(pane["d"])
        canonical_normal, canonical_offset = geometry.canonical_plane(normal, offset)
        if abs(np.linalg.norm(normal) - 1) > PLANE_TOLERANCE:
            found.error(planes_file, "plane form", f"{label}: normal is not unit length")
        elif (_differs(canonical_normal, normal, PLANE_TOLERANCE)
              or _differs(canonical_offset, offset, PLANE_TOLERANCE)):
            found.error(planes_file, "plane form", f"{label}: plane is not in canonical sign (n_z <= 0)")
        if "theta" in pane:
            theta = np.array(geometry.angles_from_normal(canonical_normal))
            stored = np.asarray(pane["theta"], dtype=np.float64)
            if stored.shape != (2,) or _differs(theta, stored, PLANE_TOLERANCE):
                found.error(planes_file, "plane form", f"{label}: theta does not match its normal")
        if "corners" in pane:
            corners = np.asarray(pane["corners"], dtype=np.float64)
            if corners.shape != (4, 3) or np.max(np.abs(corners @ normal + offset)) > 1e-6:
                found.error(planes_file, "plane form", f"{label}: corners are not 4 points on its plane")
        pixels = int(counts[pane["id"]]) if pane["id"] < len(counts) else 0
        if "pixels" in pane and pane["pixels"] != pixels:
            found.error(planes_file, "ids",
                        f"{label}: pixels says {pane['pixels']}, {native.INSTANCES_FILE} has {pixels}")
        plane = first_of_plane.setdefault(pane["plane_id"], (canonical_normal, canonical_offset))
        if (_differs(plane[0], canonical_normal, COPLANAR_TOLERANCE)
                or _differs(plane[1], canonical_offset, COPLANAR_TOLERANCE)):
            found.error(planes_file, "ids",
                        f"{label}: shares plane id {pane['plane_id']} with a different plane")


def check_native_sample(folder: Path, tolerances: Tolerances = NATIVE_TOLERANCES) -> list[Problem]:
    """Problems of one native sample folder."""
    found = _Findings(folder.name)
    try:
        sample = native.read_sample(folder)
    except DataError as error:
        return found.unreadable(error)
    if sample.meta.get("index") != int(folder.name):
        found.error(native.META_FILE, "ids",
                    f"index is {sample.meta.get('index')!r}, folder is {folder.name}")
    width, height = sample.camera["width"], sample.camera["height"]
    if "fov_x_deg" in sample.camera:
        expected_K = geometry.intrinsics_from_fov(width, height, sample.camera["fov_x_deg"])
        if not np.allclose(sample.K, expected_K, rtol=1e-9, atol=1e-9):
            found.error(native.CAMERA_FILE, "camera", "K does not match width, height and fov_x_deg")
    _check_native_planes(found, sample)

    glass = sample.instances > 0
    depth = sample.glass_depth
    if not np.all(np.isfinite(depth)) or np.any(depth < 0) or np.any(depth[~glass] != 0):
        found.error(native.DEPTH_FILE, "depth",
                    "glass depth must be >= 0 on glass (0: no label) and 0 elsewhere")
    unlabelled = int((glass & (depth == 0)).sum())
    if unlabelled:  # a slab's edge seen grazing (CONVENTIONS: Instances and masks)
        found.note(native.DEPTH_FILE, "depth", f"{unlabelled} glass pixels without depth")
    if not np.all(np.isfinite(sample.scene_depth)) or np.any(sample.scene_depth < 0):
        found.error(native.DEPTH_FILE, "depth", "scene depth must be finite and >= 0")
    rays = geometry.pixel_rays(sample.K, width, height)
    expected = np.zeros(depth.shape)
    for pane in sample.planes:
        mask = sample.instances == pane["id"]
        normal = np.asarray(pane["normal"], dtype=np.float64)
        expected[mask] = geometry.depth_from_plane(normal, float(pane["d"]), rays[mask])
    message = _depth_problem(depth, expected, glass & (depth > 0), tolerances)
    if message:
        found.error(native.DEPTH_FILE, "depth vs plane", message)
    centerness = sample.centerness
    if not np.all(np.isfinite(centerness)) or centerness.min() < 0 or centerness.max() > 1 + CENTERNESS_SLACK:
        found.error(native.CENTERNESS_FILE, "centerness", "values outside [0, 1]")
    elif np.any(centerness[~glass] != 0):
        found.error(native.CENTERNESS_FILE, "centerness", "nonzero off glass")
    if sample.rgb_linear is not None and not np.all(np.isfinite(sample.rgb_linear)):
        found.error(native.RGB_LINEAR_FILE, "image", "linear RGB holds non-finite values")
    return found.problems


def _native_run_problems(run_dir: Path, indices: list[int]) -> list[Problem]:
    found = _Findings("(run)")
    try:
        records = native.read_manifests(run_dir)
    except DataError as error:
        return found.unreadable(error)
    present = set(indices)
    lost = sorted(set(records.finished) - present)
    if lost:
        found.error("manifest*.jsonl", "manifest",
                    f"{len(lost)} finished sample(s) have no folder, e.g. {lost[0]:06d}")
    unlisted = sorted(present - set(records.finished))
    if unlisted and (records.finished or records.failures):
        found.note("manifest*.jsonl", "manifest",
                   f"{len(unlisted)} sample folder(s) not in a manifest, e.g. {unlisted[0]:06d}")
    temporaries = sorted(p.name for p in run_dir.glob(".tmp-*"))
    if temporaries:
        found.note(temporaries[0], "temporary", f"{len(temporaries)} unfinished temporary folder(s)")
    return found.problems


# ----------------------------------------------------------------------------- GS3D


def check_gs3d_frame(name: str, folder: Path, tolerances: Tolerances = GS3D_TOLERANCES) -> list[Problem]:
    """Problems of one GS3D frame folder."""
    found = _Findings(name)
    files = {role: path.name for role, path in gs3d.frame_files(folder).items()}
    try:
        frame = gs3d.read_frame(folder, name=name, with_points=True)
    except DataError as error:
        return found.unreadable(error)
    height, width = frame.plane_ids.shape
    glass = frame.plane_ids > 0
    ambiguous = int(((frame.mask > 0) & (frame.mask <= gs3d.MASK_OFFSET)).sum())
    if ambiguous:
        found.note(files["mask"], "ids", f"{ambiguous} pixels hold mask values 1..100 (read as no glass)")
    depth = frame.glass_depth
    if not np.all(np.isfinite(depth)) or depth.min() < 0:
        found.error(files["depth"], "depth", "depth holds negative or non-finite values")
    unlabelled = int((glass & (depth == 0)).sum())
    if unlabelled:
        found.note(files["depth"], "depth", f"{unlabelled} glass pixels without depth")
    off_glass = int((depth[~glass] != 0).sum())
    if off_glass:
        found.note(files["depth"], "depth", f"{off_glass} pixels off glass hold a depth")
    rays = geometry.pixel_rays(frame.K, width, height)
    expected = np.zeros((height, width))
    for plane_id, (normal, offset) in frame.planes.items():
        mask = frame.plane_ids == plane_id
        expected[mask] = geometry.depth_from_plane(normal, offset, rays[mask])
    message = _depth_problem(depth, expected, glass & (depth > 0) & np.isfinite(depth), tolerances)
    if message:
        found.error(files["depth"], "depth vs plane", message)
    centerness = frame.centerness  # sqrt of the file's C^2 where positive, as stored elsewhere
    finite = np.all(np.isfinite(centerness))
    if not finite or centerness.min() < 0 or centerness.max() ** 2 > 1 + CENTERNESS_SLACK:
        found.error(files["centerness"], "centerness", "C^2 outside [0, 1]")
    elif np.any(centerness[~glass] != 0):
        found.note(files["centerness"], "centerness", "nonzero off glass")
    u, v, point_depth = frame.points.T
    if np.any((u < 0) | (u > width - 1) | (v < 0) | (v > height - 1)) or not np.all(np.isfinite(point_depth)):
        found.error(files["points"], "points", "points outside the image or with non-finite depth")
    cx, cy = frame.K[0, 2], frame.K[1, 2]
    if not (0 <= cx <= width - 1 and 0 <= cy <= height - 1):
        found.note(files["camera"], "camera",
                   f"principal point ({cx:g}, {cy:g}) outside the {width}x{height} image")
    return found.problems


# ----------------------------------------------------------------------------- driver


def validate(path: Path | str, tolerances: Tolerances | None = None, progress=None) -> Report:
    """Check every sample under `path` (a native run or a GS3D root); `progress` may wrap the
    list of (name, folder) items."""
    path = Path(path)
    report = Report(detect_kind(path))
    items: list[tuple[str, Path]] = []
    if report.kind == "native":
        indices = native.list_samples(path)
        report.problems += _native_run_problems(path, indices)
        items = [(f"{i:06d}", native.sample_folder(path, i)) for i in indices]
    else:
        for split in gs3d.SPLITS:
            if not (path / split).is_dir():
                continue
            try:
                items += gs3d.list_frames(path, split)
            except DataError as error:
                report.problems.append(Problem("(root)", split, "layout", str(error), "error"))
    for name, folder in progress(items) if progress else items:
        if report.kind == "native":
            report.problems += check_native_sample(folder, tolerances or NATIVE_TOLERANCES)
        else:
            report.problems += check_gs3d_frame(name, folder, tolerances or GS3D_TOLERANCES)
        report.checked += 1
    return report


def format_table(problems: list[Problem]) -> str:
    """A plain-text table: sample, severity, check, file, problem."""
    header = ("sample", "severity", "check", "file", "problem")
    rows = [(p.sample, p.severity, p.check, p.file, p.message) for p in problems]
    widths = [max(len(str(row[i])) for row in [header, *rows]) for i in range(4)]
    lines = []
    for row in [header, tuple("-" * w for w in widths) + ("-" * 7,), *rows]:
        cells = [str(cell).ljust(width) for cell, width in zip(row[:4], widths)]
        lines.append("  ".join(cells) + "  " + row[4])
    return "\n".join(lines)
