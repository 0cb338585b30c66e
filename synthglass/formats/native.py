"""The native sample format "synthglass/1" (CONVENTIONS.md): one folder per sample.

`<run>/<index:06d>/` holds rgb.png (uint8 sRGB), instances.png (uint16 pane ids), depth.exr
(float32 `glass`, `scene` z-depth in metres), centerness.exr (float32 `C`), planes.json,
camera.json, meta.json and optionally rgb.exr (linear float32 R, G, B). `write_sample` fills an
existing folder; `new_sample_folder` is how the render job makes one appear only when complete
(a temporary folder, synced and renamed). `camera_record` and `meta_record` are the schema of
camera.json and meta.json. Every file is deterministic: the same arrays and dicts give the same
bytes.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import socket
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Iterator

import numpy as np

from synthglass import __version__
from synthglass.errors import DataError
from synthglass.formats import exr, jsonio, png

FORMAT = "synthglass/1"

RGB_FILE = "rgb.png"
RGB_LINEAR_FILE = "rgb.exr"
INSTANCES_FILE = "instances.png"
DEPTH_FILE = "depth.exr"
CENTERNESS_FILE = "centerness.exr"
PLANES_FILE = "planes.json"
CAMERA_FILE = "camera.json"
META_FILE = "meta.json"
REQUIRED_FILES = (RGB_FILE, INSTANCES_FILE, DEPTH_FILE, CENTERNESS_FILE, PLANES_FILE, CAMERA_FILE, META_FILE)

PLANE_KEYS = ("id", "plane_id", "kind", "normal", "d", "theta", "corners", "pixels")
CAMERA_KEYS = ("K", "width", "height", "world_to_camera", "fov_x_deg")
META_KEYS = ("format", "index", "seed", "scene", "config_sha256", "render", "lighting", "versions")

_SAMPLE_NAME = re.compile(r"^[0-9]{6}$")


@dataclass(eq=False)
class NativeSample:
    """One sample as stored. Arrays are (H, W) unless noted; depths in metres, 0 = no label.

    rgb: (H, W, 3) uint8 sRGB; instances: uint16 pane id (0 = no glass); glass_depth,
    scene_depth, centerness: float32; planes: the dicts of planes.json; camera: camera.json with
    `K` (3, 3) and `world_to_camera` (4, 4) as float64 arrays; meta: meta.json;
    rgb_linear: (H, W, 3) float32 linear RGB or None.
    """

    folder: Path
    rgb: np.ndarray
    instances: np.ndarray
    glass_depth: np.ndarray
    scene_depth: np.ndarray
    centerness: np.ndarray
    planes: list[dict]
    camera: dict
    meta: dict
    rgb_linear: np.ndarray | None = None

    @property
    def K(self) -> np.ndarray:
        return self.camera["K"]

    @property
    def scene_family(self) -> str:
        return str(self.meta.get("scene", ""))

    def plane_ids(self) -> np.ndarray:
        """(H, W) int64 plane id per pixel (0 = no glass), from each pane's `plane_id`."""
        lookup = np.zeros(int(self.instances.max(initial=0)) + 1, dtype=np.int64)
        for plane in self.planes:
            if int(plane["id"]) < len(lookup):
                lookup[int(plane["id"])] = int(plane["plane_id"])
        return lookup[self.instances]


def sample_folder(run_dir: Path | str, index: int) -> Path:
    """`<run>/<index:06d>`."""
    return Path(run_dir) / f"{int(index):06d}"


# ----------------------------------------------------------------------------- writing


def _check_image(name: str, array: np.ndarray, shape: tuple[int, ...]) -> None:
    if array.shape != shape:
        raise ValueError(f"{name} has shape {array.shape}, expected {shape}")


def _ordered(mapping: dict, keys: tuple[str, ...]) -> dict:
    """JSON-ready `mapping`: `keys` first in that order, other keys sorted, nested dicts sorted."""
    return jsonio.ordered(jsonio.sorted_keys(jsonio.to_plain(mapping)), keys)


