"""What a study's trained cells must beat, measured on the same test split as the cells: an
untrained model (the base config's network at its initialisation, one per training seed) and
trivial predictors that look at no image: everything background, everything glass (its IoU is the
glass fraction), and a constant glass depth equal to the median glass depth of the target's
training split (a fronto-parallel plane at that depth everywhere, with every pixel called glass).

They are evaluated by the same code as the cells (`engine.evaluate.image_records`), so their
numbers mean the same. `baselines.json` in the study folder caches them, keyed by what decides
them.
"""

from __future__ import annotations

import json
from pathlib import Path

import torch
from torch import nn

from synthglass import atomic
from synthglass.engine import distributed
from synthglass.identity import config_digest
from synthglass.study.recipes import BASELINE_TITLES

UNTRAINED, BACKGROUND, GLASS, MEDIAN_DEPTH = BASELINE_TITLES  # names and titles: study.recipes
RECORD_FORMAT = "synthglass-study-baselines/1"
_LOGIT = 30.0  # sigmoid(30) = 1 - 1e-13: a certain prediction


class ConstantPredictor(nn.Module):
    """The model interface with no model: glass logits of +-30 everywhere and, with `depth_m`, the
    plane (theta1, theta2, d) = (0, 0, depth_m), i.e. n = (0, 0, -1), whose z-depth is depth_m at
    every pixel (CONVENTIONS "Planes")."""

    def __init__(self, glass: bool, depth_m: float | None = None):
        super().__init__()
        self.glass, self.depth_m = glass, depth_m

    def forward(self, images: torch.Tensor) -> dict:
        batch, _, height, width = images.shape
        logits = torch.full((batch, 1, height, width), _LOGIT if self.glass else -_LOGIT, device=images.device)
        output = {"seg_logits": logits}
        if self.depth_m is not None:
            plane = torch.zeros(batch, 3, height, width, device=images.device)
            plane[:, 2] = self.depth_m
            output["plane"] = plane
        return output


def _split(root: Path, split: str, width: int, height: int, val_fraction: float, test_fraction: float = 0.0):
    """One split of a GS3D root or a render run (a run split as training splits it with
    `data.native_test_fraction` = test_fraction)."""
    from synthglass.engine import loaders  # deferred: loads timm and torchvision

    kind = loaders.detect_kind(root)
    return loaders.evaluation_dataset(kind, root, split, width, height, test_fraction, val_fraction)[0]


def median_glass_depth(target: Path, width: int, height: int, val_fraction: float, test_fraction: float = 0.0) -> float:
    """Median z-depth (m) over the labelled glass pixels of the training split of `target` (a GS3D
    root or a render run)."""
    dataset = _split(target, "train", width, height, val_fraction, test_fraction)
    depths = []
    for index in range(len(dataset)):
        item = dataset[index]
        valid = item["depth_valid"].bool() & (item["glass_mask"] > 0.5)
        depths.append(item["glass_depth"][valid].double())
    values = torch.cat(depths) if depths else torch.zeros(0)
    if values.numel() == 0:
        return float("nan")
    return float(values.median())


def evaluate_predictor(model: nn.Module, target: Path, width: int, height: int, batch_size: int,
                       val_fraction: float, device: torch.device, split: str = "test",
                       test_fraction: float = 0.0) -> dict:
    """{"metrics": means over the images of `split`, "test_images": their number} of a model or a
    ConstantPredictor, by the evaluation code of the cells."""
    from synthglass.engine import evaluate, loaders  # deferred: loads timm and torchvision

    dataset = _split(target, split, width, height, val_fraction, test_fraction)
    batches = loaders.ShardBatches(len(dataset), batch_size, 0, 1)
    loader = loaders.loader(dataset, batches, 0, False)
    records, _, _ = evaluate.image_records(model.to(device), loader, device)
    return {"metrics": evaluate.mean_metrics(records), "test_images": len(records)}


def study_baselines(folder: Path, target: Path, target_identity: dict, train_base: dict, seeds: list[int],
                    batch_size: int, device: str = "cpu") -> list[dict]:
    """[{"name", "seed", "metrics", "test_images", ...}] of every baseline, read from
    `folder/baselines.json` when it was made for the same target, model, size and seeds, else
    measured (seconds: a forward pass per seed over the test split) and written there."""
    from synthglass.engine.train_config import config_from_dict  # deferred: loads timm and torchvision
    from synthglass.model import network  # deferred: loads timm and torchvision

    config = config_from_dict(train_base, "the study's training base")
    width, height, val_fraction = config.data.width, config.data.height, config.data.val_fraction
    identity = {"target": target_identity, "model": train_base["model"], "size": [width, height],
                "val_fraction": val_fraction, "seeds": list(seeds)}
    path = folder / "baselines.json"
    key = config_digest(identity, 16)
    if path.is_file():
        saved = json.loads(path.read_text(encoding="utf-8"))
        if saved.get("identity_sha") == key:
            return saved["baselines"]
    torch_device = distributed.setup(device).device  # "auto" resolved as for `synthglass eval`
    median = median_glass_depth(target, width, height, val_fraction)
    rows = []
    for seed in seeds:
        torch.manual_seed(seed)  # as the trainer seeds its initial weights
        model = network.MonoGlass3D(config.model.resolved())
        rows.append({"name": UNTRAINED, "seed": seed,
                     **evaluate_predictor(model, target, width, height, batch_size, val_fraction, torch_device)})
    for name, predictor in ((BACKGROUND, ConstantPredictor(glass=False)), (GLASS, ConstantPredictor(glass=True)),
                            (MEDIAN_DEPTH, ConstantPredictor(glass=True, depth_m=median))):
        row = {"name": name, "seed": 0,
               **evaluate_predictor(predictor, target, width, height, batch_size, val_fraction, torch_device)}
        if name == MEDIAN_DEPTH:
            row["depth_m"] = median
        rows.append(row)
    folder.mkdir(parents=True, exist_ok=True)
    record = {"format": RECORD_FORMAT, "identity_sha": key, "identity": identity, "baselines": rows}
    atomic.write_text(path, json.dumps(record, indent=1, sort_keys=True, allow_nan=True) + "\n")
    return rows
