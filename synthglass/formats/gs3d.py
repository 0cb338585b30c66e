"""The real dataset's layout ("GS3D", CONVENTIONS.md), read as the paper's reference loader reads
it, and written so that the same loader reads exported renders.

`<root>/{train,test}/<sequence>/<frame>/<frame>_{image.png, mask.png, plane.json, depth.txt,
centerness.txt, pc_depth_map.txt, camera_config.json}`.

Reading, as the reference loader does: mask values above 100 are 100 + plane id, anything else
is not glass; each plane [a, b, c, d] is divided by |(a, b, c)| and put in canonical sign
(geometry.canonical_plane, which also settles n_z = 0, where the reference code leaves the sign
as stored); centerness.txt holds C^2 and C is its square root where positive (other values are
kept as stored: `validate` reports them); depth.txt is glass z-depth, 0 = no label.
Unlike the reference loader, a mask id without a plane is an error, not a silent zero.
"""

from __future__ import annotations

import re
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from synthglass import geometry
from synthglass.errors import DataError
from synthglass.formats import jsonio, png

SPLITS = ("train", "test")
MASK_OFFSET = 100
MAX_PLANE_ID = 255 - MASK_OFFSET  # 155 planes fit an 8-bit mask
SUFFIXES = {
    "image": "_image.png",
    "mask": "_mask.png",
    "plane": "_plane.json",
    "depth": "_depth.txt",
    "centerness": "_centerness.txt",
    "points": "_pc_depth_map.txt",
    "camera": "_camera_config.json",
}
# Sparse points of exported frames: glass pixels on a grid of this stride (pixels).
POINT_STRIDE = 8
_SAFE_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._-]*$")


def frame_files(folder: Path | str, frame: str | None = None) -> dict[str, Path]:
    """The seven files of a frame folder by role (image, mask, plane, ...), each prefixed by the
    frame name (by default the folder's name)."""
    folder = Path(folder)
    prefix = folder.name if frame is None else frame
    return {role: folder / f"{prefix}{suffix}" for role, suffix in SUFFIXES.items()}


@dataclass(eq=False)
class GS3DFrame:
    """One frame. image (H, W, 3) uint8 RGB; mask (H, W) uint8 as stored; plane_ids (H, W) int64
    (0 = no glass); planes: plane id -> (unit normal (3,) float64, d) in canonical sign;
    glass_depth (H, W) float32 metres (0 = no label); centerness (H, W) float32 (C, not C^2);
    K (3, 3) float64 for the image as stored; points (N, 3) `u v depth` or None when not read."""

    folder: Path
    name: str
    image: np.ndarray
    mask: np.ndarray
    plane_ids: np.ndarray
    planes: dict[int, tuple[np.ndarray, float]]
    glass_depth: np.ndarray
    centerness: np.ndarray
    K: np.ndarray
    points: np.ndarray | None = None


# ----------------------------------------------------------------------------- reading


def read_text_array(path: Path) -> np.ndarray:
    """Whitespace-separated numbers as a 2-D float64 array; DataError naming the file."""
    if not path.is_file():
        raise DataError(f"{path}: file is missing")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)  # an empty file: reported as a wrong shape
            return np.loadtxt(path, dtype=np.float64, ndmin=2)
    except (ValueError, OSError, UnicodeDecodeError) as error:
        message = str(error).splitlines()[0] if str(error) else type(error).__name__
        raise DataError(f"{path}: unreadable number table ({message})") from None


def read_planes(path: Path) -> dict[int, tuple[np.ndarray, float]]:
    """plane.json as plane id -> (unit normal, d), canonical sign; DataError naming the file."""
    content = jsonio.read_json(path)
    if not isinstance(content, dict):
        raise DataError(f"{path}: expected an object of plane id -> [a, b, c, d]")
    planes = {}
    for key, value in content.items():
        try:
            plane_id = int(key)
        except ValueError:
            raise DataError(f"{path}: plane id {key!r} is not an integer") from None
        if plane_id < 1:
            raise DataError(f"{path}: plane id {plane_id} must be >= 1")
        try:
            coefficients = np.array(value, dtype=np.float64)
        except (TypeError, ValueError):
            raise DataError(f"{path}: plane {key} is not a list of 4 numbers") from None
        if coefficients.shape != (4,) or not np.all(np.isfinite(coefficients)):
            raise DataError(f"{path}: plane {key} must be 4 finite numbers [a, b, c, d], got {value!r}")
        try:
            normal, offset = geometry.canonical_plane(coefficients[:3], coefficients[3])
        except ValueError:
            raise DataError(f"{path}: plane {key} has a zero normal") from None
        planes[plane_id] = (normal, float(offset))
    return planes


