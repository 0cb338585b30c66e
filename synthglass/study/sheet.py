"""A contact sheet of the study's test predictions: for the first frames of the target's test
split (or the frames of chosen test groups), the RGB, the ground truth (glass and glass depth)
and, for each of a few cells, the glass it predicts (probability > 0.5) and the depth of its
predicted planes on that glass. The frames are read by the evaluation code
(`engine.loaders.evaluation_dataset`) at the cells' training size, so what is shown is what was
scored.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from synthglass import atomic, viz


def _glass_tile(rgb: np.ndarray, glass: np.ndarray) -> np.ndarray:
    return viz.glass_overlay(rgb, glass.astype(np.int32))


def prediction_sheet(path: Path, target: Path, checkpoints: dict[str, Path], frames: int = 8,
                     tile_width: int = 160, test_groups: list[str] | None = None) -> Path:
    """Write the sheet of `checkpoints` (label -> best.pt) on the first `frames` test frames, or,
    with `test_groups`, on the first `frames` frames of those groups (sequences), group by group."""
    from synthglass.engine import evaluate, loaders  # deferred: loads timm and torchvision

    models = {}
    size = None
    for label, checkpoint in checkpoints.items():
        model, payload = evaluate.load_model(checkpoint, torch.device("cpu"))
        models[label] = model
        size = size or evaluate.training_size(payload, checkpoint)
    width, height = size
    dataset, groups = loaders.evaluation_dataset("gs3d", target, "test", width, height, 0.0, 0.1)
    indices = list(range(len(dataset)))
    if test_groups is not None:
        indices = [index for name in test_groups for index in indices if groups[index] == name]
    rows, names = [], []
    for index in indices[:frames]:
        item = loaders.collate([dataset[index]])
        rgb = (item["image"][0].permute(1, 2, 0).clamp(0, 1).numpy() * 255).astype(np.uint8)
        glass = item["glass_mask"][0].numpy() > 0.5
        depth = torch.where(item["depth_valid"], item["glass_depth"], 0.0)[0].numpy()
        labelled = depth[glass & (depth > 0)]
        top = float(np.percentile(labelled, 98)) if labelled.size else 1.0
        row = [rgb, _glass_tile(rgb, glass), viz.colorize(depth, 0.0, top, "turbo", mask=glass)]
        for model in models.values():
            with torch.no_grad():
                output = evaluate.float_outputs(model(item["image"]))
            predicted = torch.sigmoid(output["seg_logits"])[0, 0].numpy() > 0.5
            row.append(_glass_tile(rgb, predicted))
            plane_depth = evaluate.plane_depth(output["plane"], item["K"])[0].numpy()
            row.append(viz.colorize(np.nan_to_num(plane_depth, nan=0.0, posinf=0.0, neginf=0.0), 0.0, top,
                                    "turbo", mask=predicted))
        rows.append(row)
        names.append(str(item["name"][0]))
    titles = ["RGB", "ground truth glass", "ground truth depth"]
    for label in models:
        titles += [f"{label}: glass", f"{label}: depth"]
    sheet = viz.contact_sheet(rows, names, titles, tile_width=tile_width)
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic.replacing(path, suffix=".tmp.png") as temporary:
        sheet.save(temporary)
    return path
