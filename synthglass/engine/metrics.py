"""Evaluation metrics (paper section "Evaluation Metrics"; definitions in CONVENTIONS "Metrics").

Pure functions of one image (H x W arrays: numpy, or anything `numpy.asarray` takes, torch
tensors included, on any device) returning named dicts, and `MetricAccumulator`, the mean over
images. No torch import. `METRICS` holds one `Metric` record per metric: its flat name, title,
direction and kind, for every log, report and table.

Segmentation (`segmentation_metrics`), prediction = prob >= 0.5:
- iou = TP / (TP + FP + FN), f1 = 2 TP / (2 TP + FP + FN): 1 when ground truth and prediction are
  both empty, 0 when only the ground truth is;
- fbeta: max over thresholds k / 255, k = 0..255 (prediction = prob >= threshold) of
  (1 + b2) P R / (b2 P + R), b2 = 0.3, with the same empty rules per threshold (0 when P = R = 0);
- mae = mean |prob - gt| over all pixels;
- ber = 100 (1 - 0.5 (TP / (TP + FN) + TN / (TN + FP))), percent; a rate whose class is absent
  from the ground truth (no glass, or all glass) counts as 1 (nothing of that class to miss).
Depth (`depth_metrics`), over pixels with gt > 0; predicted depths that are not finite or not
positive are replaced by 1e-3 m first: abs_rel, mae, rmse (metres), delta1..3 = fraction with
max(z / z*, z* / z) < 1.25^k. An image without ground-truth depth gives nan for every metric,
which `MetricAccumulator` skips.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

THRESHOLD = 0.5
FBETA_SQUARED = 0.3
FBETA_THRESHOLDS = np.arange(256) / 255.0
INVALID_DEPTH_M = 1e-3

SEGMENTATION = "segmentation"
DEPTH = "depth"


@dataclass(frozen=True)
class Metric:
    """Everything said about one metric, in one place.

    key: its key in `segmentation_metrics` or `depth_metrics`; name: its flat name in logs,
    eval reports and study tables (unique: segmentation and depth both have a "mae"); title: its
    column heading; higher_is_better: which way is better (bold best values, the sign of knob
    contributions, the hardest test groups); kind: SEGMENTATION (a mean over all images) or
    DEPTH (a mean over the images with a depth label); decimals: places shown in tables.
    """

    key: str
    name: str
    title: str
    higher_is_better: bool
    kind: str
    decimals: int = 3


METRICS = (
    Metric("iou", "iou", "IoU", True, SEGMENTATION),
    Metric("f1", "f1", "F1", True, SEGMENTATION),
    Metric("fbeta", "fbeta", "max F_beta", True, SEGMENTATION),
    Metric("mae", "seg_mae", "MAE (seg)", False, SEGMENTATION),
    Metric("ber", "ber", "BER", False, SEGMENTATION, decimals=2),  # percent
    Metric("abs_rel", "abs_rel", "Abs. Rel.", False, DEPTH),
    Metric("mae", "depth_mae", "MAE (depth)", False, DEPTH),
    Metric("rmse", "rmse", "RMSE", False, DEPTH),
    Metric("delta1", "delta1", "δ1", True, DEPTH),
    Metric("delta2", "delta2", "δ2", True, DEPTH),
    Metric("delta3", "delta3", "δ3", True, DEPTH),
)
"""Every metric, segmentation first, in the order of logs, reports and tables."""
BY_NAME = {metric.name: metric for metric in METRICS}
SEGMENTATION_KEYS = tuple(metric.key for metric in METRICS if metric.kind == SEGMENTATION)
DEPTH_KEYS = tuple(metric.key for metric in METRICS if metric.kind == DEPTH)


def by_name(name: str) -> Metric:
    """The metric of a flat name; for any other name a KeyError that lists the known ones (a
    name without a record must never be ranked as if higher were better)."""
    try:
        return BY_NAME[name]
    except KeyError:
        raise KeyError(f"unknown metric {name!r}; known: {', '.join(BY_NAME)}") from None


def _image(x, name: str) -> np.ndarray:
    """One image as a float64 (H, W) array; accepts torch tensors and a leading axis of size 1."""
    if hasattr(x, "detach"):  # a torch tensor, without importing torch
        x = x.detach().cpu().numpy()
    x = np.asarray(x, dtype=np.float64)
    if x.ndim == 3 and x.shape[0] == 1:
        x = x[0]
    if x.ndim != 2:
        raise ValueError(f"{name} must be one H x W image, got shape {x.shape}")
    return x


def _pair(pred, gt, names: tuple[str, str]) -> tuple[np.ndarray, np.ndarray]:
    pred, gt = _image(pred, names[0]), _image(gt, names[1])
    if pred.shape != gt.shape:
        raise ValueError(f"{names[0]} {pred.shape} and {names[1]} {gt.shape} differ in shape")
    return pred, gt


def segmentation_metrics(prob, gt) -> dict[str, float]:
    """iou, f1, fbeta, mae, ber of a glass probability map (H, W) in [0, 1] against a 0/1 mask."""
    prob, gt = _pair(prob, gt, ("prob", "gt"))
    if not np.all(np.isfinite(prob)) or prob.min() < 0 or prob.max() > 1:
        raise ValueError("prob must be finite probabilities in [0, 1]")
    if not np.all((gt == 0) | (gt == 1)):
        raise ValueError("gt must be a 0/1 mask")
    glass = gt == 1
    predicted = prob >= THRESHOLD
    tp = float(np.sum(predicted & glass))
    fp = float(np.sum(predicted & ~glass))
    fn = float(np.sum(~predicted & glass))
    tn = float(glass.size) - tp - fp - fn
    positives, negatives = tp + fn, tn + fp
    if positives == 0:
        iou = f1 = 1.0 if fp == 0 else 0.0
    else:
        iou = tp / (tp + fp + fn)
        f1 = 2 * tp / (2 * tp + fp + fn)
    true_positive_rate = tp / positives if positives else 1.0
    true_negative_rate = tn / negatives if negatives else 1.0
    return {
        "iou": iou,
        "f1": f1,
        "fbeta": _max_fbeta(prob, glass),
        "mae": float(np.mean(np.abs(prob - gt))),
        "ber": 100.0 * (1.0 - 0.5 * (true_positive_rate + true_negative_rate)),
    }


def _max_fbeta(prob: np.ndarray, glass: np.ndarray) -> float:
    """Max F_beta over the 256 thresholds; counts of prob >= t by binary search in sorted probs."""
    on_glass = np.sort(prob[glass])
    off_glass = np.sort(prob[~glass])
    tp = on_glass.size - np.searchsorted(on_glass, FBETA_THRESHOLDS, side="left")
    fp = off_glass.size - np.searchsorted(off_glass, FBETA_THRESHOLDS, side="left")
    if on_glass.size == 0:  # empty ground truth: 1 at thresholds that predict nothing
        return float(np.max(np.where(fp == 0, 1.0, 0.0)))
    precision = np.divide(tp, tp + fp, out=np.zeros(tp.shape), where=(tp + fp) > 0)
    recall = tp / on_glass.size
    denominator = FBETA_SQUARED * precision + recall
    fbeta = np.divide(
        (1 + FBETA_SQUARED) * precision * recall, denominator,
        out=np.zeros(tp.shape), where=denominator > 0,
    )
    return float(fbeta.max())


def depth_metrics(pred, gt) -> dict[str, float]:
    """abs_rel, mae, rmse, delta1..3 of a predicted z-depth map (H, W) on pixels with gt > 0."""
    pred, gt = _pair(pred, gt, ("pred", "gt"))
    labelled = np.isfinite(gt) & (gt > 0)
    if not labelled.any():
        return {key: math.nan for key in DEPTH_KEYS}
    target = gt[labelled]
    estimate = pred[labelled]
    estimate = np.where(np.isfinite(estimate) & (estimate > 0), estimate, INVALID_DEPTH_M)
    error = estimate - target
    ratio = np.maximum(estimate / target, target / estimate)
    return {
        "abs_rel": float(np.mean(np.abs(error) / target)),
        "mae": float(np.mean(np.abs(error))),
        "rmse": float(np.sqrt(np.mean(error**2))),
        "delta1": float(np.mean(ratio < 1.25)),
        "delta2": float(np.mean(ratio < 1.25**2)),
        "delta3": float(np.mean(ratio < 1.25**3)),
    }


class MetricAccumulator:
    """Mean over images of per-image metric dicts; nan values (no label in that image) are skipped
    per key, and `counts` says how many images each mean is over."""

    def __init__(self):
        self._sums: dict[str, float] = {}
        self.counts: dict[str, int] = {}

    def add(self, metrics: dict[str, float]) -> None:
        for key, value in metrics.items():
            value = float(value)
            if math.isnan(value):
                self.counts.setdefault(key, 0)
                continue
            self._sums[key] = self._sums.get(key, 0.0) + value
            self.counts[key] = self.counts.get(key, 0) + 1

    def mean(self) -> dict[str, float]:
        """Mean per key; nan for a key that never had a value."""
        return {
            key: (self._sums[key] / count if count else math.nan) for key, count in self.counts.items()
        }
