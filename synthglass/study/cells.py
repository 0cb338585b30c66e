"""The cells of a domain-gap study: which runs the matrix asks for, their training configs, and
stable ids (a readable name plus a short hash of everything that decides the cell's result).

A cell is one (source, real fraction, synthetic size, knob switched off, mix ratio, seed). The
source and real-budget rows, the synthetic scale rows and the leave-one-out knob rows share cells
where they coincide (the id is a hash of the resolved config, so equal cells are one cell).
Pretraining runs are jobs of their own, keyed the same way and shared by every cell that
fine-tunes from (or, for synthetic_only, is) the same pretraining.
"""

from __future__ import annotations

import copy
from dataclasses import asdict, dataclass
from pathlib import Path

from synthglass.engine import train_config
from synthglass.errors import UserError
from synthglass.identity import config_digest, result_identity
from synthglass.study.renders import renders_for_training
from synthglass.study.recipes import RECIPES, Recipe
from synthglass.study.study_config import AblationConfig, knob_list

REAL_NAME = "real"
SYNTHETIC_NAME = "synthetic"
TARGET_PLACEHOLDER = "<target>"
ALL_KNOBS = "all-knobs"


@dataclass(frozen=True)
class CellSpec:
    """One cell of the matrix (real_fraction None: no real training data; synthetic_size None:
    no renders; knob None: every randomisation on; mix_ratio only for `mixed`)."""

    source: str
    seed: int
    real_fraction: float | None = None
    synthetic_size: int | None = None
    knob: str | None = None
    mix_ratio: float | None = None

    @property
    def recipe(self) -> Recipe:
        """How the cell trains (`recipes.RECIPES`)."""
        return RECIPES[self.source]

    def label(self, seed: bool = True, all_knobs_on: str | None = None) -> str:
        """Readable name: `pretrain_finetune-n2000-f0.25-s0`, `synthetic_only-n2000-no_camera-s0`;
        `seed` False leaves the seed out; `all_knobs_on` names, where a knob would stand, a cell
        that switches none off (the knobs table's `all_on`)."""
        parts = [self.source]
        if self.synthetic_size is not None:
            parts.append(f"n{self.synthetic_size}")
        if self.knob is not None:
            parts.append(f"no_{self.knob}")
        elif all_knobs_on is not None:
            parts.append(all_knobs_on)
        if self.mix_ratio is not None:
            parts.append(f"r{self.mix_ratio:g}")
        if self.real_fraction is not None:
            parts.append(f"f{self.real_fraction:g}")
        if seed:
            parts.append(f"s{self.seed}")
        return "-".join(parts)

    def without_seed(self) -> dict:
        fields = asdict(self)
        del fields["seed"]
        return fields


@dataclass(frozen=True)
class PretrainSpec:
    """A synthetic pretraining run: the synthetic set (size, knob off) and the seed."""

    synthetic_size: int
    knob: str | None
    seed: int

    def label(self) -> str:
        knob = f"-no_{self.knob}" if self.knob else ""
        return f"pretrain-n{self.synthetic_size}{knob}-s{self.seed}"


def table_cells(config: AblationConfig) -> dict[str, list[list[CellSpec]]]:
    """The rows of each table ("sources", "scale", "knobs"), each row its cells, one per seed."""
    matrix, size = config.matrix, config.synthetic_size

    def row(source: str, fraction: float | None, synthetic_size: int | None,
            knob: str | None = None) -> list[CellSpec]:
        fields = RECIPES[source].cell_fields(matrix, fraction, synthetic_size, knob)
        return [CellSpec(source=source, seed=seed, **fields) for seed in matrix.seeds]

    tables: dict[str, list[list[CellSpec]]] = {"sources": [], "scale": [], "knobs": []}
    for source in matrix.sources:
        if not RECIPES[source].uses_real:  # no real-data budget: one row
            tables["sources"].append(row(source, None, size))
        else:
            tables["sources"] += [row(source, fraction, size) for fraction in matrix.real_fractions]
    for source in matrix.scale_sources:
        tables["scale"] += [row(source, config.scale_fraction, n) for n in matrix.synthetic_sizes]
    knobs = knob_list(config)
    if knobs:
        for source in matrix.knob_sources:
            knob_size = config.knob_size
            tables["knobs"].append(row(source, config.knob_fraction, knob_size))  # the baseline: every knob on
            tables["knobs"] += [row(source, config.knob_fraction, knob_size, knob) for knob in knobs]
    return tables


