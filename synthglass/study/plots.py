"""A study's PNG plots: metric vs real fraction, vs synthetic size, what each knob buys (from
`aggregate.Group`s), and validation curves against training images seen (from runs' val.csv).
Each plot function returns False, and writes nothing, when it has nothing to draw."""

from __future__ import annotations

import csv
import math
from pathlib import Path

from synthglass.engine.metrics import by_name
from synthglass.study.aggregate import Group, contribution
from synthglass.study.recipes import BASELINE_PREFIX
from synthglass.study.recipes import title as source_title


def _pyplot():
    import matplotlib  # imported on the first plot: importing this module stays cheap

    matplotlib.use("Agg")  # files only, no display
    import matplotlib.pyplot as plt

    return plt


def _panels(plt, metrics: list[str], title: str):
    figure, axes = plt.subplots(1, len(metrics), figsize=(4.2 * len(metrics), 3.6), squeeze=False)
    figure.suptitle(title, fontsize=10)
    return figure, axes[0]


def _label(metric: str) -> str:
    better = "higher" if by_name(metric).higher_is_better else "lower"
    return f"{by_name(metric).title} ({better} is better)"


def _finish(plt, figure, path: Path) -> None:
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)


def _errorbar(axis, xs, groups: list[Group], metric: str, label: str, **style):
    means = [g.mean(metric) for g in groups]
    stds = [0.0 if math.isnan(g.std(metric)) else g.std(metric) for g in groups]
    points = [(x, m, s) for x, m, s in zip(xs, means, stds) if not math.isnan(m)]
    if not points:
        return False
    x, m, s = zip(*points)
    axis.errorbar(x, m, yerr=s, marker="o", capsize=3, label=label, **style)
    return True


_BASELINE_COLOURS = ("tab:gray", "tab:brown", "tab:olive", "tab:pink", "tab:cyan")


def plot_real_fraction(path: Path, groups: list[Group], metrics: list[str], title: str) -> bool:
    """Metric vs real fraction, one line per source; synthetic_only as a dashed level. False when
    there is nothing finished to draw."""
    by_source: dict[str, list[Group]] = {}
    for group in groups:
        by_source.setdefault(group.source, []).append(group)
    fractions = sorted({g.real_fraction for g in groups if g.real_fraction is not None})
    if not any(g.finished for g in groups) or not fractions:
        return False
    plt = _pyplot()
    figure, axes = _panels(plt, metrics, title)
    for axis, metric in zip(axes, metrics):
        for source, members in by_source.items():
            if members[0].real_fraction is None:  # trained without real data, or a baseline: one level
                level = members[0].mean(metric)
                if not math.isnan(level):
                    baseline = source.startswith(BASELINE_PREFIX)
                    colour = _BASELINE_COLOURS[sorted(by_source).index(source) % len(_BASELINE_COLOURS)]
                    axis.axhline(level, linestyle=":" if baseline else "--", color=colour if baseline else "black",
                                 linewidth=1.5 if baseline else 1.0, label=source_title(source))
                continue
            members = sorted(members, key=lambda g: g.real_fraction)
            xs = [100 * g.real_fraction for g in members]
            _errorbar(axis, xs, members, metric, source_title(source))
        axis.set_xlabel("real training data (% of the training split)")
        axis.set_ylabel(_label(metric))
        axis.set_xticks([100 * f for f in fractions])
        axis.grid(alpha=0.3)
    axes[0].legend(fontsize=7)
    _finish(plt, figure, path)
    return True


def plot_synthetic_size(path: Path, groups: list[Group], metrics: list[str], title: str) -> bool:
    """Metric vs synthetic training images, one line per source."""
    if not any(g.finished for g in groups):
        return False
    plt = _pyplot()
    figure, axes = _panels(plt, metrics, title)
    sizes = sorted({g.synthetic_size for g in groups})
    for axis, metric in zip(axes, metrics):
        for source in sorted({g.source for g in groups}):
            members = sorted((g for g in groups if g.source == source), key=lambda g: g.synthetic_size)
            xs = [g.synthetic_size for g in members]
            _errorbar(axis, xs, members, metric, source_title(source))
        if len(sizes) > 1 and sizes[-1] / sizes[0] >= 10:
            axis.set_xscale("log")
        axis.set_xlabel("synthetic training images")
        axis.set_ylabel(_label(metric))
        axis.grid(alpha=0.3)
    axes[0].legend(fontsize=7)
    _finish(plt, figure, path)
    return True