def read_intrinsics(path: Path) -> np.ndarray:
    """K (3, 3) from `{"camera_internal": {"fx", "fy", "cx", "cy"}}`; DataError naming the file."""
    content = jsonio.read_json(path)
    internal = content.get("camera_internal") if isinstance(content, dict) else None
    if not isinstance(internal, dict):
        raise DataError(f"{path}: expected an object with 'camera_internal'")
    values = {}
    for key in ("fx", "fy", "cx", "cy"):
        value = internal.get(key)
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not np.isfinite(value):
            raise DataError(f"{path}: camera_internal.{key} must be a finite number, got {value!r}")
        values[key] = float(value)
    if values["fx"] <= 0 or values["fy"] <= 0:
        raise DataError(f"{path}: focal lengths must be positive, got fx={values['fx']}, fy={values['fy']}")
    return np.array([[values["fx"], 0.0, values["cx"]], [0.0, values["fy"], values["cy"]], [0.0, 0.0, 1.0]])


def read_points(path: Path) -> np.ndarray:
    """pc_depth_map.txt as (N, 3) `u v depth`, N >= 2 as the reference loader requires."""
    points = read_text_array(path)
    if points.shape[1] != 3 or len(points) < 2:
        raise DataError(f"{path}: expected at least 2 rows of 'u v depth', got shape {points.shape}")
    return points


def plane_ids_from_mask(mask: np.ndarray) -> np.ndarray:
    """(H, W) int64 plane ids: mask - 100 where the mask is above 100, else 0."""
    mask = mask.astype(np.int64)
    return np.where(mask > MASK_OFFSET, mask - MASK_OFFSET, 0)


def _size(shape: tuple[int, ...]) -> str:
    """"W x H" of an array shape (H, W, ...), as images are described."""
    return f"{shape[1]}x{shape[0]}"


def read_frame(folder: Path | str, name: str | None = None, with_points: bool = False,
               check: bool = True) -> GS3DFrame:
    """Read one frame folder; DataError naming the file for anything missing or inconsistent.

    The sparse points file must exist (the reference loader needs it); it is parsed only when
    `with_points` (training uses none of it). check=False (a dataset already validated) skips the
    consistency checks: every file present, mask and tables the image's size, a plane for every
    mask id; files that cannot be parsed are still errors.
    """
    folder = Path(folder)
    files = frame_files(folder)
    if check:
        for path in files.values():
            if not path.is_file():
                raise DataError(f"{path}: file is missing")
    image = png.read_rgb(files["image"])
    mask = png.read_gray8(files["mask"])
    shape = image.shape[:2]
    if check and mask.shape != shape:
        raise DataError(f"{files['mask']}: mask is {_size(mask.shape)}, image is {_size(shape)}")
    planes = read_planes(files["plane"])
    plane_ids = plane_ids_from_mask(mask)
    if check:
        missing = sorted(set(np.unique(plane_ids).tolist()) - {0} - set(planes))
        if missing:
            raise DataError(f"{files['mask']}: plane id(s) {missing} have no plane in {files['plane'].name}")
    glass_depth = read_text_array(files["depth"])
    squared = read_text_array(files["centerness"])
    for role, array in (("depth", glass_depth), ("centerness", squared)):
        if check and array.shape != shape:
            raise DataError(f"{files[role]}: table is {_size(array.shape)}, image is {_size(shape)}")
    centerness = np.where(squared > 0, np.sqrt(np.maximum(squared, 0.0)), squared)
    return GS3DFrame(
        folder=folder,
        name=name or folder.name,
        image=image,
        mask=mask,
        plane_ids=plane_ids,
        planes=planes,
        glass_depth=glass_depth.astype(np.float32),
        centerness=centerness.astype(np.float32),
        K=read_intrinsics(files["camera"]),
        points=read_points(files["points"]) if with_points else None,
    )


def _inside(root: Path, path: Path) -> bool:
    return path.resolve().is_relative_to(root.resolve())


def list_frames(root: Path | str, split: str) -> list[tuple[str, Path]]:
    """(name "split/sequence/frame", folder) of every frame of a split, sorted by sequence then
    frame as the reference loader orders them. Hidden entries and plain files are skipped;
    a folder that resolves outside the root (a symbolic link out) is an error."""
    root = Path(root)
    if split not in SPLITS:
        raise ValueError(f"GS3D splits are {SPLITS}, got {split!r}")
    split_dir = root / split
    if not split_dir.is_dir():
        raise DataError(f"{split_dir}: split folder is missing")
    frames = []
    for sequence in sorted(split_dir.iterdir()):
        if sequence.name.startswith(".") or not sequence.is_dir():
            continue
        for frame in sorted(sequence.iterdir()):
            if frame.name.startswith(".") or not frame.is_dir():
                continue
            if not _inside(root, frame):
                raise DataError(f"{frame}: resolves outside the dataset root {root}")
            frames.append((f"{split}/{sequence.name}/{frame.name}", frame))
    return frames


