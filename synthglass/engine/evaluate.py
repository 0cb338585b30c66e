"""Evaluation: per-image metrics of a model over a dataset, their means overall and per group,
the validation pass of training, and the `synthglass eval` report.

Predicted depth is the z-depth of each pixel's own predicted plane (paper eq. 4 with eq. 2's
sign, z = -d / (n . r), r = K^-1 [u, v, 1]^T with the batch's K), evaluated on ground-truth
glass pixels with a depth label; segmentation uses sigmoid(seg_logits). Metric definitions are
those of `synthglass.engine.metrics` (CONVENTIONS "Metrics").
"""

from __future__ import annotations

import contextlib
import datetime
import math
from pathlib import Path

import torch

from synthglass.engine import metrics
from synthglass.engine import checkpoint as checkpoints
from synthglass.engine import loaders
from synthglass.engine import distributed
from synthglass.engine.losses import LossConfig, monoglass3d_loss
from synthglass.errors import UserError
from synthglass.formats import jsonio
from synthglass.model import network, plane_ops

# Flat names of the metrics by their keys in the per-image dicts (metrics.METRICS).
SEGMENTATION_NAMES = {m.key: m.name for m in metrics.METRICS if m.kind == metrics.SEGMENTATION}
DEPTH_NAMES = {m.key: m.name for m in metrics.METRICS if m.kind == metrics.DEPTH}


def plane_depth(plane: torch.Tensor, K: torch.Tensor) -> torch.Tensor:
    """(B, H, W) float64 z-depth of each pixel's plane; inf or negative where the plane is
    parallel to the ray or behind the camera (the metrics count those as 1e-3 m)."""
    batch, _, height, width = plane.shape
    plane = plane.double()
    normal, offset = plane_ops.plane_map_to_normal_offset(plane)
    rays = plane_ops.pixel_rays(K.double(), height, width)
    return -offset / (normal * rays).sum(-1)


def autocast(device: torch.device, amp: str):
    """Mixed precision context for the forward pass: bf16 or fp16 on CUDA, nothing on CPU."""
    if device.type != "cuda" or amp == "off":
        return contextlib.nullcontext()
    dtype = amp_dtype(amp)
    return torch.autocast(device_type="cuda", dtype=dtype)


def amp_dtype(amp: str) -> torch.dtype:
    if amp == "bf16" or (amp == "auto" and torch.cuda.is_bf16_supported()):
        return torch.bfloat16
    return torch.float16


def float_outputs(output: dict) -> dict:
    """The model's outputs in float32 (losses and plane geometry are computed in float32)."""
    def cast(x):
        if isinstance(x, torch.Tensor):
            return x.float()
        if isinstance(x, list):
            return [cast(item) for item in x]
        return x
    return {key: cast(value) for key, value in output.items()}


def to_device(batch: dict, device: torch.device) -> dict:
    return {key: value.to(device, non_blocking=True) if isinstance(value, torch.Tensor) else value
            for key, value in batch.items()}


@torch.no_grad()
def image_records(model: torch.nn.Module, loader, device: torch.device, amp: str = "off",
                  loss_config: LossConfig | None = None) -> tuple[list[dict], float, int]:
    """Per-image metric records over a loader, and the summed batch loss and image count.

    A record: {"name", "source", "index", "iou", "f1", "fbeta", "seg_mae", "ber"} plus the depth
    metrics (nan where the image has no depth label) when the model predicts planes. The loss
    sum is sum over batches of (batch total loss x batch size); 0 when loss_config is None.
    """
    model.eval()
    records, loss_sum, count = [], 0.0, 0
    for batch in loaders.batches_of(loader):
        batch = to_device(batch, device)
        with autocast(device, amp):
            output = model(batch["image"])
        output = float_outputs(output)
        size = batch["image"].shape[0]
        if loss_config is not None:
            loss_sum += float(monoglass3d_loss(output, batch, loss_config)["total"]) * size
        count += size
        # A diverged model (NaN logits) is scored as predicting no glass rather than crashing.
        prob = torch.nan_to_num(torch.sigmoid(output["seg_logits"][:, 0]), nan=0.0).cpu()
        gt_mask = batch["glass_mask"].cpu()
        depth = plane_depth(output["plane"], batch["K"]).cpu() if "plane" in output else None
        gt_depth = torch.where(batch["depth_valid"], batch["glass_depth"], 0.0).cpu()
        for i in range(size):
            record = {"name": batch["name"][i], "source": batch["source"][i]}
            for key, value in metrics.segmentation_metrics(prob[i], gt_mask[i]).items():
                record[SEGMENTATION_NAMES[key]] = value
            if depth is not None:
                for key, value in metrics.depth_metrics(depth[i], gt_depth[i]).items():
                    record[DEPTH_NAMES[key]] = value
            records.append(record)
    return records, loss_sum, count


METRIC_NAMES = tuple(m.name for m in metrics.METRICS)


def mean_metrics(records: list[dict]) -> dict[str, float]:
    """Mean over images of every metric (nan-skipping per key, as MetricAccumulator does)."""
    accumulator = metrics.MetricAccumulator()
    for record in records:
        accumulator.add({key: record[key] for key in METRIC_NAMES if key in record})
    return accumulator.mean()


def nested(means: dict[str, float], records: list[dict]) -> dict:
    """{"images", "segmentation": {metric keys}, "depth": {metric keys}, "depth_images"}."""
    result = {"images": len(records),
              "segmentation": {key: means.get(name, math.nan) for key, name in SEGMENTATION_NAMES.items()}}
    if any(name in means for name in DEPTH_NAMES.values()):
        result["depth"] = {key: means.get(name, math.nan) for key, name in DEPTH_NAMES.items()}
        result["depth_images"] = sum(1 for r in records if not math.isnan(r.get("abs_rel", math.nan)))
    return result


