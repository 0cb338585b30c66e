"""Transforms of the whole training sample (schema dict): every label and K change together.

- `resize`: image bilinear (antialiased when shrinking), labels nearest neighbour with pixel
  centres mapped as K maps them (source pixel floor((i + 0.5) * in / out)), K by
  geometry.scale_intrinsics; glass depth optionally recomputed from the resized plane map and K
  (exact for plane-derived labels: renders; the real data's reference loader resizes its depth
  by nearest neighbour, which `depth_from_planes=False` keeps).
- `flip`: mirrors everything; horizontal negates theta2 and mirrors cx, vertical negates theta1
  and mirrors cy (geometry.flip_angles, geometry.flip_intrinsics); d is unchanged.
- `PhotometricJitter`: brightness, contrast, saturation, gamma and noise, on the image only.
Random transforms take the numpy Generator they draw from; nothing else is random.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
import torch.nn.functional as F

from synthglass import geometry
from synthglass.data.schema import IMAGENET_MEAN, IMAGENET_STD

_PER_PIXEL = ("glass_mask", "plane_id", "plane_map", "glass_depth", "centerness", "valid", "depth_valid")


def _size(sample: dict) -> tuple[int, int]:
    """(width, height) of a sample."""
    height, width = sample["image"].shape[-2:]
    return int(width), int(height)


def flip(sample: dict, horizontal: bool) -> dict:
    """The sample mirrored left-right (horizontal) or top-bottom."""
    width, height = _size(sample)
    axis = -1 if horizontal else -2
    out = dict(sample)
    out["image"] = torch.flip(sample["image"], dims=[axis])
    for key in _PER_PIXEL:
        if key in sample:
            out[key] = torch.flip(sample[key], dims=[axis])
    plane = out["plane_map"].clone()
    theta1, theta2 = geometry.flip_angles(plane[0].double().numpy(), plane[1].double().numpy(), horizontal)
    plane[0] = torch.from_numpy(theta1).float()
    plane[1] = torch.from_numpy(theta2).float()
    out["plane_map"] = plane
    K = geometry.flip_intrinsics(sample["K"].double().numpy(), width, height, horizontal)
    out["K"] = torch.from_numpy(K).float()
    return out


def _nearest_indices(size_out: int, size_in: int) -> torch.Tensor:
    """Source index of each output pixel: the input pixel containing the output pixel's centre."""
    centres = (torch.arange(size_out, dtype=torch.float64) + 0.5) * (size_in / size_out)
    return torch.clamp(torch.floor(centres).long(), 0, size_in - 1)


def depth_from_plane_map(plane_map: np.ndarray, plane_ids: np.ndarray, K: np.ndarray) -> np.ndarray:
    """(H, W) float64 z-depth of each glass pixel from its plane (paper eq. 4), 0 elsewhere.

    plane_map (3, H, W) theta1, theta2, d; plane_ids (H, W); K (3, 3). Each plane id's parameters
    are taken from its first pixel (all its pixels hold the same values).
    """
    height, width = plane_ids.shape
    rays = geometry.pixel_rays(K, width, height)
    depth = np.zeros((height, width))
    flat_ids = plane_ids.ravel()
    for plane_id in np.unique(flat_ids):
        if plane_id == 0:
            continue
        mask = plane_ids == plane_id
        first = int(np.argmax(flat_ids == plane_id))
        theta1, theta2, offset = plane_map.reshape(3, -1)[:, first].astype(np.float64)
        normal = geometry.normal_from_angles(theta1, theta2)
        depth[mask] = geometry.depth_from_plane(normal, offset, rays[mask])
    return depth


def resize(sample: dict, width: int, height: int, depth_from_planes: bool = True) -> dict:
    """The sample at width x height (see the module docstring)."""
    old_width, old_height = _size(sample)
    if (width, height) == (old_width, old_height):
        return dict(sample)
    out = dict(sample)
    shrinking = width < old_width or height < old_height
    image = F.interpolate(sample["image"][None], size=(height, width), mode="bilinear",
                          align_corners=False, antialias=shrinking)[0]
    out["image"] = image.clamp_(0.0, 1.0) if float(sample["image"].min()) >= 0.0 else image
    rows = _nearest_indices(height, old_height)
    cols = _nearest_indices(width, old_width)
    for key in _PER_PIXEL:
        if key in sample:
            out[key] = sample[key][..., rows, :][..., cols].contiguous()
    K = geometry.scale_intrinsics(sample["K"].double().numpy(), width / old_width, height / old_height)
    out["K"] = torch.from_numpy(K).float()
    if depth_from_planes:
        exact = depth_from_plane_map(out["plane_map"].numpy(), out["plane_id"].numpy(), K)
        labelled = out["depth_valid"].numpy()
        depth = np.where(labelled, exact, out["glass_depth"].numpy()).astype(np.float32)
        out["glass_depth"] = torch.from_numpy(depth)
    return out