def expand_cells(config: AblationConfig) -> list[CellSpec]:
    """Every cell of the matrix, each once, in table order (sources and budget, scale, knobs)."""
    unique: dict[CellSpec, None] = {}
    for rows in table_cells(config).values():
        for cells in rows:
            for cell in cells:
                unique.setdefault(cell)
    return list(unique)


def run_order(cells: list[CellSpec], config: AblationConfig) -> list[CellSpec]:
    """The order a study runs `cells` in: seed after seed (the matrix's seed order), table order
    within a seed, so that an interrupted study has every row of the first seed before any cell of
    the second, and the shared pretrainings are made by the first seed's cells."""
    rank = {seed: index for index, seed in enumerate(config.matrix.seeds)}
    return sorted(cells, key=lambda cell: rank.get(cell.seed, len(rank)))


def pretrain_of(cell: CellSpec, config: AblationConfig) -> PretrainSpec | None:
    """The pretraining job `cell` starts from (or, for synthetic_only, is); None without one. With
    `matrix.share_pretraining`, every seed of a cell outside the main pool (another synthetic size,
    a knob switched off) starts from the pretraining of the first seed."""
    if not cell.recipe.pretrains:
        return None
    seed = cell.seed
    if config.matrix.share_pretraining and (cell.synthetic_size != config.synthetic_size
                                            or cell.knob is not None):
        seed = config.matrix.seeds[0]
    return PretrainSpec(cell.synthetic_size, cell.knob, seed)


# ----------------------------------------------------------------------------- training configs


class Planner:
    """Training configs of cells and pretraining jobs, their data roots as placeholders (the
    target, a synthetic set) that `resolve_roots` maps to folders."""

    def __init__(self, config: AblationConfig, origin: str, target_identity: dict, synthetic_identity):
        self.config, self.origin = config, origin
        self.target_identity = target_identity
        self.synthetic_identity = synthetic_identity  # knob -> identity dict of the render pool
        stage = list(config.set)
        self.pretrain_base = train_config.config_to_dict(
            train_config.load_config(config.base_train, stage + list(config.pretrain.set)))
        self.finetune_base = train_config.config_to_dict(
            train_config.load_config(config.base_train, stage + list(config.finetune.set)))
        self.from_pretraining_base = train_config.config_to_dict(train_config.load_config(
            config.base_train, stage + list(config.finetune.set) + list(config.from_pretraining.set)))

    # -- synthetic sets

    def synthetic_runs(self, size: int, base: dict) -> int:
        """Run length n of the synthetic view that holds `size` training images under `base`'s
        validation fraction."""
        return renders_for_training(size, float(base["data"]["val_fraction"]))

    def synthetic_dataset(self, knob: str | None, n: int, weight: float) -> dict:
        """The `data.sources` entry of a training config for the first n renders of a pool."""
        return {"kind": "native", "root": synthetic_placeholder(knob, n), "weight": weight,
                "name": SYNTHETIC_NAME, "make": None, "depth_from_planes": None}

    def real_dataset(self, weight: float) -> dict:
        """The `data.sources` entry of a training config for the target's training split."""
        return {"kind": "gs3d", "root": TARGET_PLACEHOLDER, "weight": weight, "name": REAL_NAME, "make": None,
                "depth_from_planes": None}

    # -- configs (data roots are placeholders until `resolve_roots`)

    def pretrain_config(self, job: PretrainSpec) -> dict:
        data = copy.deepcopy(self.pretrain_base)
        n = self.synthetic_runs(job.synthetic_size, data)
        data["data"]["sources"] = [self.synthetic_dataset(job.knob, n, 1.0)]
        data["data"]["native_test_fraction"] = 0.0  # cells are tested on the target, never on renders
        data["data"]["max_samples"] = None
        data["train"]["seed"] = job.seed
        return data

    def cell_config(self, cell: CellSpec) -> dict | None:
        """The cell's own training run (None when its pretraining is the run)."""
        return cell.recipe.train_config(self, cell)

    def finetune_config(self, cell: CellSpec, sources: list[dict], pretrained: bool = False) -> dict:
        """The fine-tuning base on `sources` at the cell's real fraction and seed; with
        `pretrained`, the base of runs that start from a pretraining (`from_pretraining.set`)."""
        data = copy.deepcopy(self.from_pretraining_base if pretrained else self.finetune_base)
        data["data"]["sources"] = sources
        data["data"]["real_fraction"] = cell.real_fraction
        data["data"]["max_samples"] = None
        data["train"]["seed"] = cell.seed
        return data

    def identity(self, train: dict | None) -> dict | None:
        """A training config without its run-only fields (`synthglass.identity.result_identity`) and
        with its data roots replaced by what the data is (render identity or target identity), so
        ids do not depend on where the cache folder lies or on how many threads ran a cell."""
        if train is None:
            return None
        plain = result_identity(train_config.TrainConfig, copy.deepcopy(train))
        for source in plain["data"]["sources"]:
            if source["root"] == TARGET_PLACEHOLDER:
                source["root"] = {"target": self.target_identity}
            else:
                knob, n = parse_synthetic_placeholder(source["root"])
                source["root"] = {"synthetic": config_digest(self.synthetic_identity(knob), 8), "runs": n}
        return plain

    def pretrain_id(self, job: PretrainSpec) -> str:
        return f"{job.label()}-{config_digest(self.identity(self.pretrain_config(job)), 8)}"

    def cell_identity(self, cell: CellSpec, with_seed: bool = True) -> dict:
        job = pretrain_of(cell, self.config)
        own = self.identity(self.cell_config(cell))
        pretrain = self.identity(self.pretrain_config(job)) if job is not None else None
        if not with_seed:
            for part in (own, pretrain):
                if part is not None:
                    part["train"]["seed"] = None
        fields = asdict(cell) if with_seed else cell.without_seed()
        return {"cell": fields, "train": own, "pretrain": pretrain, "target": self.target_identity,
                "eval": {"split": "test", "checkpoint": "best.pt"}}

    def cell_id(self, cell: CellSpec) -> str:
        return f"{cell.label()}-{config_digest(self.cell_identity(cell), 8)}"

    def group_id(self, cell: CellSpec) -> str:
        """The cell without its seed: the rows that results.md averages over seeds."""
        return f"{cell.label(seed=False)}-{config_digest(self.cell_identity(cell, with_seed=False), 8)}"