def write_sample(
    folder: Path | str,
    *,
    rgb: np.ndarray,
    instances: np.ndarray,
    glass_depth: np.ndarray,
    scene_depth: np.ndarray,
    centerness: np.ndarray,
    planes: list[dict],
    camera: dict,
    meta: dict,
    rgb_linear: np.ndarray | None = None,
) -> None:
    """Write one sample's files into the existing `folder`.

    rgb (H, W, 3) uint8; instances (H, W) integer pane ids in 0..65535 (stored uint16);
    glass_depth, scene_depth, centerness (H, W), stored float32; planes: dicts with at least
    `id` and `plane_id`; camera: `K`, `width`, `height`, `world_to_camera`, `fov_x_deg`;
    meta: its `format` is set to synthglass/1. Raises ValueError for inconsistent inputs.
    """
    folder = Path(folder)
    if not folder.is_dir():
        raise ValueError(f"{folder} is not an existing folder")
    rgb = np.asarray(rgb)
    height, width = rgb.shape[:2]
    if rgb.dtype != np.uint8 or rgb.ndim != 3 or rgb.shape[2] != 3:
        raise ValueError(f"rgb must be (H, W, 3) uint8, got {rgb.dtype} {rgb.shape}")
    if (int(camera["width"]), int(camera["height"])) != (width, height):
        raise ValueError(f"camera is {camera['width']}x{camera['height']}, rgb is {width}x{height}")
    instances = np.asarray(instances)
    _check_image("instances", instances, (height, width))
    integer = np.issubdtype(instances.dtype, np.integer)
    if not integer or instances.min(initial=0) < 0 or instances.max(initial=0) > 65535:
        raise ValueError("instances must be integer pane ids in 0..65535")
    for name, array in (("glass_depth", glass_depth), ("scene_depth", scene_depth),
                        ("centerness", centerness)):
        _check_image(name, np.asarray(array), (height, width))
    pane_ids = {int(plane["id"]) for plane in planes}
    missing = sorted(set(np.unique(instances).tolist()) - {0} - pane_ids)
    if missing:
        raise ValueError(f"pane ids {missing} appear in instances but not in planes")
    if meta.get("format", FORMAT) != FORMAT:
        raise ValueError(f"meta format is {meta['format']!r}, this writer writes {FORMAT}")

    png.write_png(folder / RGB_FILE, rgb)
    png.write_png(folder / INSTANCES_FILE, instances.astype(np.uint16))
    exr.write_exr(folder / DEPTH_FILE, {"glass": glass_depth, "scene": scene_depth})
    exr.write_exr(folder / CENTERNESS_FILE, {"C": centerness})
    if rgb_linear is not None:
        rgb_linear = np.asarray(rgb_linear)
        _check_image("rgb_linear", rgb_linear, (height, width, 3))
        exr.write_exr(folder / RGB_LINEAR_FILE, {c: rgb_linear[..., i] for i, c in enumerate("RGB")})
    plane_dicts = [_ordered(plane, PLANE_KEYS) for plane in planes]
    jsonio.write_json(folder / PLANES_FILE, {"planes": plane_dicts})
    jsonio.write_json(folder / CAMERA_FILE, _ordered(camera, CAMERA_KEYS))
    jsonio.write_json(folder / META_FILE, _ordered({**meta, "format": FORMAT}, META_KEYS))


def camera_record(K: np.ndarray, world_to_camera: np.ndarray, width: int, height: int, fov_x_deg: float) -> dict:
    """camera.json: K (3, 3) and world_to_camera (4, 4) of the image as stored, its size, fov_x_deg."""
    return {
        "K": K.tolist(),
        "width": width,
        "height": height,
        "world_to_camera": world_to_camera.tolist(),
        "fov_x_deg": float(fov_x_deg),
    }


def meta_record(*, index: int, seed: int, config_sha256: str, scene_family: str, render: dict,
                lighting, environment, sensor: dict, info: dict) -> dict:
    """meta.json of rendered sample `index` of the run with seed `seed` and configuration hash
    `config_sha256`: the scene's family, lighting, environment and builder `info`, the `render`
    settings that made its pixels, the `sensor` effects drawn ({} for none), and versions."""
    return {
        "format": FORMAT,
        "index": index,
        "seed": seed,
        "scene": scene_family,
        "config_sha256": config_sha256,
        "render": render,
        "lighting": lighting,
        "environment": environment,
        "sensor": sensor,
        "info": info,
        "versions": {"synthglass": __version__, "format": FORMAT},
    }


_TEMPORARY_PREFIX = ".tmp-"


@contextmanager
def new_sample_folder(run_dir: Path | str, index: int) -> Iterator[Path]:
    """A temporary folder in `run_dir` to write sample `index` into; when the block ends, its
    files are synced to disk and it is renamed to `<run>/<index:06d>`, so a sample folder exists
    only when complete. It is removed if the block raises. Its name says which host and process
    write it (`temporary_folders`)."""
    run_dir = Path(run_dir)
    final = sample_folder(run_dir, index)
    temporary = run_dir / f"{_TEMPORARY_PREFIX}{int(index):06d}-{socket.gethostname()}-{os.getpid()}"
    if temporary.exists():
        shutil.rmtree(temporary)
    temporary.mkdir()
    try:
        yield temporary
        _fsync_tree(temporary)
        try:
            os.rename(temporary, final)
        except OSError:
            if not final.is_dir():
                raise
            # Another job finished the same sample first; its bytes are the same as ours.
            shutil.rmtree(temporary)
        _fsync_dir(run_dir)
    except BaseException:
        shutil.rmtree(temporary, ignore_errors=True)
        raise


