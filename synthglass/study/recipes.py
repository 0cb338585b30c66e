"""The training recipes of a study's cells, one class each, registered by name in `RECIPES`.

A recipe says what it is called (its name in `matrix.sources`, in a cell's `source` and in cell
ids, its title in results.md and the plots), which matrix coordinates it takes (a real fraction,
a synthetic set), whether it pretrains on the renders (a shared pretraining job that the cell
evaluates, or fine-tunes from when it also has a run of its own) and how its own training config
is made from the study's fine-tuning base. A new way to train is one class here, added to
`RECIPES`, plus the YAML that names it and its tests.

Study files and results call a recipe a "source" (`matrix.sources`, the `source` column, the
sources table): those names stay, so that study files, cell ids and results written before stay
valid. In a training config, `data.sources` are datasets (`cells.Planner.real_dataset`,
`synthetic_dataset`).
"""

from __future__ import annotations

from typing import ClassVar


class Recipe:
    """One way to train a cell; subclasses set the class attributes and `train_config`."""

    name: ClassVar[str]
    title: ClassVar[str]
    """How results.md and the plots name the source."""
    uses_real: ClassVar[bool]
    """The cell trains on the target's real training split (at the cell's real fraction)."""
    uses_synthetic: ClassVar[bool]
    """The cell trains on renders (a synthetic size and, in the knob rows, a knob switched off)."""
    pretrains: ClassVar[bool] = False
    """The cell has a synthetic pretraining job (shared by every cell with the same one)."""

    def cell_fields(self, matrix, real_fraction: float | None, synthetic_size: int | None,
                    knob: str | None) -> dict:
        """The CellSpec fields of a matrix position, without the ones this source ignores."""
        return {"real_fraction": real_fraction if self.uses_real else None,
                "synthetic_size": synthetic_size if self.uses_synthetic else None,
                "knob": knob if self.uses_synthetic else None,
                "mix_ratio": None}

    def train_config(self, planner, cell) -> dict | None:
        """The cell's own training run (data roots as placeholders), or None when its pretraining
        is the run. `planner` is the study's `cells.Planner`."""
        raise NotImplementedError


class RealOnly(Recipe):
    """The base config on the real training split only."""

    name = "real_only"
    title = "real only"
    uses_real, uses_synthetic = True, False

    def train_config(self, planner, cell) -> dict:
        return planner.finetune_config(cell, [planner.real_dataset(1.0)])


class SyntheticOnly(Recipe):
    """The pretraining on renders itself, evaluated zero-shot on the target."""

    name = "synthetic_only"
    title = "synthetic only (zero-shot)"
    uses_real, uses_synthetic, pretrains = False, True, True

    def train_config(self, planner, cell) -> None:
        return None


class PretrainFinetune(Recipe):
    """Pretraining on renders, then fine-tuning from its best.pt on the real training split."""

    name = "pretrain_finetune"
    title = "synthetic pretraining + real fine-tuning"
    uses_real, uses_synthetic, pretrains = True, True, True

    def train_config(self, planner, cell) -> dict:
        return planner.finetune_config(cell, [planner.real_dataset(1.0)], pretrained=True)


class Mixed(Recipe):
    """Renders and real data in one mixture, weights `matrix.mix_ratio` and 1 - mix_ratio."""

    name = "mixed"
    title = "synthetic + real mixed"
    uses_real, uses_synthetic = True, True

    def cell_fields(self, matrix, real_fraction, synthetic_size, knob) -> dict:
        return {**super().cell_fields(matrix, real_fraction, synthetic_size, knob),
                "mix_ratio": matrix.mix_ratio}

    def train_config(self, planner, cell) -> dict:
        n = planner.synthetic_runs(cell.synthetic_size, planner.finetune_base)
        real = planner.real_dataset(1.0 - cell.mix_ratio)
        data = planner.finetune_config(cell, [planner.synthetic_dataset(cell.knob, n, cell.mix_ratio), real])
        data["data"]["native_test_fraction"] = 0.0
        # Select and schedule on the target's validation split, not on the renders'.
        for section, key in (("train", "select_metric"), ("scheduler", "monitor")):
            metric = data[section][key]
            if metric.startswith("val/") and metric.count("/") == 1:
                data[section][key] = f"val/{real['name']}/{metric[4:]}"
        return data


RECIPES: dict[str, Recipe] = {recipe.name: recipe
                              for recipe in (RealOnly(), SyntheticOnly(), PretrainFinetune(), Mixed())}
"""Every recipe by name, in the order of the default matrix and of the config's allowed values."""
SYNTHETIC_RECIPES = tuple(name for name, recipe in RECIPES.items() if recipe.uses_synthetic)
"""The recipes the synthetic scale and leave-one-out rows can use."""


BASELINE_PREFIX = "baseline:"
BASELINE_TITLES = {
    "untrained": "baseline: untrained model",
    "all_background": "baseline: everything background",
    "all_glass": "baseline: everything glass",
    "median_depth": "baseline: constant training-median glass depth",
}
"""The rows every trained cell must beat (`study.baselines`), as results.csv names their source
(`baseline:<name>`) and results.md titles them."""


def title(name: str) -> str:
    """The source's title in results.md and the plots (a name not registered shows as itself)."""
    if name in RECIPES:
        return RECIPES[name].title
    if name.startswith(BASELINE_PREFIX):
        return BASELINE_TITLES.get(name[len(BASELINE_PREFIX):], name)
    return name
