"""The outputs of a domain-gap study: results.csv (one row per cell and seed), results_by_group.csv
(the same per test group), results.md (tables like the paper's, mean ± standard deviation over
seeds, the best value per column in bold; the hardest test groups) and PNG plots (metric vs real
fraction, vs synthetic size, knob contributions).

Everything here works on plain row dicts (`CellRow`), so it is tested with made-up metrics.
"""

from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass, field
from pathlib import Path

from synthglass import atomic
from synthglass.engine.metrics import DEPTH, by_name
from synthglass.study.sources import BASELINE_PREFIX
from synthglass.study.sources import title as source_title

CSV_FIELDS = ("cell_id", "group_id", "source", "real_fraction", "synthetic_size", "knob_off", "mix_ratio",
              "seed", "target", "status", "error", "train_steps", "train_seconds", "pretrain_seconds",
              "eval_seconds", "test_images", "checkpoint", "config")


@dataclass
class CellRow:
    """One cell (one seed) as the outputs show it; metrics empty unless status is finished."""

    cell_id: str
    group_id: str
    source: str
    seed: int
    real_fraction: float | None = None
    synthetic_size: int | None = None
    knob_off: str | None = None
    mix_ratio: float | None = None
    status: str = "pending"
    """finished, failed or pending (not run yet)."""
    error: str = ""
    metrics: dict[str, float] = field(default_factory=dict)
    info: dict = field(default_factory=dict)
    """train_steps, train_seconds, pretrain_seconds, eval_seconds, test_images, checkpoint, config."""
    test_groups: dict[str, dict[str, float]] = field(default_factory=dict)
    """Per test group of the eval report (a GS3D sequence, a render family): the flat metrics, and
    "images" and "depth_images" (how many images each kind of metric is a mean over)."""


def _text(value) -> str:
    if value is None:
        return ""
    if isinstance(value, float):
        return "nan" if math.isnan(value) else repr(value)
    return str(value)


def _cell_fields(row: CellRow) -> dict:
    """The fields that say which cell and seed a CSV line is about."""
    return {"cell_id": row.cell_id, "group_id": row.group_id, "source": row.source,
            "real_fraction": row.real_fraction, "synthetic_size": row.synthetic_size,
            "knob_off": row.knob_off, "mix_ratio": row.mix_ratio, "seed": row.seed}


def _write_csv_lines(path: Path, header: list[str], lines: list[list[str]]) -> None:
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(header)
    writer.writerows(lines)
    _write_text(path, buffer.getvalue())


def write_csv(path: Path, rows: list[CellRow], metric_names: list[str], target: str) -> None:
    """results.csv: the fields of CSV_FIELDS, then every metric (empty unless finished)."""
    lines = []
    for row in rows:
        base = {**_cell_fields(row), "target": target, "status": row.status,
                "error": row.error.splitlines()[0] if row.error else "", **row.info}
        finished = row.status == "finished"
        lines.append([_text(base.get(name)) for name in CSV_FIELDS]
                     + [_text(row.metrics.get(name)) if finished else "" for name in metric_names])
    _write_csv_lines(path, list(CSV_FIELDS) + list(metric_names), lines)


GROUP_CSV_FIELDS = ("cell_id", "group_id", "source", "real_fraction", "synthetic_size", "knob_off",
                    "mix_ratio", "seed", "test_group", "images", "depth_images")


def write_group_csv(path: Path, rows: list[CellRow], metric_names: list[str]) -> None:
    """results_by_group.csv: one row per finished cell and test group, every metric."""
    lines = []
    for row in rows:
        if row.status != "finished":
            continue
        for name, scores in sorted(row.test_groups.items()):
            base = {**_cell_fields(row), "test_group": name, "images": scores.get("images"),
                    "depth_images": scores.get("depth_images")}
            lines.append([_text(base[field]) for field in GROUP_CSV_FIELDS]
                         + [_text(scores.get(metric)) for metric in metric_names])
    _write_csv_lines(path, list(GROUP_CSV_FIELDS) + list(metric_names), lines)


def _write_text(path: Path, text: str) -> None:
    atomic.write_text(path, text)


# ----------------------------------------------------------------------------- aggregation


