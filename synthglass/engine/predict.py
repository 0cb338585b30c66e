"""Prediction on images: glass mask, glass depth, planes, overlay and point cloud per image.

The model runs at its training size (from the checkpoint); probability and plane maps are
resized bilinearly back to the image's own size, where everything else happens, with the
intrinsics K of the image as given: from `--camera` (a native camera.json with K, width and
height, scaled when the sizes differ; or a GS3D camera_config.json / {"fx", "fy", "cx", "cy"}
for the image as stored), from `--fov-x-deg`, or by default the real camera (fx = 1250 px at
1280 px wide, principal point at the centre) scaled to the image. Instances and planes follow
`engine.instances` (connected components, plane clustering, RANSAC fit).

Files per image `<stem>` (the image's file name stem; `<folder>_<stem>` where stems repeat):
`<stem>_mask.png` (uint8, 255 = glass), `<stem>_depth.exr` (float32
channels `glass`: z-depth in metres from each instance's fitted plane, from the per-pixel plane
on glass outside instances, 0 elsewhere; `per_pixel`: every glass pixel's own predicted plane),
`<stem>_planes.json`, `<stem>_overlay.png` (instances tinted, contours white; glass outside an
instance grey), `<stem>_glass.ply` (binary PLY: x, y, z in metres in the OpenCV camera frame and
the pixel's colour, one vertex per glass pixel with a depth).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F

from synthglass import atomic, geometry, viz
from synthglass.family_schema import REAL_FOV_X_DEG
from synthglass.data.schema import IMAGENET_MEAN, IMAGENET_STD
from synthglass.engine import distributed, evaluate
from synthglass.engine.instances import METHOD, GlassInstances, InstanceSettings, extract_instances, per_pixel_depth
from synthglass.errors import DataError, UserError
from synthglass.formats import exr, jsonio, png


def camera_matrix(width: int, height: int, camera: Path | None = None, fov_x_deg: float | None = None) -> tuple[np.ndarray, str]:
    """(K (3, 3) for a width x height image, a sentence saying where it came from)."""
    if camera is not None and fov_x_deg is not None:
        raise UserError("--camera and --fov-x-deg exclude each other")
    if fov_x_deg is not None:
        if not 1.0 <= fov_x_deg <= 179.0:
            raise UserError(f"--fov-x-deg {fov_x_deg}: allowed 1 to 179 degrees")
        return geometry.intrinsics_from_fov(width, height, fov_x_deg), f"fov_x {fov_x_deg} deg"
    if camera is None:
        K = geometry.intrinsics_from_fov(width, height, REAL_FOV_X_DEG)
        return K, f"the real camera (fov_x {REAL_FOV_X_DEG:.2f} deg, fx 1250 px at 1280 px), scaled"
    content = jsonio.read_json(camera)
    try:
        if isinstance(content, dict) and "K" in content:
            K = np.array(content["K"], dtype=np.float64)
            if K.shape != (3, 3):
                raise ValueError("K is not 3 x 3")
            if "width" in content and "height" in content:
                K = geometry.scale_intrinsics(K, width / float(content["width"]), height / float(content["height"]))
        else:
            internal = content.get("camera_internal", content) if isinstance(content, dict) else {}
            fx, fy, cx, cy = (float(internal[key]) for key in ("fx", "fy", "cx", "cy"))
            K = np.array([[fx, 0.0, cx], [0.0, fy, cy], [0.0, 0.0, 1.0]])
    except (KeyError, TypeError, ValueError) as error:
        raise DataError(f"{camera}: expected a camera.json with K (and width, height) or fx, fy, cx, cy ({error})") from None
    if not np.all(np.isfinite(K)) or K[0, 0] <= 0 or K[1, 1] <= 0:
        raise DataError(f"{camera}: intrinsics must be finite with positive focal lengths")
    return K, f"{camera}"


@torch.no_grad()
def predict_maps(model, rgb: np.ndarray, size: tuple[int, int], device: torch.device) -> tuple[np.ndarray, np.ndarray | None]:
    """(probability (H, W), plane map (3, H, W) or None) at the image's own size."""
    height, width = rgb.shape[:2]
    image = torch.from_numpy(np.ascontiguousarray(rgb.transpose(2, 0, 1))).float().div_(255.0)[None]
    shrinking = size[0] < width or size[1] < height
    image = F.interpolate(image, size=(size[1], size[0]), mode="bilinear", align_corners=False, antialias=shrinking)
    if not model.config.normalize_input:
        mean = torch.tensor(IMAGENET_MEAN).view(1, 3, 1, 1)
        std = torch.tensor(IMAGENET_STD).view(1, 3, 1, 1)
        image = (image - mean) / std
    output = evaluate.float_outputs(model(image.to(device)))

    def back(x: torch.Tensor) -> np.ndarray:
        return F.interpolate(x, size=(height, width), mode="bilinear", align_corners=False)[0].cpu().double().numpy()

    probability = np.clip(back(torch.sigmoid(output["seg_logits"]))[0], 0.0, 1.0)
    plane = back(output["plane"]) if "plane" in output else None
    return probability, plane


