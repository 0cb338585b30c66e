"""Metrics against numbers worked out by hand (CONVENTIONS "Metrics")."""

from __future__ import annotations

import math

import numpy as np
import pytest

from synthglass.engine import metrics as engine_metrics
from synthglass.engine.metrics import MetricAccumulator, depth_metrics, segmentation_metrics

# 2 x 3 image: glass in the first two pixels of the top row.
GT = np.array([[1, 1, 0], [0, 0, 0]])
PROB = np.array([[0.9, 0.4, 0.6], [0.1, 0.0, 0.2]])


def test_segmentation_metrics_by_hand():
    # Predicted (prob >= 0.5): [[1, 0, 1], [0, 0, 0]] -> TP = 1, FP = 1, FN = 1, TN = 3.
    metrics = segmentation_metrics(PROB, GT)
    assert metrics["iou"] == pytest.approx(1 / 3)  # 1 / (1 + 1 + 1)
    assert metrics["f1"] == pytest.approx(0.5)  # 2 / (2 + 1 + 1)
    assert metrics["mae"] == pytest.approx((0.1 + 0.6 + 0.6 + 0.1 + 0.0 + 0.2) / 6)
    assert metrics["ber"] == pytest.approx(100 * (1 - 0.5 * (1 / 2 + 3 / 4)))  # 37.5
    # F_beta (b2 = 0.3) per threshold band; glass probs {0.9, 0.4}, others {0.6, 0.2, 0.1, 0}:
    # t in (0.6, 0.9]: P = 1, R = 1/2 -> 1.3 * 0.5 / (0.3 + 0.5) = 0.8125 (the maximum);
    # t in (0.2, 0.4]: P = 2/3, R = 1 -> 1.3 * 2/3 / (0.2 + 1) = 0.7222; (0.4, 0.6]: 0.5.
    assert metrics["fbeta"] == pytest.approx(0.8125)


def test_perfect_prediction():
    metrics = segmentation_metrics(GT.astype(float), GT)
    assert metrics == pytest.approx({"iou": 1.0, "f1": 1.0, "fbeta": 1.0, "mae": 0.0, "ber": 0.0})


def test_empty_ground_truth_rules():
    empty = np.zeros((2, 3))
    nothing = segmentation_metrics(np.full((2, 3), 0.2), empty)
    assert nothing["iou"] == nothing["f1"] == nothing["fbeta"] == 1.0
    assert nothing["ber"] == 0.0  # no glass to miss, no background wrongly called glass
    assert nothing["mae"] == pytest.approx(0.2)
    # One pixel predicted glass: IoU = F = 0; BER = 100 (1 - 0.5 (1 + 5/6)).
    some = segmentation_metrics(np.array([[0.7, 0, 0], [0, 0, 0]]), empty)
    assert some["iou"] == some["f1"] == 0.0
    assert some["ber"] == pytest.approx(100 * (1 - 0.5 * (1 + 5 / 6)))
    # Max F over thresholds: above 0.7 nothing is predicted, which scores 1.
    assert some["fbeta"] == 1.0
    # Glass present but nothing predicted: 0.
    assert segmentation_metrics(np.zeros((2, 3)), GT)["iou"] == 0.0


def test_segmentation_input_checks():
    with pytest.raises(ValueError, match="0/1"):
        segmentation_metrics(PROB, GT * 255)
    with pytest.raises(ValueError, match=r"\[0, 1\]"):
        segmentation_metrics(PROB * 2, GT)
    with pytest.raises(ValueError, match="differ in shape"):
        segmentation_metrics(PROB[:, :2], GT)


def test_depth_metrics_by_hand():
    gt = np.array([[2.0, 0.0, 4.0], [1.0, 5.0, 0.0]])
    pred = np.array([[2.5, 9.0, 3.0], [-1.0, np.nan, 7.0]])
    # Labelled pixels (gt > 0): (2.5, 2), (3, 4), (-1 -> 1e-3, 1), (nan -> 1e-3, 5).
    errors = np.array([0.5, 1.0, 1 - 1e-3, 5 - 1e-3])
    metrics = depth_metrics(pred, gt)
    assert metrics["abs_rel"] == pytest.approx((0.5 / 2 + 1 / 4 + (1 - 1e-3) / 1 + (5 - 1e-3) / 5) / 4)
    assert metrics["mae"] == pytest.approx(errors.sum() / 4)
    assert metrics["rmse"] == pytest.approx(math.sqrt((errors**2).sum() / 4))
    # Ratios max(z/z*, z*/z): 1.25 (not < 1.25), 4/3, 1000, 5000.
    assert metrics["delta1"] == 0.0
    assert metrics["delta2"] == pytest.approx(2 / 4)
    assert metrics["delta3"] == pytest.approx(2 / 4)


def test_depth_metrics_without_labels_are_nan():
    metrics = depth_metrics(np.ones((2, 2)), np.zeros((2, 2)))
    assert all(math.isnan(value) for value in metrics.values())


def test_accumulator_averages_over_images_and_skips_nan():
    accumulator = MetricAccumulator()
    accumulator.add({"iou": 0.5, "abs_rel": 0.2})
    accumulator.add({"iou": 1.0, "abs_rel": math.nan})
    accumulator.add({"iou": 0.0, "abs_rel": 0.4})
    assert accumulator.mean() == pytest.approx({"iou": 0.5, "abs_rel": 0.3})
    assert accumulator.counts == {"iou": 3, "abs_rel": 2}


def test_torch_tensors_are_accepted():
    torch = pytest.importorskip("torch")
    from_tensors = segmentation_metrics(torch.tensor(PROB)[None], torch.tensor(GT, dtype=torch.bool))
    assert from_tensors == pytest.approx(segmentation_metrics(PROB, GT))


def test_every_metric_has_one_record_whose_direction_its_definition_bears_out():
    records = engine_metrics.METRICS
    assert len({m.name for m in records}) == len(records)
    good_seg, poor_seg = segmentation_metrics(PROB > 0.5, GT), segmentation_metrics(1.0 - PROB, GT)
    depth = np.array([[2.0, 3.0, 0.0], [4.0, 5.0, 6.0]])
    good_depth, poor_depth = depth_metrics(depth * 1.05, depth), depth_metrics(depth * 2.0, depth)
    kinds = {engine_metrics.SEGMENTATION: (good_seg, poor_seg), engine_metrics.DEPTH: (good_depth, poor_depth)}
    for kind, (good, poor) in kinds.items():
        assert [m.key for m in records if m.kind == kind] == list(good)
    for metric in records:
        good, poor = kinds[metric.kind]
        assert good[metric.key] != poor[metric.key], metric.name
        assert (good[metric.key] > poor[metric.key]) == metric.higher_is_better, metric.name
    assert engine_metrics.by_name("depth_mae").kind == engine_metrics.DEPTH
    with pytest.raises(KeyError, match="seg_mae"):
        engine_metrics.by_name("accuracy")