@dataclass
class Group:
    """The seeds of one cell configuration: mean and standard deviation per metric."""

    group_id: str
    source: str
    real_fraction: float | None
    synthetic_size: int | None
    knob_off: str | None
    mix_ratio: float | None
    rows: list[CellRow]

    @property
    def finished(self) -> list[CellRow]:
        return [row for row in self.rows if row.status == "finished"]

    def mean(self, metric: str) -> float:
        values = [row.metrics.get(metric, math.nan) for row in self.finished]
        values = [v for v in values if v is not None and not math.isnan(v)]
        return sum(values) / len(values) if values else math.nan

    def std(self, metric: str) -> float:
        """Sample standard deviation over seeds (nan with fewer than two finished seeds)."""
        values = [row.metrics.get(metric, math.nan) for row in self.finished]
        values = [v for v in values if v is not None and not math.isnan(v)]
        if len(values) < 2:
            return math.nan
        mean = sum(values) / len(values)
        return math.sqrt(sum((v - mean) ** 2 for v in values) / (len(values) - 1))


def group_rows(rows: list[CellRow]) -> dict[str, Group]:
    groups: dict[str, Group] = {}
    for row in rows:
        group = groups.get(row.group_id)
        if group is None:
            group = groups[row.group_id] = Group(row.group_id, row.source, row.real_fraction,
                                                 row.synthetic_size, row.knob_off, row.mix_ratio, [])
        group.rows.append(row)
    return groups


def contributions(all_on: Group, knob_off: Group, metric: str) -> list[float]:
    """What a knob buys, per training seed finished in both groups: the metric with every knob on
    minus the metric with the knob off (the same seed, so seed-to-seed spread cancels), sign
    flipped for lower-is-better metrics, so that positive always means the knob helps."""
    on = {row.seed: row.metrics.get(metric, math.nan) for row in all_on.finished}
    off = {row.seed: row.metrics.get(metric, math.nan) for row in knob_off.finished}
    sign = 1.0 if by_name(metric).higher_is_better else -1.0
    values = [sign * (on[seed] - off[seed]) for seed in sorted(set(on) & set(off))]
    return [v for v in values if not math.isnan(v)]


def mean_and_spread(values: list[float]) -> tuple[float, float]:
    """(mean, sample standard deviation) of the values that are not nan; nan when undefined."""
    values = [v for v in values if not math.isnan(v)]
    if not values:
        return math.nan, math.nan
    mean = sum(values) / len(values)
    if len(values) < 2:
        return mean, math.nan
    return mean, math.sqrt(sum((v - mean) ** 2 for v in values) / (len(values) - 1))


def contribution(all_on: Group, knob_off: Group, metric: str) -> tuple[float, float]:
    """(mean, sample standard deviation) over seeds of `contributions`; nan when undefined."""
    return mean_and_spread(contributions(all_on, knob_off, metric))


# ----------------------------------------------------------------------------- test groups


def _images_of(scores: dict[str, float], metric: str) -> float:
    return scores.get("depth_images" if by_name(metric).kind == DEPTH else "images") or 0


def pooled(row: CellRow, metric: str, test_groups: list[str]) -> float:
    """`metric` over the test images of `test_groups` (each group's value weighted by its images, as
    the overall value is a mean over images); nan when none of them has a value."""
    total = weight = 0.0
    for name in test_groups:
        scores = row.test_groups.get(name, {})
        value, images = scores.get(metric, math.nan), _images_of(scores, metric)
        if images and not math.isnan(value):
            total, weight = total + images * value, weight + images
    return total / weight if weight else math.nan


def hardest_test_groups(groups: list[Group], metric: str, count: int) -> list[str]:
    """The `count` test groups with the worst mean of `metric` over every finished cell of `groups`
    (worst first; ties by name)."""
    values: dict[str, list[float]] = {}
    for group in groups:
        for row in group.finished:
            for name, scores in row.test_groups.items():
                value = scores.get(metric, math.nan)
                if not math.isnan(value):
                    values.setdefault(name, []).append(value)
    means = {name: sum(v) / len(v) for name, v in values.items()}
    sign = 1.0 if by_name(metric).higher_is_better else -1.0
    return sorted(means, key=lambda name: (sign * means[name], name))[:count]


def sheet_test_groups(groups: list[Group], metrics: list[str], count: int) -> list[str]:
    """The hardest test groups of every metric, taken rank by rank across the metrics (the hardest
    of each, then the second hardest of each, ...), each once: the groups a contact sheet shows."""
    ranked = [hardest_test_groups(groups, metric, count) for metric in metrics]
    chosen: list[str] = []
    for rank in range(count):
        for names in ranked:
            if rank < len(names) and names[rank] not in chosen:
                chosen.append(names[rank])
    return chosen