def write_ply(path: Path, points: np.ndarray, colors: np.ndarray) -> None:
    """Binary little-endian PLY point cloud: points (N, 3) float metres, colors (N, 3) uint8."""
    vertices = np.empty(len(points), dtype=[("x", "<f4"), ("y", "<f4"), ("z", "<f4"),
                                            ("red", "u1"), ("green", "u1"), ("blue", "u1")])
    for i, axis in enumerate("xyz"):
        vertices[axis] = points[:, i]
    for i, channel in enumerate(("red", "green", "blue")):
        vertices[channel] = colors[:, i]
    header = ("ply\nformat binary_little_endian 1.0\n"
              "comment synthglass predicted glass, OpenCV camera frame (x right, y down, z forward), metres\n"
              f"element vertex {len(points)}\nproperty float x\nproperty float y\nproperty float z\n"
              "property uchar red\nproperty uchar green\nproperty uchar blue\nend_header\n")
    atomic.write_bytes(path, header.encode("ascii") + vertices.tobytes())


def overlay(rgb: np.ndarray, result: GlassInstances) -> np.ndarray:
    """Instances tinted in their colours, glass outside any instance in grey."""
    labels = result.instances.copy()
    out = viz.glass_overlay(rgb, labels) if labels.max() > 0 else rgb.copy()
    loose = result.glass & (labels == 0)
    out[loose] = (0.5 * out[loose] + 0.5 * 160).astype(np.uint8)
    return out


def predict_image(model, payload: dict, ckpt: Path, image_path: Path, out: Path, device: torch.device,
                  camera: Path | None, fov_x_deg: float | None, settings: InstanceSettings, stem: str) -> dict:
    """Write the five files `<stem>_*` of one image; returns a short summary."""
    rgb = png.read_rgb(image_path) if image_path.suffix.lower() == ".png" else _read_other(image_path)
    height, width = rgb.shape[:2]
    K, camera_source = camera_matrix(width, height, camera, fov_x_deg)
    size = evaluate.training_size(payload, ckpt)
    probability, plane = predict_maps(model, rgb, size, device)
    plane_model = plane is not None
    if plane_model:
        result = extract_instances(probability, plane, K, settings)
    else:  # the segmentation-only model: glass, no planes, no depth
        glass = probability >= settings.threshold
        result = GlassInstances(np.zeros((height, width), np.int32), glass, np.zeros((height, width), np.float32), [])
    png.write_png(out / f"{stem}_mask.png", np.where(result.glass, 255, 0).astype(np.uint8))
    png.write_png(out / f"{stem}_overlay.png", overlay(rgb, result))
    files = [f"{stem}_mask.png", f"{stem}_overlay.png", f"{stem}_planes.json"]
    if plane_model:
        per_pixel = per_pixel_depth(plane, geometry.pixel_rays(K, width, height))
        per_pixel = np.where(result.glass & np.isfinite(per_pixel), per_pixel, 0.0)
        exr.write_exr(out / f"{stem}_depth.exr", {"glass": result.depth, "per_pixel": per_pixel})
        v, u = np.nonzero(result.depth > 0)
        rays = geometry.pixel_rays(K, width, height)[v, u]
        write_ply(out / f"{stem}_glass.ply", rays * result.depth[v, u, None], rgb[v, u])
        files += [f"{stem}_depth.exr", f"{stem}_glass.ply"]
    report = {
        "format": "synthglass-prediction/1",
        "image": str(image_path),
        "checkpoint": str(ckpt),
        "model_variant": payload["model_variant"],
        "width": width,
        "height": height,
        "K": K.tolist(),
        "camera": camera_source,
        "threshold": settings.threshold,
        "method": METHOD if plane_model else "connected glass only: the segmentation-only model predicts no planes",
        "glass_pixels": int(result.glass.sum()),
        "planes": result.planes,
    }
    jsonio.write_json(out / f"{stem}_planes.json", _finite(report))
    return {"image": str(image_path), "glass_pixels": report["glass_pixels"], "instances": len(result.planes),
            "files": files}


def _finite(value):
    if isinstance(value, dict):
        return {key: _finite(item) for key, item in value.items()}
    if isinstance(value, list):
        return [_finite(item) for item in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def _read_other(path: Path) -> np.ndarray:
    """JPEG and other formats Pillow reads, as (H, W, 3) uint8 RGB."""
    from PIL import Image

    if not path.is_file():
        raise DataError(f"{path}: file is missing")
    try:
        with Image.open(path) as image:
            return np.asarray(image.convert("RGB"), dtype=np.uint8).copy()
    except Exception as error:  # Pillow raises several types for unreadable files
        raise DataError(f"{path}: unreadable image ({error})") from None


def predict(ckpt: Path, images: list[Path], out: Path, camera: Path | None = None, fov_x_deg: float | None = None,
            device: str = "auto", settings: InstanceSettings = InstanceSettings()) -> list[dict]:
    """Predict every image into `out` (created); returns one summary per image."""
    if not images:
        raise UserError("no images given")
    stems = output_stems([Path(p) for p in images])
    context = distributed.setup(device)
    model, payload = evaluate.load_model(ckpt, context.device)
    out.mkdir(parents=True, exist_ok=True)
    return [predict_image(model, payload, ckpt, Path(path), out, context.device, camera, fov_x_deg, settings, stem)
            for path, stem in zip(images, stems)]


def output_stems(images: list[Path]) -> list[str]:
    """File name stems of the outputs: the image's stem, or `<folder>_<stem>` where stems repeat
    (e.g. the rgb.png of several render samples)."""
    stems = [path.stem for path in images]
    stems = [f"{path.parent.name}_{path.stem}" if stems.count(path.stem) > 1 else path.stem for path in images]
    duplicates = sorted({stem for stem in stems if stems.count(stem) > 1})
    if duplicates:
        raise UserError(f"several images would write outputs named {duplicates[0]!r}: rename or predict them apart")
    return stems
