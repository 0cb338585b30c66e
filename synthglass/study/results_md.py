"""results.md: a study's tables like the paper's (mean ± standard deviation of each group's seeds,
what that spread is over, the best value per column in bold), what each knob buys, the hardest
test groups, and the links to the plots. Works on `aggregate.Group`s."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

from synthglass import atomic
from synthglass.engine.metrics import by_name
from synthglass.study.aggregate import (Group, contribution, contribution_spread_over, hardest_test_groups,
                                        images_of, mean_and_spread, pooled, spread_over)
from synthglass.study.recipes import title as source_title

SPREAD_COLUMN = "± over"
"""The column that says, per row, what its ± spans (`aggregate.spread_over`)."""


def _decimals(metric: str) -> int:
    return by_name(metric).decimals


def _arrow(metric: str) -> str:
    return "↑" if by_name(metric).higher_is_better else "↓"


def _spread_text(text: str) -> str:
    return text or "–"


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
    """A table: descriptor columns, a seeds column, what each row's ± is over, one column per metric
    (↑/↓), best in bold."""
    arrows = [f"{by_name(m).title} {_arrow(m)}" for m in metrics]
    lines = ["| " + " | ".join(headers + ["seeds", SPREAD_COLUMN] + arrows) + " |",
             "| " + " | ".join(["---"] * len(headers) + ["---:", "---"] + ["---:"] * len(metrics)) + " |"]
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
        spread = _spread_text(spread_over(group.finished))
        lines.append("| " + " | ".join(cells + [seeds, spread] + values) + " |")
    return "\n".join(lines)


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
                counts.setdefault(name, int(images_of(scores, metric)))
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


def _knob_table(study: ReportTables, plot_metrics: list[str]) -> list[str]:
    """What each knob buys: one line per knob-off row with its every-knob-on row."""
    header = ["knob", "source", SPREAD_COLUMN] + [by_name(m).title for m in plot_metrics]
    rule = ["---", "---", "---"] + ["---:"] * len(plot_metrics)
    lines = ["| " + " | ".join(header) + " |", "| " + " | ".join(rule) + " |"]
    for source, group, baseline in study.knobs:
        if group.knob_off is None or baseline is None:
            continue
        values = []
        for metric in plot_metrics:
            mean, spread = contribution(baseline, group, metric)
            places = _decimals(metric)
            text = "–" if math.isnan(mean) else f"{mean:+.{places}f}"
            values.append(text if math.isnan(spread) else f"{text} ± {spread:.{places}f}")
        spread = _spread_text(contribution_spread_over(baseline, group))
        cells = [group.knob_off, source_title(source), spread]
        lines.append("| " + " | ".join(cells + values) + " |")
    return lines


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
    lines += [f"Mean ± sample standard deviation over each row's seeds; the `{SPREAD_COLUMN}` column says "
              "what differs between them: the training seed, with or without a pretraining of each seed's "
              "own (seeds that fine-tune one shared pretraining spread by the fine-tuning alone). The best "
              "value of each column in bold (↑ higher is better, ↓ lower is better). Every cell selects "
              "its checkpoint on a validation split only and is evaluated on the same test split.", ""]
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
                  "training seed, then mean ± standard deviation over the seeds of both rows, "
                  f"`{SPREAD_COLUMN}`; sign flipped for ↓ metrics: positive = the knob helps):", ""]
        lines += _knob_table(study, plot_metrics)
        lines.append("")
        if "knobs" in plots:
            lines += [f"![knob contributions]({plots['knobs']})", ""]
    tables = []
    if study.hardest_groups > 0:
        described = [([source_title(g.source), _fraction_text(g.real_fraction), _size_text(g.synthetic_size),
                       _spread_text(spread_over(g.finished))], g) for g in study.sources]
        headers = ["source", "real data", "synthetic images", SPREAD_COLUMN]
        tables = [(metric, hardest_groups_table(described, headers, metric, study.hardest_groups))
                  for metric in plot_metrics]
        tables = [(metric, table) for metric, table in tables if table]
    if tables:
        lines += ["## Hardest test groups", "",
                  "The test groups (sequences of a GS3D target, scene families of a render run) where the "
                  "cells of the first table score worst, per plot metric; mean ± standard deviation over "
                  f"seeds (`{SPREAD_COLUMN}`). `rest` pools the other test images and `all` is the whole "
                  "test split (the first table's value); the image count of each column is in brackets. A "
                  "gap between two rows that one group carries is a gap on those images only.", ""]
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
    atomic.write_text(path, text)