def sequence_of(name: str) -> str:
    """The sequence of a frame name "split/sequence/frame"."""
    return name.split("/")[1]


# ----------------------------------------------------------------------------- writing


def safe_name(name: str, what: str) -> str:
    """`name` if it is a plain folder name (letters, digits, . _ -), else ValueError."""
    if not _SAFE_NAME.match(name) or name in (".", ".."):
        raise ValueError(f"{what} {name!r} is not a plain folder name (letters, digits, '.', '_', '-')")
    return name


def sample_points(plane_ids: np.ndarray, glass_depth: np.ndarray, stride: int = POINT_STRIDE) -> np.ndarray:
    """(N, 3) `u v depth` rows for pc_depth_map.txt: labelled glass pixels on a `stride` grid.

    With fewer than 2 such pixels, every labelled glass pixel is taken; the reference loader
    needs at least 2 rows, so the table is then padded in front with `0 0 0` rows (a zero depth
    is "no label" in the reference's sparse map, and padding first means a real point at (0, 0)
    still wins).
    """
    labelled = (plane_ids > 0) & (glass_depth > 0)
    v, u = np.nonzero(labelled)
    on_grid = (u % stride == 0) & (v % stride == 0)
    if on_grid.sum() >= 2:
        u, v = u[on_grid], v[on_grid]
    points = np.stack([u, v, glass_depth[v, u]], axis=1).astype(np.float64)
    if len(points) < 2:
        points = np.concatenate([np.zeros((2 - len(points), 3)), points])
    return points


def _write_table(path: Path, table: np.ndarray, number_format: str) -> None:
    np.savetxt(path, table, fmt=number_format, delimiter=" ", newline="\n")


def write_frame(
    folder: Path | str,
    *,
    image: np.ndarray,
    plane_ids: np.ndarray,
    planes: dict[int, tuple[np.ndarray, float]],
    glass_depth: np.ndarray,
    centerness: np.ndarray,
    K: np.ndarray,
    points: np.ndarray | None = None,
    frame: str | None = None,
) -> None:
    """Write a frame's seven files into the existing `folder`, each prefixed by `frame` (by
    default the folder's name; a temporary folder renamed later passes its final name).

    image (H, W, 3) uint8; plane_ids (H, W) ints 0..155 (mask = 100 + id, 0 elsewhere); planes:
    plane id -> (normal, d), written as [a, b, c, d]; glass_depth (H, W) metres; centerness
    (H, W) holds C (the file gets C^2); K (3, 3) for `image`; points (N, 3) `u v depth`, by
    default `sample_points`. Depth and C^2 are written with 9 significant digits (float32 values
    come back exactly), plane and intrinsics values as shortest-repr JSON floats.
    """
    folder = Path(folder)
    files = frame_files(folder, frame)
    shape = np.asarray(image).shape[:2]
    plane_ids = np.asarray(plane_ids)
    for what, array in (("plane_ids", plane_ids), ("glass_depth", glass_depth), ("centerness", centerness)):
        if np.asarray(array).shape != shape:
            raise ValueError(f"{what} has shape {np.asarray(array).shape}, image is {shape}")
    if plane_ids.min(initial=0) < 0 or plane_ids.max(initial=0) > MAX_PLANE_ID:
        raise ValueError(f"plane ids must be 0..{MAX_PLANE_ID} to fit the 8-bit mask")
    missing = sorted(set(np.unique(plane_ids).tolist()) - {0} - set(planes))
    if missing:
        raise ValueError(f"plane ids {missing} have no plane")
    mask = np.where(plane_ids > 0, plane_ids + MASK_OFFSET, 0).astype(np.uint8)
    png.write_png(files["image"], np.asarray(image, dtype=np.uint8))
    png.write_png(files["mask"], mask)
    plane_table = {
        str(plane_id): [*np.asarray(normal, dtype=np.float64).tolist(), float(offset)]
        for plane_id, (normal, offset) in sorted(planes.items())
    }
    jsonio.write_json(files["plane"], plane_table)
    _write_table(files["depth"], np.asarray(glass_depth, dtype=np.float32).astype(np.float64), "%.9g")
    squared = np.asarray(centerness, dtype=np.float64) ** 2
    _write_table(files["centerness"], squared, "%.9g")
    if points is None:
        points = sample_points(plane_ids, np.asarray(glass_depth))
    _write_table(files["points"], np.asarray(points, dtype=np.float64), ["%d", "%d", "%.9g"])
    K = np.asarray(K, dtype=np.float64)
    internal = {"fx": float(K[0, 0]), "fy": float(K[1, 1]), "cx": float(K[0, 2]), "cy": float(K[1, 2])}
    jsonio.write_json(files["camera"], {"camera_internal": internal})