# ----------------------------------------------------------------------------- pipeline steps


@dataclass
class Resize:
    """Resize to the training size (default 630 x 504, the paper's)."""

    width: int = 630
    height: int = 504
    depth_from_planes: bool = True

    def __call__(self, sample: dict, rng: np.random.Generator) -> dict:
        return resize(sample, self.width, self.height, self.depth_from_planes)


@dataclass
class RandomFlip:
    """Horizontal and vertical flips, each with its probability (the reference trains with 0.5, 0.5)."""

    horizontal: float = 0.5
    vertical: float = 0.5

    def __call__(self, sample: dict, rng: np.random.Generator) -> dict:
        flip_h, flip_v = rng.random(2) < (self.horizontal, self.vertical)
        if flip_h:
            sample = flip(sample, horizontal=True)
        if flip_v:
            sample = flip(sample, horizontal=False)
        return sample


@dataclass
class PhotometricJitter:
    """Colour augmentation of `image` in [0, 1] (labels untouched): factors drawn uniformly in
    [1 - x, 1 + x] for brightness, contrast, saturation; gamma in [1 - g, 1 + g]; Gaussian noise."""

    brightness: float = 0.2
    contrast: float = 0.2
    saturation: float = 0.2
    gamma: float = 0.1
    noise_std: float = 0.01

    def __call__(self, sample: dict, rng: np.random.Generator) -> dict:
        image = sample["image"]
        spreads = (self.brightness, self.contrast, self.saturation, self.gamma)
        b, c, s, g = 1.0 + rng.uniform(-1.0, 1.0, size=4) * spreads
        image = image * float(b)
        mean = image.mean()
        image = (image - mean) * float(c) + mean
        gray = (0.299 * image[0] + 0.587 * image[1] + 0.114 * image[2])[None]
        image = (image - gray) * float(s) + gray
        image = image.clamp(0.0, 1.0) ** float(g)
        if self.noise_std > 0:
            noise = rng.normal(0.0, self.noise_std, size=tuple(image.shape)).astype(np.float32)
            image = (image + torch.from_numpy(noise)).clamp(0.0, 1.0)
        return {**sample, "image": image.float()}


@dataclass
class Normalize:
    """ImageNet normalisation of `image` (last step of every pipeline)."""

    mean: tuple[float, float, float] = IMAGENET_MEAN
    std: tuple[float, float, float] = IMAGENET_STD

    def __call__(self, sample: dict, rng: np.random.Generator) -> dict:
        mean = torch.tensor(self.mean, dtype=torch.float32)[:, None, None]
        std = torch.tensor(self.std, dtype=torch.float32)[:, None, None]
        return {**sample, "image": (sample["image"] - mean) / std}


class Compose:
    """Steps applied in order, each `step(sample, rng) -> sample`."""

    def __init__(self, steps: list) -> None:
        self.steps = list(steps)

    def __call__(self, sample: dict, rng: np.random.Generator) -> dict:
        for step in self.steps:
            sample = step(sample, rng)
        return sample

    def __repr__(self) -> str:
        return f"Compose({self.steps!r})"


def training_transform(width: int = 630, height: int = 504, flips: bool = True, photometric: bool = True,
                       depth_from_planes: bool = True) -> Compose:
    """Resize, random flips, photometric jitter, normalisation."""
    steps = [Resize(width, height, depth_from_planes)]
    if flips:
        steps.append(RandomFlip())
    if photometric:
        steps.append(PhotometricJitter())
    return Compose(steps + [Normalize()])


def evaluation_transform(width: int = 630, height: int = 504, depth_from_planes: bool = True) -> Compose:
    """Resize and normalisation only."""
    return Compose([Resize(width, height, depth_from_planes), Normalize()])