def hardest_groups_table(described: list[tuple[list[str], Group]], headers: list[str], metric: str,
                         count: int) -> str:
    """One row per group that has per-test-group scores; columns: its `count` hardest test groups
    on `metric`, the rest of the test split pooled, and the whole split; mean ± std over seeds.
    Empty when no group has per-test-group scores."""
    described = [(cells, g) for cells, g in described if any(row.test_groups for row in g.finished)]
    hardest = hardest_test_groups([g for _, g in described], metric, count)
    if not hardest:
        return ""
    counts: dict[str, int] = {}  # the images behind each test group's value (the same in every cell)
    for _, group in described:
        for row in group.finished:
            for name, scores in row.test_groups.items():
                counts.setdefault(name, int(_images_of(scores, metric)))
    every = sorted(counts)
    rest = [name for name in every if name not in hardest]
    columns = [f"{name} ({counts[name]})" for name in hardest]
    columns += [f"rest ({sum(counts[n] for n in rest)})", f"all ({sum(counts.values())})"]
    lines = ["| " + " | ".join(headers + columns) + " |",
             "| " + " | ".join(["---"] * len(headers) + ["---:"] * len(columns)) + " |"]
    for cells, group in described:
        values = [mean_and_spread([pooled(row, metric, names) for row in group.finished])
                  for names in [[name] for name in hardest] + [rest, every]]
        lines.append("| " + " | ".join(cells + [format_value(m, s, metric) for m, s in values]) + " |")
    return "\n".join(lines)


# ----------------------------------------------------------------------------- tables


def _decimals(metric: str) -> int:
    return by_name(metric).decimals


def _arrow(metric: str) -> str:
    return "↑" if by_name(metric).higher_is_better else "↓"


def format_value(mean: float, std: float, metric: str) -> str:
    """`0.712 ± 0.013` (3 decimals, BER in percent with 2), `0.712` for one seed, `–` for nan."""
    if math.isnan(mean):
        return "–"
    places = _decimals(metric)
    text = f"{mean:.{places}f}"
    return text if math.isnan(std) else f"{text} ± {std:.{places}f}"


def best_values(groups: list[Group], metric: str) -> float:
    """The best mean of a column, rounded as displayed (ties by display are all bold)."""
    means = [round(g.mean(metric), _decimals(metric)) for g in groups if not math.isnan(g.mean(metric))]
    if not means:
        return math.nan
    return max(means) if by_name(metric).higher_is_better else min(means)


def markdown_table(headers: list[str], described: list[tuple[list[str], Group]], metrics: list[str]) -> str:
    """A table: descriptor columns, a seeds column, one column per metric (↑/↓), best in bold."""
    arrows = [f"{by_name(m).title} {_arrow(m)}" for m in metrics]
    lines = ["| " + " | ".join(headers + ["seeds"] + arrows) + " |",
             "| " + " | ".join(["---"] * len(headers) + ["---:"] * (1 + len(metrics))) + " |"]
    groups = [group for _, group in described]
    best = {m: best_values(groups, m) for m in metrics}
    for cells, group in described:
        done, total = len(group.finished), len(group.rows)
        seeds = f"{done}" if done == total else f"{done} of {total}" + (" (failed)" if any(
            r.status == "failed" for r in group.rows) else "")
        values = []
        for metric in metrics:
            mean, std = group.mean(metric), group.std(metric)
            text = format_value(mean, std, metric)
            if not math.isnan(mean) and round(mean, _decimals(metric)) == best[metric]:
                text = f"**{text}**"
            values.append(text)
        lines.append("| " + " | ".join(cells + [seeds] + values) + " |")
    return "\n".join(lines)


def _fraction_text(fraction: float | None) -> str:
    return "–" if fraction is None else f"{100 * fraction:g} %"


def _size_text(size: int | None) -> str:
    return "–" if size is None else f"{size}"


@dataclass
class ReportTables:
    """Which groups belong to which table (filled by the orchestrator from the matrix)."""

    title: str
    target: str
    is_proxy: bool
    sources: list[Group] = field(default_factory=list)
    """Rows of the sources and real-budget table."""
    scale: list[Group] = field(default_factory=list)
    """Rows of the synthetic scale table."""
    knobs: list[tuple[str, Group, Group | None]] = field(default_factory=list)
    """Rows of the leave-one-out table: (source, group, the source's group with every knob on)."""
    notes: list[str] = field(default_factory=list)
    hardest_groups: int = 0
    """Test groups per plot metric in the hardest-test-groups section (0: no section)."""