def temporary_folders(run_dir: Path | str) -> Iterator[tuple[Path, str, int | None]]:
    """(folder, host, pid) of every half-written sample folder of `new_sample_folder` in
    `run_dir` (pid None when its name does not end in one)."""
    for path in Path(run_dir).glob(f"{_TEMPORARY_PREFIX}*"):
        parts = path.name.split("-")
        pid_text = parts[-1]
        yield path, "-".join(parts[2:-1]), int(pid_text) if pid_text.isdigit() else None


def _fsync_tree(folder: Path) -> None:
    for path in folder.rglob("*"):
        if path.is_file():
            with open(path, "rb") as handle:
                os.fsync(handle.fileno())
    _fsync_dir(folder)


def _fsync_dir(folder: Path) -> None:
    descriptor = os.open(folder, os.O_RDONLY)
    try:
        os.fsync(descriptor)
    finally:
        os.close(descriptor)


# ----------------------------------------------------------------------------- reading


def _finite_array(path: Path, value, shape: tuple[int, ...], what: str) -> np.ndarray:
    try:
        array = np.array(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise DataError(f"{path}: {what} is not a numeric array") from None
    if array.shape != shape or not np.all(np.isfinite(array)):
        raise DataError(f"{path}: {what} must be a finite {shape} array, got shape {array.shape}")
    return array


def _read_camera(path: Path) -> dict:
    camera = jsonio.read_json(path)
    if not isinstance(camera, dict) or any(key not in camera for key in ("K", "width", "height")):
        raise DataError(f"{path}: expected an object with K, width, height")
    camera = dict(camera)
    camera["K"] = _finite_array(path, camera["K"], (3, 3), "K")
    if "world_to_camera" in camera:
        camera["world_to_camera"] = _finite_array(path, camera["world_to_camera"], (4, 4), "world_to_camera")
    for key in ("width", "height"):
        if not isinstance(camera[key], int) or camera[key] <= 0:
            raise DataError(f"{path}: {key} must be a positive integer, got {camera[key]!r}")
    return camera


def _read_planes(path: Path) -> list[dict]:
    content = jsonio.read_json(path)
    if not isinstance(content, dict) or not isinstance(content.get("planes"), list):
        raise DataError(f"{path}: expected an object with a list 'planes'")
    seen = set()
    for position, plane in enumerate(content["planes"]):
        where = f"{path}: plane #{position}"
        integer_ids = isinstance(plane, dict) and all(
            isinstance(plane.get(key), int) for key in ("id", "plane_id")
        )
        if not integer_ids:
            raise DataError(f"{where}: needs integer 'id' and 'plane_id'")
        if plane["id"] < 1 or plane["plane_id"] < 1 or plane["id"] in seen:
            raise DataError(f"{where}: ids must be unique and >= 1 "
                            f"(id {plane['id']}, plane_id {plane['plane_id']})")
        seen.add(plane["id"])
        normal = _finite_array(path, plane.get("normal"), (3,), f"plane id {plane['id']} normal")
        if np.linalg.norm(normal) < 1e-12:
            raise DataError(f"{path}: plane id {plane['id']} has a zero normal")
        _finite_array(path, plane.get("d"), (), f"plane id {plane['id']} d")
    return content["planes"]


def read_sample(folder: Path | str, check: bool = True) -> NativeSample:
    """Read one sample folder; DataError naming the file for anything missing or bad.

    check=False (a run already validated, e.g. by `synthglass validate`) reads the same arrays
    without the consistency checks: the meta.json format, finite K and planes, unique pane ids,
    image sizes against camera.json, and pane ids without a plane. A bad sample then fails with
    whatever error it causes, or is read as it is."""
    folder = Path(folder)
    if not check:
        camera = dict(jsonio.read_json(folder / CAMERA_FILE))
        for key, shape in (("K", (3, 3)), ("world_to_camera", (4, 4))):
            if key in camera:
                camera[key] = np.asarray(camera[key], dtype=np.float64).reshape(shape)
        depth = exr.read_exr(folder / DEPTH_FILE, required=("glass", "scene"))
        rgb_linear = None
        if (folder / RGB_LINEAR_FILE).is_file():
            channels = exr.read_exr(folder / RGB_LINEAR_FILE, required=("R", "G", "B"))
            rgb_linear = np.stack([channels[c] for c in "RGB"], axis=-1)
        return NativeSample(
            folder=folder,
            rgb=png.read_rgb(folder / RGB_FILE),
            instances=png.read_gray16(folder / INSTANCES_FILE),
            glass_depth=depth["glass"],
            scene_depth=depth["scene"],
            centerness=exr.read_exr(folder / CENTERNESS_FILE, required=("C",))["C"],
            planes=jsonio.read_json(folder / PLANES_FILE)["planes"],
            camera=camera,
            meta=jsonio.read_json(folder / META_FILE),
            rgb_linear=rgb_linear,
        )
    if not folder.is_dir():
        raise DataError(f"{folder}: sample folder is missing")
    for name in REQUIRED_FILES:
        if not (folder / name).is_file():
            raise DataError(f"{folder / name}: file is missing")
    meta = jsonio.read_json(folder / META_FILE)
    if not isinstance(meta, dict) or meta.get("format") != FORMAT:
        found = meta.get("format") if isinstance(meta, dict) else None
        raise DataError(f"{folder / META_FILE}: format is {found!r}, expected {FORMAT!r}")
    camera = _read_camera(folder / CAMERA_FILE)
    shape = (camera["height"], camera["width"])
    planes = _read_planes(folder / PLANES_FILE)

    rgb = png.read_rgb(folder / RGB_FILE)
    instances = png.read_gray16(folder / INSTANCES_FILE)
    depth = exr.read_exr(folder / DEPTH_FILE, required=("glass", "scene"))
    centerness = exr.read_exr(folder / CENTERNESS_FILE, required=("C",))["C"]
    rgb_linear = None
    if (folder / RGB_LINEAR_FILE).is_file():
        channels = exr.read_exr(folder / RGB_LINEAR_FILE, required=("R", "G", "B"))
        rgb_linear = np.stack([channels[c] for c in "RGB"], axis=-1)
    for name, array in (
        (RGB_FILE, rgb[..., 0]),
        (INSTANCES_FILE, instances),
        (DEPTH_FILE, depth["glass"]),
        (CENTERNESS_FILE, centerness),
        (RGB_LINEAR_FILE, None if rgb_linear is None else rgb_linear[..., 0]),
    ):
        if array is not None and array.shape != shape:
            raise DataError(f"{folder / name}: image is {array.shape[1]}x{array.shape[0]}, "
                            f"{CAMERA_FILE} says {shape[1]}x{shape[0]}")
    pane_ids = {plane["id"] for plane in planes}
    missing = sorted(set(np.unique(instances).tolist()) - {0} - pane_ids)
    if missing:
        raise DataError(f"{folder / INSTANCES_FILE}: pane id(s) {missing} have no plane in {PLANES_FILE}")
    return NativeSample(
        folder=folder,
        rgb=rgb,
        instances=instances,
        glass_depth=depth["glass"],
        scene_depth=depth["scene"],
        centerness=centerness,
        planes=planes,
        camera=camera,
        meta=meta,
        rgb_linear=rgb_linear,
    )


# ----------------------------------------------------------------------------- runs


def list_samples(run_dir: Path | str) -> list[int]:
    """Sorted indices of the complete sample folders of a run (6-digit names; `.tmp-*` ignored)."""
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise DataError(f"{run_dir}: run folder is missing")
    return sorted(
        int(entry.name) for entry in run_dir.iterdir() if entry.is_dir() and _SAMPLE_NAME.match(entry.name)
    )


@dataclass(eq=False)
class RunRecords:
    """The union of a run's manifests: finished records by index, and all failure records.

    When one index is finished in several manifests (a re-render), the record of the manifest
    file last in name order wins.
    """

    finished: dict[int, dict]
    failures: list[dict]


def _read_jsonl(path: Path) -> list[dict]:
    text = path.read_text(encoding="utf-8")
    lines = text.split("\n")
    records = []
    for number, line in enumerate(lines, start=1):
        if not line.strip():
            continue
        try:
            record = json.loads(line)
        except json.JSONDecodeError:
            if number == len(lines) and not text.endswith("\n"):
                break  # a job killed while appending leaves a partial last line: not a record
            raise DataError(f"{path}: line {number} is not valid JSON") from None
        if not isinstance(record, dict) or not isinstance(record.get("index"), int):
            raise DataError(f"{path}: line {number} has no integer 'index'")
        records.append(record)
    return records


def read_manifests(run_dir: Path | str) -> RunRecords:
    """Union of `<run>/manifest*.jsonl` (one JSON object with at least `index` per line) and of
    `<run>/failures*.jsonl`, as written concurrently by the shards of a render job."""
    run_dir = Path(run_dir)
    finished: dict[int, dict] = {}
    for path in sorted(run_dir.glob("manifest*.jsonl")):
        for record in _read_jsonl(path):
            finished[record["index"]] = record
    failures = [record for path in sorted(run_dir.glob("failures*.jsonl")) for record in _read_jsonl(path)]
    return RunRecords(finished=dict(sorted(finished.items())), failures=failures)