def plot_knobs(path: Path, pairs: list[tuple[str, Group, Group]], metrics: list[str], title: str) -> bool:
    """Bars: what each knob buys (see `contribution`), one bar series per source."""
    pairs = [(s, g, b) for s, g, b in pairs if g.finished and b.finished]
    if not pairs:
        return False
    plt = _pyplot()
    figure, axes = _panels(plt, metrics, title)
    knobs = list(dict.fromkeys(g.knob_off for _, g, _ in pairs))
    sources = list(dict.fromkeys(s for s, _, _ in pairs))
    width = 0.8 / len(sources)
    for axis, metric in zip(axes, metrics):
        for k, source in enumerate(sources):
            xs, heights, errors = [], [], []
            for i, knob in enumerate(knobs):
                for s, group, baseline in pairs:
                    if s == source and group.knob_off == knob:
                        value, spread = contribution(baseline, group, metric)
                        xs.append(i + (k - (len(sources) - 1) / 2) * width)
                        heights.append(0.0 if math.isnan(value) else value)
                        errors.append(0.0 if math.isnan(spread) else spread)
            axis.bar(xs, heights, width=width, yerr=errors, capsize=3,
                     label=source_title(source))
        axis.axhline(0.0, color="black", linewidth=0.8)
        axis.set_xticks(range(len(knobs)))
        axis.set_xticklabels(knobs, rotation=30, ha="right", fontsize=8)
        axis.set_ylabel(f"{by_name(metric).title} gained by the knob (+ = helps)")
        axis.grid(alpha=0.3, axis="y")
    axes[0].legend(fontsize=7)
    _finish(plt, figure, path)
    return True


def plot_learning_curves(path: Path, curves: dict[str, list[tuple[int, dict[str, float]]]], metrics: list[str],
                         title: str, levels: dict[str, dict[str, float]] | None = None) -> bool:
    """Validation metrics against training images seen, one line per run (`curves`: label ->
    [(images seen, {metric: value})], e.g. from a run's val.csv via `validation_curve`), with
    `levels` (label -> {metric: value}, e.g. trivial baselines) as dotted lines. False when there
    is no point to draw."""
    if not any(points for points in curves.values()):
        return False
    plt = _pyplot()
    figure, axes = _panels(plt, metrics, title)
    for axis, metric in zip(axes, metrics):
        for label, points in curves.items():
            xs = [images for images, values in points if not math.isnan(values.get(metric, math.nan))]
            ys = [values[metric] for _, values in points if not math.isnan(values.get(metric, math.nan))]
            if xs:
                axis.plot(xs, ys, marker=".", linewidth=1.2, label=label)
        shown: dict[float, list[str]] = {}  # levels of equal value share one line and one caption
        for label, values in (levels or {}).items():
            if not math.isnan(values.get(metric, math.nan)):
                shown.setdefault(round(values[metric], 4), []).append(label)
        for level, labels in shown.items():
            axis.axhline(level, linestyle=":", color="grey", linewidth=1.0)
            axis.annotate(", ".join(labels), (0.01, level), xycoords=("axes fraction", "data"), fontsize=6,
                          color="grey", va="bottom")
        axis.set_xlabel("training images seen")
        axis.set_ylabel(f"validation {_label(metric)}")
        axis.grid(alpha=0.3)
    axes[0].legend(fontsize=7)
    _finish(plt, figure, path)
    return True


def validation_curve(val_csv: Path, batch_size: int, prefix: str = "val/") -> list[tuple[int, dict[str, float]]]:
    """[(images seen, {metric: value})] of a training run's val.csv (`step` x `batch_size` images;
    metric names without `prefix`)."""
    rows = []
    with open(val_csv, newline="", encoding="utf-8") as handle:
        for row in csv.DictReader(handle):
            values = {}
            for key, text in row.items():
                if key.startswith(prefix) and key.count("/") == 1:
                    try:
                        values[key[len(prefix):]] = float(text)
                    except (TypeError, ValueError):
                        values[key[len(prefix):]] = math.nan
            rows.append((int(row["step"]) * batch_size, values))
    return rows