def render_markdown(study: ReportTables, table_metrics: list[str], plot_metrics: list[str],
                    plots: dict[str, str]) -> str:
    """results.md: the title (saying when the target is a proxy), one table per part of the study."""
    lines = [f"# {study.title}", ""]
    if study.is_proxy:
        lines += [f"**Target domain: {study.target}.** Every number below is measured on the test split of "
                  "a rendered stand-in for the real dataset (a GS3D export of renders of a deliberately "
                  "different scene family and appearance). It checks the pipeline; it says nothing about "
                  "real glass.", ""]
    else:
        lines += [f"Target domain: {study.target} (the test split of the real dataset).", ""]
    lines += ["Mean ± standard deviation over training seeds; the best value of each column in bold "
              "(↑ higher is better, ↓ lower is better). Every cell selects its checkpoint on a validation "
              "split only and is evaluated on the same test split.", ""]
    if study.sources:
        lines += ["## Training sources and real-data budget", ""]
        described = [([source_title(g.source), _fraction_text(g.real_fraction),
                       _size_text(g.synthetic_size)], g) for g in study.sources]
        lines += [markdown_table(["source", "real data", "synthetic images"], described, table_metrics), ""]
        if "real_fraction" in plots:
            lines += [f"![metrics vs real fraction]({plots['real_fraction']})", ""]
    if study.scale:
        lines += ["## Synthetic scale", ""]
        described = [([source_title(g.source), _size_text(g.synthetic_size),
                       _fraction_text(g.real_fraction)], g) for g in study.scale]
        lines += [markdown_table(["source", "synthetic images", "real data"], described, table_metrics), ""]
        if "synthetic_size" in plots:
            lines += [f"![metrics vs synthetic size]({plots['synthetic_size']})", ""]
    if study.knobs:
        lines += ["## Leave-one-out randomisation", ""]
        described = [([g.knob_off or "none (all on)", source_title(g.source),
                       _fraction_text(g.real_fraction)], g) for _, g, _ in study.knobs]
        lines += [markdown_table(["knob off", "source", "real data"], described, table_metrics), ""]
        lines += ["What each knob buys (metric with every knob on minus metric with the knob off, per "
                  "training seed, then mean ± standard deviation over seeds; sign flipped for ↓ metrics: "
                  "positive = the knob helps):", ""]
        header = ["knob", "source"] + [by_name(m).title for m in plot_metrics]
        rule = ["---", "---"] + ["---:"] * len(plot_metrics)
        lines += ["| " + " | ".join(header) + " |", "| " + " | ".join(rule) + " |"]
        for source, group, baseline in study.knobs:
            if group.knob_off is None or baseline is None:
                continue
            values = []
            for metric in plot_metrics:
                mean, spread = contribution(baseline, group, metric)
                places = _decimals(metric)
                text = "–" if math.isnan(mean) else f"{mean:+.{places}f}"
                values.append(text if math.isnan(spread) else f"{text} ± {spread:.{places}f}")
            cells = [group.knob_off, source_title(source)] + values
            lines.append("| " + " | ".join(cells) + " |")
        lines.append("")
        if "knobs" in plots:
            lines += [f"![knob contributions]({plots['knobs']})", ""]
    tables = []
    if study.hardest_groups > 0:
        described = [([source_title(g.source), _fraction_text(g.real_fraction), _size_text(g.synthetic_size)],
                      g) for g in study.sources]
        headers = ["source", "real data", "synthetic images"]
        tables = [(metric, hardest_groups_table(described, headers, metric, study.hardest_groups))
                  for metric in plot_metrics]
        tables = [(metric, table) for metric, table in tables if table]
    if tables:
        lines += ["## Hardest test groups", "",
                  "The test groups (sequences of a GS3D target, scene families of a render run) where the "
                  "cells of the first table score worst, per plot metric; mean ± standard deviation over "
                  "seeds. `rest` pools the other test images and `all` is the whole test split (the "
                  "first table's value); the image count of each column is in brackets. A gap between "
                  "two rows that one group carries is a gap on those images only.", ""]
        for metric, table in tables:
            lines += [f"### {by_name(metric).title} {_arrow(metric)}", "", table, ""]
        if "sheet_hardest" in plots:
            lines += ["The frames of these groups (the hardest of each metric first), predicted by the "
                      "cells of the contact sheet below:", "",
                      f"![hardest test groups]({plots['sheet_hardest']})", ""]
    if "sheet" in plots:
        lines += ["## Test predictions", "", "The first test frames of the target: RGB, ground truth, and "
                  "the glass and plane depth each cell predicts (first seed).", "", f"![contact sheet]({plots['sheet']})",
                  ""]
    curves = [name for name in ("curves_pretrain", "curves_target") if name in plots]
    if curves:
        lines += ["## Learning curves", "", "Validation metrics of the first seed's runs against the training "
                  "images they have seen; each run stops by its plateau rule or its epoch limit.", ""]
        lines += [f"![learning curves]({plots[name]})" for name in curves] + [""]
    lines += study.notes
    return "\n".join(lines).rstrip() + "\n"


def write_markdown(path: Path, text: str) -> None:
    _write_text(path, text)


# ----------------------------------------------------------------------------- plots


def _pyplot():
    import matplotlib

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
