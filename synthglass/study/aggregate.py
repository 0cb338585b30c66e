"""The numbers a study's tables and plots show, from `rows.CellRow`s: groups (the seeds of one cell
configuration), their means and spreads and what a spread is over, what each knob buys, and the
test groups where the cells score worst."""

from __future__ import annotations

import math
from dataclasses import dataclass

from synthglass.engine.metrics import DEPTH, by_name
from synthglass.study.rows import CellRow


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


# ----------------------------------------------------------------------------- what a spread is over


def spread_over(rows: list[CellRow]) -> str:
    """What a standard deviation over `rows` (the finished seeds of a group) spans, from the
    cells' pretraining jobs: `3 training seeds` (no pretraining), `3 seeds, each with its own
    pretraining`, `3 fine-tuning seeds of one pretraining` (`matrix.share_pretraining`: only the
    fine-tuning differs), `3 evaluations of one pretraining` (no run of their own: no training
    differs). Empty with fewer than two rows (no spread)."""
    count = len(rows)
    if count < 2:
        return ""
    own_run = all(row.own_run for row in rows)
    pretrainings = {row.pretraining for row in rows}
    if pretrainings == {None}:
        return f"{count} training seeds" if own_run else f"{count} seeds of the initial weights"
    if len(pretrainings) == count:
        return f"{count} seeds, each with its own pretraining" if own_run else f"{count} pretraining seeds"
    shared = "one pretraining" if len(pretrainings) == 1 else f"{len(pretrainings)} pretrainings"
    return f"{count} fine-tuning seeds of {shared}" if own_run else f"{count} evaluations of {shared}"


def contribution_spread_over(all_on: Group, knob_off: Group) -> str:
    """What the spread of `contribution` spans: `spread_over` of the seeds finished in both groups,
    said once when both rows' seeds differ the same way."""
    seeds = {row.seed for row in all_on.finished} & {row.seed for row in knob_off.finished}
    texts = [spread_over([row for row in group.finished if row.seed in seeds])
             for group in (all_on, knob_off)]
    if texts[0] == texts[1]:
        return texts[0]
    return f"{texts[0]} (every knob on), {texts[1]} (knob off)"


# ----------------------------------------------------------------------------- knobs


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


def images_of(scores: dict[str, float], metric: str) -> float:
    """The images a test group's value of `metric` is a mean over (depth metrics: those with depth)."""
    return scores.get("depth_images" if by_name(metric).kind == DEPTH else "images") or 0


def pooled(row: CellRow, metric: str, test_groups: list[str]) -> float:
    """`metric` over the test images of `test_groups` (each group's value weighted by its images, as
    the overall value is a mean over images); nan when none of them has a value."""
    total = weight = 0.0
    for name in test_groups:
        scores = row.test_groups.get(name, {})
        value, images = scores.get(metric, math.nan), images_of(scores, metric)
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