def validation_keys(labels: list[str], predict_plane: bool) -> list[str]:
    """Every key `validate` returns for sources `labels` (for checking a config's monitor)."""
    names = ["loss", *SEGMENTATION_NAMES.values(), *(DEPTH_NAMES.values() if predict_plane else ())]
    return [f"val/{name}" for name in names] + [f"val/{label}/{name}" for label in labels for name in names]


def validate(model, datasets: dict, batch_size: int, workers: int, context: distributed.Context,
             amp: str, loss_config: LossConfig) -> dict[str, float]:
    """The validation pass of training: every source's val split, sharded over processes.

    Returns flat keys "val/<source>/<metric>" and "val/<source>/loss" per source, and
    "val/<metric>", "val/loss": the mean over sources of the per-source values.
    """
    results: dict[str, float] = {}
    per_source: list[dict[str, float]] = []
    for label, dataset in datasets.items():
        batches = loaders.ShardBatches(len(dataset), batch_size, context.rank, context.world_size)
        loader = loaders.loader(dataset, batches, workers, context.device.type == "cuda")
        records, loss_sum, count = image_records(model, loader, context.device, amp, loss_config)
        totals = distributed.all_sum(torch.tensor([loss_sum, float(count)], dtype=torch.float64,
                                                  device=context.device), context).cpu()
        records = [r for shard in distributed.gather_objects(records, context) for r in shard]
        means = mean_metrics(records)
        means["loss"] = float(totals[0] / max(totals[1], 1.0))
        per_source.append(means)
        results.update({f"val/{label}/{key}": value for key, value in means.items()})
    for key in sorted({key for means in per_source for key in means}):
        values = [means[key] for means in per_source if key in means and not math.isnan(means[key])]
        results[f"val/{key}"] = sum(values) / len(values) if values else math.nan
    return results


# ----------------------------------------------------------------------------- eval command


def load_model(path: Path | str, device: torch.device) -> tuple[network.MonoGlass3D, dict]:
    """The model of a checkpoint, rebuilt from the config saved in it, on `device`, in eval mode."""
    payload = checkpoints.load(path)
    config = checkpoints.model_config_from_dict(payload["model_config"], path)
    model = network.MonoGlass3D(config)
    try:
        model.load_state_dict(payload["model"], strict=True)
    except RuntimeError as error:
        first = str(error).strip().splitlines()[0]
        raise checkpoints.CheckpointError(f"{path}: weights do not fit the model config saved with them ({first})") from None
    return model.to(device).eval(), payload


def training_size(payload: dict, path) -> tuple[int, int]:
    """(width, height) the checkpoint's model was trained at."""
    try:
        data = payload["train_config"]["data"]
        return int(data["width"]), int(data["height"])
    except (KeyError, TypeError, ValueError):
        raise checkpoints.CheckpointError(f"{path}: checkpoint has no training image size (train_config.data)") from None


def evaluate_checkpoint(ckpt: Path, data_dir: Path, split: str = "test", batch_size: int = 2,
                        workers: int = 0, device: str = "auto", amp: str = "off") -> dict:
    """The eval report of a checkpoint on one split of a render run or GS3D root: every metric of
    `synthglass.engine.metrics`, overall, per scene family (renders) or sequence (GS3D), and per
    image (`per_image`, flat metric names, to find the frames a mean hides)."""
    if split not in ("train", "val", "test", "all"):
        raise UserError(f"--split {split}: allowed train, val, test, all")
    context = distributed.setup(device)
    model, payload = load_model(ckpt, context.device)
    width, height = training_size(payload, ckpt)
    data_config = payload["train_config"].get("data", {})
    kind = loaders.detect_kind(data_dir)
    dataset, groups = loaders.evaluation_dataset(
        kind, data_dir, split, width, height,
        native_test_fraction=float(data_config.get("native_test_fraction", 0.1)),
        val_fraction=float(data_config.get("val_fraction", 0.1)),
    )
    if len(dataset) == 0:
        raise UserError(f"{data_dir}: the {split} split is empty")
    batches = loaders.ShardBatches(len(dataset), batch_size, 0, 1)
    loader = loaders.loader(dataset, batches, workers, context.device.type == "cuda")
    records, _, _ = image_records(model, loader, context.device, amp)
    for record, group in zip(records, groups):
        record["group"] = group
    by_group: dict[str, list[dict]] = {}
    for record in records:
        by_group.setdefault(record["group"], []).append(record)
    return {
        "format": "synthglass-eval/1",
        "checkpoint": str(ckpt),
        "model_variant": payload["model_variant"],
        "data": str(data_dir),
        "kind": kind,
        "split": split,
        "size": [width, height],
        "group_by": "scene family" if kind == "native" else "sequence",
        "date": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
        "overall": nested(mean_metrics(records), records),
        "groups": {group: nested(mean_metrics(items), items) for group, items in sorted(by_group.items())},
        "per_image": [{"name": record["name"], "group": record["group"],
                       **{name: record[name] for name in METRIC_NAMES if name in record}} for record in records],
    }


def write_report(report: dict, path: Path) -> None:
    """JSON with nan written as null (JSON has no nan)."""
    def clean(value):
        if isinstance(value, dict):
            return {key: clean(item) for key, item in value.items()}
        if isinstance(value, list):
            return [clean(item) for item in value]
        if isinstance(value, float) and not math.isfinite(value):
            return None
        return value
    path.parent.mkdir(parents=True, exist_ok=True)
    jsonio.write_json(path, clean(report))