def synthetic_placeholder(knob: str | None, n: int) -> str:
    """The data root of a synthetic source before its render exists: `<synthetic KNOB first N>`."""
    return f"<synthetic {knob or ALL_KNOBS} first{n}>"


def parse_synthetic_placeholder(root: str) -> tuple[str | None, int]:
    """(knob switched off or None, run length) of a `synthetic_placeholder`."""
    knob, first = root[len("<synthetic "):-1].split(" ")
    return (None if knob == ALL_KNOBS else knob), int(first[len("first"):])


def synthetic_sets(train: dict) -> list[tuple[str | None, int]]:
    """(knob switched off or None, run length) of every synthetic placeholder root of `train`: the
    first-n views of render pools that its run reads."""
    return [parse_synthetic_placeholder(source["root"]) for source in train["data"]["sources"]
            if source["root"].startswith("<synthetic ")]


def resolve_roots(train: dict, target: Path, synthetic_folder) -> dict:
    """A copy of `train` with placeholder roots replaced by their folders: the target's, and
    `synthetic_folder(knob, n)` for a synthetic set. Only a mapping: every folder must exist
    already (`StudyRunner.prepare_data` renders them); UserError naming the missing one."""
    resolved = copy.deepcopy(train)
    for source in resolved["data"]["sources"]:
        placeholder = source["root"]
        if placeholder == TARGET_PLACEHOLDER:
            folder = Path(target)
        elif placeholder.startswith("<synthetic "):
            folder = Path(synthetic_folder(*parse_synthetic_placeholder(placeholder)))
        else:
            continue
        if not folder.is_dir():
            raise UserError(f"{placeholder}: its folder {folder} does not exist: the study renders its "
                            "data before any cell runs (StudyRunner.prepare_data); rerun the study")
        source["root"] = str(folder)
    return resolved


def checked_config(train: dict, origin: str) -> train_config.TrainConfig:
    """The TrainConfig of a resolved training dict (errors name the study file)."""
    return train_config.config_from_dict(train, origin)
