"""The domain-gap study: config, cell expansion and ids, tables and plots from made-up metrics, and
the smoke matrix end to end (proxy target rendered and exported, pretraining shared, fine-tuning
at two real fractions, rerun skips finished cells, a failing cell is recorded and the rest run)."""

from __future__ import annotations

import csv
import json
import math
import os
import re
import shutil
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from PIL import Image

from synthglass.cli import main
from synthglass.engine import loaders
from synthglass.engine.metrics import by_name as metric_by_name
from synthglass.engine import train_config
from synthglass.engine.evaluate import METRIC_NAMES
from synthglass.errors import UserError
from synthglass.formats import gs3d, native
from synthglass.formats.splits import index_split
from synthglass.study import cells as study_cells
from synthglass.study import renders as study_renders
from synthglass.study import aggregate, results_csv, results_md, table_rows
from synthglass.study import plots as study_plots
from synthglass.study import run as study_run
from synthglass.study.rows import CellRow
from synthglass.study.recipes import BASELINE_TITLES, RECIPES
from synthglass.study.recipes import title as source_title
from synthglass.study.study_config import PROXY_LABEL, load_config

ROOT = Path(__file__).resolve().parents[1]
SMOKE = ROOT / "synthglass" / "configs" / "domain_gap_smoke.yaml"
FULL = ROOT / "synthglass" / "configs" / "domain_gap.yaml"
CPU = ROOT / "synthglass" / "configs" / "domain_gap_cpu.yaml"
pytestmark = pytest.mark.filterwarnings("ignore:no backbone weights given", "ignore:.*tensorboard.*")


# ----------------------------------------------------------------------------- config and cells


def test_config_errors_name_the_file_and_the_key(tmp_path):
    bad = tmp_path / "study.yaml"
    bad.write_text(yaml.safe_dump({"matrix": {"sources": ["real_only"], "colour": 1}}))
    with pytest.raises(UserError, match=r"study\.yaml: unknown key matrix\.colour"):
        load_config(bad)
    bad.write_text(yaml.safe_dump({"matrix": {"sources": ["real_first"]}}))
    with pytest.raises(UserError, match=r"matrix\.sources\.0 = 'real_first'"):
        load_config(bad)
    with pytest.raises(UserError, match=r"matrix\.knobs"):
        load_config(SMOKE, ["matrix.knobs=[no_such_knob]"])
    with pytest.raises(UserError, match=r"mix_ratio = 1\.5"):
        load_config(SMOKE, ["matrix.mix_ratio=1.5"])
    with pytest.raises(UserError, match=r"report\.hardest_groups = -1"):
        load_config(SMOKE, ["report.hardest_groups=-1"])


@pytest.mark.parametrize("override, message", [
    ("proxy_target.n=1", "proxy_target.n = 1: out of range, allowed [2, inf]"),
    ("proxy_target.test_fraction=1", "proxy_target.test_fraction = 1: out of range, allowed (0.0, 1.0)"),
    ("matrix.real_fractions=[0.5, 0]", "matrix.real_fractions.1 = 0: out of range, allowed (0.0, 1.0]"),
    ("matrix.synthetic_sizes=[0]", "matrix.synthetic_sizes.0 = 0: out of range, allowed [1, inf]"),
    ("eval.workers=-1", "eval.workers = -1: out of range, allowed [0, inf]"),
    ("synthetic.render.max_depth=1", "synthetic.render.max_depth = 1: out of range, allowed [2, inf]"),
    ("synthetic.render.width=8", "synthetic.render.width = 8: out of range, allowed [16, inf]"),
])
def test_study_bounds_are_checked_on_parsing_with_one_line_naming_the_key(override, message):
    with pytest.raises(UserError) as error:
        load_config(SMOKE, [override])
    assert str(error.value) == f"--set {override}: {message}"


def test_the_render_section_keeps_the_render_settings_bounds():
    from synthglass.job.worker import RenderSettings
    from synthglass.study.study_config import RenderSection
    from synthglass.typed_config import bounds_of

    for name in ("width", "height", "spp", "max_depth", "rr_depth"):
        assert bounds_of(RenderSection, name) == bounds_of(RenderSettings, name)
    assert "__post_init__" not in vars(RenderSection)


def test_a_render_sections_roulette_reaches_its_renders_and_identity_only_when_set():
    from synthglass.render import ROULETTE_DEPTH, VOLPATH_RR_DEPTH

    plain = load_config(SMOKE).synthetic.render
    late = load_config(SMOKE, [f"synthetic.render.rr_depth={VOLPATH_RR_DEPTH}"]).synthetic.render
    assert plain.settings().rr_depth == ROULETTE_DEPTH != VOLPATH_RR_DEPTH and late.settings().rr_depth == 5
    assert "rr_depth" not in json.dumps(plain.identity()) and late.identity() != plain.identity()


def test_missing_real_dataset_is_a_clear_error(tmp_path, capsys):
    out = tmp_path / "study"
    code = main(["ablate", "--config", str(FULL), "--out", str(out),
                 "--set", f"real.root={tmp_path / 'nowhere'}"])
    message = capsys.readouterr().err
    assert code == 2
    assert "real.root" in message and "domain_gap.yaml" in message and "does not exist" in message
    assert not (out / "cells").exists()


def full_planner(config):
    sets = study_renders.SyntheticSets(config, Path("/nonexistent-cache"))
    return study_cells.Planner(config, "test", {"root": config.real.root}, sets.identity)


def test_full_matrix_expands_to_the_expected_cells():
    from synthglass.family_config import KNOBS

    config = load_config(FULL)
    cells = study_cells.expand_cells(config)
    seeds, fractions, knobs = 3, 4, len(KNOBS)
    # Sources: real_only, pretrain_finetune and mixed at every fraction, synthetic_only once.
    sources = 3 * fractions + 1
    # Scale rows at sizes 2000, 5000, 20000 for synthetic_only and pretrain_finetune at 10 %: the
    # 20000 rows are source rows already (synthetic.size = 20000, 10 % is a real fraction).
    scale = 2 * 2
    # Knob rows: the all-on baseline is the synthetic_only source row; one row per knob.
    assert len(cells) == seeds * (sources + scale + knobs)
    assert len(set(cells)) == len(cells)
    assert {cell.knob for cell in cells} == {None, *KNOBS}
    planner = full_planner(config)
    ids = [planner.cell_id(cell) for cell in cells]
    assert len(set(ids)) == len(ids)
    groups = {planner.group_id(cell) for cell in cells}
    assert len(groups) == len(cells) // seeds
    jobs = {planner.pretrain_id(job) for job in (study_cells.pretrain_of(cell, config) for cell in cells) if job}
    assert len(jobs) == seeds * (3 + knobs)  # one pretraining per (size, knob off, seed)


def test_cell_ids_are_stable_and_follow_what_changes_results():
    config = load_config(FULL)
    cell = study_cells.CellSpec("pretrain_finetune", seed=0, real_fraction=0.25, synthetic_size=20000)
    first = full_planner(config).cell_id(cell)
    assert first == full_planner(load_config(FULL)).cell_id(cell)
    assert first.startswith("pretrain_finetune-n20000-f0.25-s0-")
    # How a run runs (threads, progress bars, loader processes) does not change the id ...
    run_only = load_config(FULL, ["set=[train.threads=7, data.num_workers=1]"])
    assert full_planner(run_only).cell_id(cell) == first
    # ... what it computes does: the fine-tuning rate, the pretraining schedule, the renders.
    for change in ("finetune.set=[optim.lr=1.0e-4]", "pretrain.set=[train.epochs=3]",
                   "synthetic.render.spp=16", "synthetic.seed=5"):
        assert full_planner(load_config(FULL, [change])).cell_id(cell) != first, change
    real_only = study_cells.CellSpec("real_only", seed=0, real_fraction=0.25)
    assert full_planner(load_config(FULL, ["synthetic.seed=5"])).cell_id(real_only) == \
        full_planner(config).cell_id(real_only)


def test_from_pretraining_overrides_only_the_runs_that_start_from_a_pretraining():
    config = load_config(FULL, ["from_pretraining.set=[optim.lr=2.0e-5]"])
    planner, plain = full_planner(config), full_planner(load_config(FULL))
    finetune = study_cells.CellSpec("pretrain_finetune", seed=0, real_fraction=0.25, synthetic_size=20000)
    real_only = study_cells.CellSpec("real_only", seed=0, real_fraction=0.25)
    assert planner.cell_config(finetune)["optim"]["lr"] == 2.0e-5
    assert plain.cell_config(finetune)["optim"]["lr"] == planner.cell_config(real_only)["optim"]["lr"] != 2.0e-5
    assert planner.cell_id(finetune) != plain.cell_id(finetune)
    assert planner.cell_id(real_only) == plain.cell_id(real_only)
    # finetune.set still applies underneath it
    both = load_config(FULL, ["finetune.set=[train.epochs=3]", "from_pretraining.set=[optim.lr=2.0e-5]"])
    assert full_planner(both).cell_config(finetune)["train"]["epochs"] == 3


def test_a_study_runs_seed_after_seed_in_table_order():
    config = load_config(CPU)
    cells = study_cells.expand_cells(config)
    order = study_cells.run_order(cells, config)
    assert sorted(order, key=cells.index) == cells  # every cell once
    seeds = [cell.seed for cell in order]
    assert seeds == sorted(seeds, key=config.matrix.seeds.index)
    first = [cell for cell in cells if cell.seed == config.matrix.seeds[0]]
    assert order[:len(first)] == first  # the table's rows, in its order
    assert order[0].source == "real_only" and order[len(first)].seed == config.matrix.seeds[1]


def test_the_cpu_study_restricted_to_real_only_keeps_its_cell_ids():
    """README: the real_only cells train beside --prepare under a restricted matrix."""
    def ids(overrides):
        config = load_config(CPU, overrides)
        sets = study_renders.SyntheticSets(config, Path("/nonexistent-cache"))
        planner = study_cells.Planner(config, "test", {"proxy_target": "p"}, sets.identity)
        return {cell: planner.cell_id(cell) for cell in study_cells.expand_cells(config)}

    everything = ids([])
    restricted = ids(["matrix.sources=[real_only]", "matrix.synthetic_sizes=[]", "matrix.knobs=[]"])
    assert {cell.source for cell in restricted} == {"real_only"} and len(restricted) == 9
    assert all(everything[cell] == cell_id for cell, cell_id in restricted.items())


def test_mixed_cells_weight_the_sources_and_select_on_real_validation():
    config = load_config(FULL, ["matrix.mix_ratio=0.25"])
    cell = study_cells.CellSpec("mixed", seed=1, real_fraction=0.5, synthetic_size=2000, mix_ratio=0.25)
    train = full_planner(config).cell_config(cell)
    weights = {source["name"]: source["weight"] for source in train["data"]["sources"]}
    assert weights == {"synthetic": 0.25, "real": 0.75}
    assert train["train"]["select_metric"] == "val/real/loss"
    assert train["data"]["real_fraction"] == 0.5 and train["train"]["seed"] == 1


def test_cpu_study_matrix_pretrains_every_seed_of_every_row():
    config = load_config(CPU)
    cells = study_cells.expand_cells(config)
    seeds = len(config.matrix.seeds)
    # Sources: real_only and pretrain_finetune at 10, 25, 100 %, synthetic_only once; scale rows at
    # 250 and 500 (1000 is the source row); knob rows at 250: the every-knob row is the scale row.
    assert len(cells) == seeds * (3 + 3 + 1 + 2 + 4)
    assert {cell.synthetic_size for cell in cells if cell.knob} == {250}
    jobs = {}
    for cell in cells:
        job = study_cells.pretrain_of(cell, config)
        if job is not None:
            jobs.setdefault((job.synthetic_size, job.knob), set()).add(job.seed)
    # Three pretrainings per pool: a knob's effect carries the pretraining's variance.
    assert set(jobs) == {(1000, None), (250, None), (500, None), *((250, knob) for knob in config.matrix.knobs)}
    assert all(pretrained == set(config.matrix.seeds) for pretrained in jobs.values())
    assert sum(len(pretrained) for pretrained in jobs.values()) == 21
    shared = load_config(CPU, ["matrix.share_pretraining=true"])
    assert {study_cells.pretrain_of(cell, shared).seed for cell in cells if cell.knob} == {config.matrix.seeds[0]}


def test_render_section_carries_every_render_setting_into_the_pool_identity():
    from synthglass.job.worker import RenderSettings
    from synthglass.study.study_config import RenderSection

    default = RenderSection()
    assert (default.spp, default.denoise) == (RenderSettings.spp, RenderSettings.denoise)
    assert default.settings() == RenderSettings(width=default.width, height=default.height)
    noisy = RenderSection(denoise=False)
    assert noisy.settings().denoise is False
    # Denoising on is what pools cached before the field existed hold: their ids stay; off is new.
    assert "denoise" not in default.identity() and noisy.identity()["denoise"] is False
    assert {"method", "labels"} <= set(default.identity())


def test_pools_and_proxy_draw_disjoint_mix_members():
    config = load_config(CPU)
    pool = study_renders.family_data(config.synthetic.family, members=config.synthetic.members)
    proxy = study_renders.family_data(config.proxy_target.family, config.proxy_target.changes,
                                   members=config.proxy_target.members)
    pool_files = {member["file"] for member in pool["mix"]}
    proxy_files = {member["file"] for member in proxy["mix"]}
    assert len(pool_files) == 7 and len(proxy_files) == 3 and not pool_files & proxy_files
    everything = study_renders.family_data("mix")
    weights = {member["file"]: member["weight"] for member in everything["mix"]}
    assert all(member["weight"] == weights[member["file"]] for member in pool["mix"] + proxy["mix"])
    # The proxy's changes reach each member that reads the section.
    assert {member["config"]["lighting"]["mode"]["night"] for member in proxy["mix"]} == {0.5}
    assert all(member["config"]["lighting"]["mode"] != {"day": 0.3, "overcast": 0.2, "night": 0.5}
               for member in pool["mix"])
    with pytest.raises(UserError, match="nope is no member of mix"):
        study_renders.family_data("mix", members=["default", "nope"])
    with pytest.raises(UserError, match="no mix"):
        study_renders.family_data("default", members=["default"])
    with pytest.raises(UserError, match="empty"):
        study_renders.family_data("mix", members=[])


def test_each_source_decides_its_cells_configs_and_title(tmp_path):
    bad = tmp_path / "study.yaml"
    bad.write_text(yaml.safe_dump({"matrix": {"sources": ["real_first"]}}))
    with pytest.raises(UserError, match=re.escape(f"allowed {list(RECIPES)}")):
        load_config(bad)
    config = load_config(FULL)
    planner = full_planner(config)
    cells = study_cells.expand_cells(config)
    assert {cell.source for cell in cells} == set(RECIPES)
    for cell in cells:
        kind = RECIPES[cell.source]
        assert (cell.real_fraction is not None) == kind.uses_real, cell
        assert (cell.synthetic_size is not None) == kind.uses_synthetic, cell
        assert (study_cells.pretrain_of(cell, config) is not None) == kind.pretrains, cell
        assert planner.cell_config(cell) == kind.train_config(planner, cell)
    assert planner.cell_config(study_cells.CellSpec("synthetic_only", seed=0, synthetic_size=10)) is None
    assert source_title("mixed") == RECIPES["mixed"].title and source_title("other") == "other"


def test_renders_for_training_counts_the_split():
    for size, val_fraction in ((1, 0.1), (6, 0.25), (40, 0.1), (7, 0.0)):
        n = study_renders.renders_for_training(size, val_fraction)
        splits = [index_split(i, 0.0, val_fraction) for i in range(n)]
        assert splits.count("train") >= size
        assert splits[:-1].count("train") < size or (val_fraction > 0 and "val" not in splits[:-1])
        assert val_fraction == 0 or "val" in splits


# ----------------------------------------------------------------------------- tables and plots


BUDGET_GROUPS = ("real_only-0.5", "real_only-1.0", "pretrain_finetune-0.5", "pretrain_finetune-1.0")


def fake_rows() -> list[CellRow]:
    """Two sources x two fractions x two seeds, a failed seed, and a knob pair, with metrics made
    up so that the best of every column is known: real_only at 100 % for IoU, delta1 and abs_rel."""
    rows = []
    values = {("real_only", 0.5): (0.60, 0.30, 0.50), ("real_only", 1.0): (0.80, 0.10, 0.90),
              ("pretrain_finetune", 0.5): (0.70, 0.20, 0.70), ("pretrain_finetune", 1.0): (0.75, 0.15, 0.80)}
    for (source, fraction), (iou, abs_rel, delta1) in values.items():
        for seed, shift in ((0, -0.01), (1, 0.01)):
            metrics = {name: 0.5 for name in METRIC_NAMES}
            metrics.update(iou=iou + shift, abs_rel=abs_rel + shift, delta1=delta1 + shift, ber=10 * abs_rel)
            rows.append(CellRow(f"{source}-{fraction}-{seed}", f"{source}-{fraction}", source,
                                 seed, real_fraction=fraction, status="finished",
                                 metrics=metrics))
    rows.append(CellRow("mixed-0.5-0", "mixed-0.5", "mixed", 0, real_fraction=0.5,
                         status="failed", error="UserError: something broke"))
    for knob, iou in ((None, 0.5), ("lighting", 0.4)):
        metrics = {name: 0.5 for name in METRIC_NAMES}
        metrics.update(iou=iou, abs_rel=0.3 if knob else 0.2)
        rows.append(CellRow(f"so-{knob}", f"so-{knob}", "synthetic_only", 0, synthetic_size=10,
                             knob_off=knob, status="finished", metrics=metrics))
    return rows


def table_lines(markdown: str, heading: str) -> list[list[str]]:
    block = markdown.split(heading, 1)[1].split("\n\n")[1]
    return [[cell.strip() for cell in line.strip("|").split("|")] for line in block.splitlines()]


def test_markdown_mean_spread_and_bold_best():
    groups = aggregate.group_rows(fake_rows())
    table = [groups[g] for g in (*BUDGET_GROUPS, "mixed-0.5")]
    study = results_md.ReportTables("Study", "real data", False, sources=table)
    metrics = ["iou", "abs_rel", "delta1", "ber"]
    text = results_md.render_markdown(study, metrics, metrics, {})
    lines = table_lines(text, "## Training sources and real-data budget")
    header, rows = lines[0], lines[2:]
    assert len(rows) == 5
    spread = float(np.std([0.79, 0.81], ddof=1))
    column = header.index("IoU ↑")
    assert rows[1][column] == f"**0.800 ± {spread:.3f}**"
    assert rows[0][column] == f"0.600 ± {spread:.3f}"
    assert rows[1][header.index("Abs. Rel. ↓")] == f"**0.100 ± {spread:.3f}**"  # lower is better
    assert rows[1][header.index("BER ↓")].startswith("**1.00 ± ")  # percent, two decimals
    for name in ("IoU ↑", "Abs. Rel. ↓", "δ1 ↑", "BER ↓"):
        assert sum(row[header.index(name)].startswith("**") for row in rows) == 1, name
    assert rows[4][header.index("seeds")] == "0 of 1 (failed)" and rows[4][column] == "–"


def test_knob_contribution_sign_and_pairing():
    groups = aggregate.group_rows(fake_rows())
    on, off = groups["so-None"], groups["so-lighting"]
    assert aggregate.contribution(on, off, "iou")[0] == pytest.approx(0.1)      # 0.5 - 0.4
    assert aggregate.contribution(on, off, "abs_rel")[0] == pytest.approx(0.1)  # the error grew by 0.1
    # Seeds pair up: seed 0 gains 0.10, seed 1 gains 0.30, seed 2 has no knob-off run.
    def group(knob, ious):
        rows = [CellRow(f"{knob}{seed}", str(knob), "synthetic_only", seed, knob_off=knob,
                         status="finished", metrics={"iou": iou}) for seed, iou in ious.items()]
        return aggregate.group_rows(rows)[str(knob)]
    on, off = group(None, {0: 0.5, 1: 0.9, 2: 0.7}), group("camera", {0: 0.4, 1: 0.6})
    mean, spread = aggregate.contribution(on, off, "iou")
    assert mean == pytest.approx(0.2) and spread == pytest.approx(float(np.std([0.1, 0.3], ddof=1)))


def seeds_of(source: str, pretrainings: list[str | None], iou: float = 0.5, own_run: bool = True,
             knob: str | None = None) -> list[CellRow]:
    """A finished cell per seed of one group, seed i starting from pretraining job pretrainings[i]."""
    return [CellRow(f"{source}-{knob}-s{seed}", f"{source}-{knob}", source, seed, knob_off=knob,
                    status="finished", metrics={"iou": iou + 0.01 * seed}, pretraining=job, own_run=own_run)
            for seed, job in enumerate(pretrainings)]


def test_the_spread_says_what_it_is_over():
    assert aggregate.spread_over(seeds_of("real_only", [None] * 3)) == "3 training seeds"
    assert aggregate.spread_over(seeds_of("pretrain_finetune", ["p0", "p1", "p2"])) == \
        "3 seeds, each with its own pretraining"
    assert aggregate.spread_over(seeds_of("pretrain_finetune", ["p0"] * 3)) == \
        "3 fine-tuning seeds of one pretraining"
    assert aggregate.spread_over(seeds_of("pretrain_finetune", ["p0", "p0", "p1"])) == \
        "3 fine-tuning seeds of 2 pretrainings"
    assert aggregate.spread_over(seeds_of("synthetic_only", ["p0", "p1"], own_run=False)) == \
        "2 pretraining seeds"
    assert aggregate.spread_over(seeds_of("synthetic_only", ["p0", "p0"], own_run=False)) == \
        "2 evaluations of one pretraining"
    assert aggregate.spread_over(seeds_of("baseline:untrained", [None] * 3, own_run=False)) == \
        "3 seeds of the initial weights"
    assert aggregate.spread_over(seeds_of("real_only", [None])) == ""  # one seed: no spread
    # Only finished seeds count: a failed one is not part of the spread.
    rows = seeds_of("pretrain_finetune", ["p0", "p1", "p2"])
    rows[2].status = "failed"
    group = aggregate.group_rows(rows)["pretrain_finetune-None"]
    assert aggregate.spread_over(group.finished) == "2 seeds, each with its own pretraining"
    # results.md says it per row, beside the value it qualifies.
    own = aggregate.group_rows(seeds_of("pretrain_finetune", ["p0", "p1", "p2"]))["pretrain_finetune-None"]
    shared = aggregate.group_rows(seeds_of("pretrain_finetune", ["q"] * 3, knob="lighting"))[
        "pretrain_finetune-lighting"]
    study = results_md.ReportTables("Study", "real data", False, knobs=[
        ("pretrain_finetune", own, None), ("pretrain_finetune", shared, own)])
    text = results_md.render_markdown(study, ["iou"], ["iou"], {})
    header, _, *lines = table_lines(text, "## Leave-one-out randomisation")
    column = header.index(results_md.SPREAD_COLUMN)
    assert [line[column] for line in lines] == ["3 seeds, each with its own pretraining",
                                                "3 fine-tuning seeds of one pretraining"]
    assert lines[0][header.index("IoU ↑")] == f"**0.510 ± {0.01:.3f}**"
    # What a knob buys pairs the seeds of both rows: their spreads differ, so both are named.
    header, _, line = table_lines(text, "positive = the knob helps):")
    assert line[header.index(results_md.SPREAD_COLUMN)] == (
        "3 seeds, each with its own pretraining (every knob on), "
        "3 fine-tuning seeds of one pretraining (knob off)")
    assert "over training seeds" not in text


def test_stored_paths_are_relative_to_the_study_folder(tmp_path, monkeypatch):
    from synthglass.study.stored_paths import relative_path, study_path

    study = tmp_path / "runs" / "study"
    assert relative_path(study / "cells" / "a" / "cell.json", study) == "cells/a/cell.json"
    assert relative_path(tmp_path / "cache" / "best.pt", study) == "../../cache/best.pt"  # outside: relative
    monkeypatch.chdir(tmp_path)  # a study folder given relative to the working directory
    assert relative_path(Path("runs/study/cells/b.pt"), Path("runs/study")) == "cells/b.pt"
    assert relative_path(tmp_path / "runs" / "study" / "cells" / "b.pt", Path("runs/study")) == "cells/b.pt"
    assert study_path("../../cache/best.pt", study).resolve() == (tmp_path / "cache" / "best.pt")
    older = tmp_path / "old" / "best.pt"  # records written before paths were relative
    assert study_path(str(older), study) == older


def test_csv_holds_every_cell_and_metric(tmp_path):
    rows = fake_rows()
    path = tmp_path / "results.csv"
    results_csv.write_csv(path, rows, list(METRIC_NAMES), PROXY_LABEL)
    with open(path, newline="") as handle:
        read = list(csv.DictReader(handle))
    assert len(read) == len(rows)
    assert all(name in read[0] for name in METRIC_NAMES)
    assert {r["target"] for r in read} == {PROXY_LABEL}
    failed = [r for r in read if r["status"] == "failed"]
    assert len(failed) == 1 and failed[0]["iou"] == "" and "something broke" in failed[0]["error"]
    assert float(read[0]["iou"]) == pytest.approx(0.59)


def cell_with_groups(source: str, seed: int, groups: dict[str, tuple[float, float, int, int]]):
    """A finished cell with per-test-group (iou, abs_rel, images, depth_images)."""
    test_groups = {name: {"iou": iou, "abs_rel": abs_rel, "images": n, "depth_images": depth_n}
                   for name, (iou, abs_rel, n, depth_n) in groups.items()}
    return CellRow(f"{source}-{seed}", source, source, seed, real_fraction=1.0,
                   status="finished", test_groups=test_groups)


def test_hardest_test_groups_and_the_rest_are_pooled_over_their_images(tmp_path):
    # "far" has 4 images, 2 with depth; "near" 1 image; "easy" 5 images, all with depth.
    rows = [cell_with_groups("real_only", 0, {"far": (0.2, 2.0, 4, 2), "near": (0.5, 0.9, 1, 1),
                                             "easy": (0.8, 0.2, 5, 5)}),
            cell_with_groups("real_only", 1, {"far": (0.4, 3.0, 4, 2), "near": (0.7, 0.7, 1, 1),
                                             "easy": (0.6, 0.4, 5, 5)}),
            cell_with_groups("synthetic_only", 0, {"far": (0.3, 1.0, 4, 2), "near": (0.1, 0.5, 1, 1),
                                                  "easy": (0.9, 0.1, 5, 5)})]
    groups = aggregate.group_rows(rows)
    both = [groups["real_only"], groups["synthetic_only"]]
    assert aggregate.hardest_test_groups(both, "abs_rel", 2) == ["far", "near"]  # means 2.0, 0.7, 0.23
    assert aggregate.hardest_test_groups(both, "iou", 1) == ["far"]  # means 0.3, 0.43, 0.77
    # Depth metrics weigh a group by its images with depth, segmentation ones by all its images.
    assert aggregate.pooled(rows[0], "abs_rel", ["far", "easy"]) == pytest.approx((2 * 2.0 + 5 * 0.2) / 7)
    assert aggregate.pooled(rows[0], "iou", ["far", "easy"]) == pytest.approx((4 * 0.2 + 5 * 0.8) / 9)
    assert math.isnan(aggregate.pooled(rows[0], "abs_rel", ["missing"]))
    described = [(["real only"], groups["real_only"]), (["zero-shot"], groups["synthetic_only"])]
    table = results_md.hardest_groups_table(described, ["source"], "abs_rel", 1).splitlines()
    assert table[0] == "| source | far (2) | rest (6) | all (8) |"
    cells = [cell.strip() for cell in table[2].strip("|").split("|")]
    rest = [(1 * 0.9 + 5 * 0.2) / 6, (1 * 0.7 + 5 * 0.4) / 6]
    spread = float(np.std(rest, ddof=1))
    assert cells[1] == f"2.500 ± {float(np.std([2.0, 3.0], ddof=1)):.3f}"
    assert cells[2] == f"{np.mean(rest):.3f} ± {spread:.3f}"
    study = results_md.ReportTables("Study", "real data", False, sources=list(groups.values()),
                                      hardest_groups=1)
    text = results_md.render_markdown(study, ["iou"], ["iou", "abs_rel"], {})
    assert "## Hardest test groups" in text and "### Abs. Rel. ↓" in text and "### IoU ↑" in text
    study.hardest_groups = 0
    assert "Hardest test groups" not in results_md.render_markdown(study, ["iou"], ["iou", "abs_rel"], {})
    results_csv.write_group_csv(tmp_path / "groups.csv", rows, ["iou", "abs_rel"])
    with open(tmp_path / "groups.csv", newline="") as handle:
        read = list(csv.DictReader(handle))
    assert len(read) == 9 and {r["test_group"] for r in read} == {"far", "near", "easy"}
    assert float(read[0]["abs_rel"]) == 0.2 and read[0]["depth_images"] == "5"  # sorted: easy first


def test_the_hardest_sheet_takes_each_metrics_hardest_groups_rank_by_rank():
    # abs_rel is worst on a, then b, then c; iou is worst on c, then b, then a.
    scores = {"a": (0.9, 3.0, 1, 1), "b": (0.5, 2.0, 1, 1), "c": (0.1, 1.0, 1, 1)}
    rows = [cell_with_groups("real_only", 0, scores)]
    groups = list(aggregate.group_rows(rows).values())
    assert aggregate.sheet_test_groups(groups, ["abs_rel", "iou"], 2) == ["a", "c", "b"]
    assert aggregate.sheet_test_groups(groups, ["abs_rel", "iou"], 1) == ["a", "c"]
    assert aggregate.sheet_test_groups(groups, ["abs_rel"], 0) == []


def assert_png(path: Path) -> None:
    assert path.is_file() and path.stat().st_size > 5000
    image = np.asarray(Image.open(path).convert("RGB"))
    assert image.shape[0] > 200 and image.shape[1] > 400
    assert len(np.unique(image.reshape(-1, 3), axis=0)) > 50  # lines, text and markers, not a blank


def test_plots_from_made_up_metrics(tmp_path):
    groups = aggregate.group_rows(fake_rows())
    sources = [groups[g] for g in BUDGET_GROUPS]
    metrics = ["iou", "delta1", "abs_rel"]
    assert study_plots.plot_real_fraction(tmp_path / "f.png", sources, metrics, "fractions")
    assert study_plots.plot_synthetic_size(tmp_path / "s.png", [groups["so-None"]], metrics, "sizes")
    pairs = [("synthetic_only", groups["so-lighting"], groups["so-None"])]
    assert study_plots.plot_knobs(tmp_path / "k.png", pairs, metrics, "knobs")
    for name in ("f.png", "s.png", "k.png"):
        assert_png(tmp_path / name)
    nothing = [groups["mixed-0.5"]]
    assert not study_plots.plot_real_fraction(tmp_path / "none.png", nothing, metrics, "nothing")
    assert not (tmp_path / "none.png").exists()


def test_a_study_renders_only_in_its_data_step(tmp_path):
    """Constructing a study and writing its outputs render nothing; a training config's data roots
    map to folders that must exist (a missing one is an error naming it, not a render)."""
    config = load_config(SMOKE)
    out = tmp_path / "study"
    study = study_run.StudyRunner(config, out, str(SMOKE), device="cpu", log=quiet)
    assert not out.exists()
    study.write_outputs()  # what --report-only does before anything ran
    assert sorted(p.name for p in out.iterdir()) == ["results.csv", "results.md", "results_by_group.csv"]
    assert [row["status"] for row in read_results(out)] == ["pending"] * len(study.cells)
    cell = next(cell for cell in study.cells if cell.source == "pretrain_finetune")
    pretraining = study.planner.pretrain_config(study_cells.pretrain_of(cell, config))
    (knob, n), = study_cells.synthetic_sets(pretraining)
    with pytest.raises(UserError, match=re.escape(f"{study.sets.view_folder(knob, n)} does not exist")):
        study_cells.resolve_roots(pretraining, study.target, study.sets.view_folder)
    with pytest.raises(UserError, match="<target>: its folder .* does not exist"):
        study_cells.resolve_roots(study.planner.cell_config(cell), study.target, study.sets.view_folder)
    assert not study.cache.exists()


def finish_with_made_up_metrics(study, cell, iou: float) -> None:
    """A metrics.json as a finished cell leaves it (no training behind it)."""
    import json

    folder = study.out / "cells" / study.ids[cell]
    folder.mkdir(parents=True)
    metrics = {name: 0.5 for name in METRIC_NAMES}
    metrics["iou"] = iou
    record = {"format": study_run.CELL_FORMAT, "cell_id": study.ids[cell], "checkpoint": None,
              "metrics": metrics, "info": {}, "eval": {"groups": {}}}
    (folder / "metrics.json").write_text(json.dumps(record))


@pytest.mark.parametrize("shared", [True, False])
def test_each_row_says_what_its_spread_is_over_from_the_cells_pretrainings(tmp_path, shared):
    """The CPU study shares one pretraining per pool outside the main pool: those rows spread over
    fine-tuning seeds only, the main pool's over seeds that each pretrain."""
    config = load_config(CPU, [f"matrix.share_pretraining={str(shared).lower()}"])
    study = study_run.StudyRunner(config, tmp_path / "study", str(CPU), device="cpu", log=quiet)
    for cell in study.cells:
        if cell.real_fraction != 0.25:  # leaves the contact sheet out (it needs checkpoints)
            finish_with_made_up_metrics(study, cell, 0.4 + 0.01 * cell.seed)
    study.write_outputs()
    text = (study.out / "results.md").read_text()
    spread = {}
    for heading in ("## Training sources and real-data budget", "## Synthetic scale",
                    "## Leave-one-out randomisation"):
        header, _, *lines = table_lines(text, heading)
        column = header.index(results_md.SPREAD_COLUMN)
        spread[heading.split()[1]] = {" / ".join(line[:3]): line[column] for line in lines}
    finetuning = "synthetic pretraining + real fine-tuning"
    assert spread["Training"]["real only / 10 % / –"] == "3 training seeds"
    assert spread["Training"]["synthetic only (zero-shot) / – / 1000"] == "3 pretraining seeds"
    assert spread["Training"][f"{finetuning} / 10 % / 1000"] == "3 seeds, each with its own pretraining"
    assert spread["Training"][f"{finetuning} / 25 % / 1000"] == "–"  # nothing finished
    assert spread["Synthetic"][f"{finetuning} / 1000 / 10 %"] == "3 seeds, each with its own pretraining"
    outside = "3 fine-tuning seeds of one pretraining" if shared else "3 seeds, each with its own pretraining"
    for size in (250, 500):
        assert spread["Synthetic"][f"{finetuning} / {size} / 10 %"] == outside
    for knob in config.matrix.knobs:
        assert spread["Leave-one-out"][f"{knob} / {finetuning} / 10 %"] == outside
    header, _, *contributions = table_lines(text, "positive = the knob helps):")
    assert {line[header.index(results_md.SPREAD_COLUMN)] for line in contributions} == {outside}
    # The text comes from the cells' pretraining jobs: one job behind every seed of a shared row.
    scale_250 = [cell for cell in study.cells if cell.synthetic_size == 250 and cell.knob is None]
    jobs = {study.planner.pretrain_id(study_cells.pretrain_of(cell, config)) for cell in scale_250}
    assert len(jobs) == (1 if shared else len(config.matrix.seeds))
    assert not study.cache.exists()  # writing the outputs rendered nothing


# ----------------------------------------------------------------------------- end to end


def quiet(message: str) -> None:
    """Log sink of the study (the lines go to a list the tests read)."""
    LOG.append(message)


LOG: list[str] = []


@pytest.fixture(scope="module")
def smoke(tmp_path_factory):
    """The smoke matrix run once: real_only and pretrain_finetune at 50 % and 100 % of the proxy's
    real training split, one seed."""
    out = tmp_path_factory.mktemp("study") / "smoke"
    config = load_config(SMOKE)
    LOG.clear()
    summary = study_run.StudyRunner(config, out, str(SMOKE), device="cpu", log=quiet).run()
    SMOKE_LOG[:] = LOG
    snapshot = out.with_name("smoke-as-run")  # what the run wrote, before other tests rerun cells
    shutil.copytree(out / "rows", snapshot / "rows")
    for name in ("results.csv", "results_by_group.csv", "results.md"):
        shutil.copy(out / name, snapshot / name)
    SMOKE_AS_RUN[:] = [snapshot]
    return out, config, summary


SMOKE_LOG: list[str] = []
"""The log of the smoke fixture's run."""
SMOKE_AS_RUN: list[Path] = []
"""A folder with the fixture run's rows/, results.csv, results_by_group.csv and results.md."""


def read_results(out: Path) -> list[dict]:
    with open(out / "results.csv", newline="") as handle:
        return list(csv.DictReader(handle))


def test_smoke_matrix_produces_all_outputs(smoke):
    out, config, summary = smoke
    assert not summary.failed, (out / "cells").glob("*/error.txt")
    everything = read_results(out)
    rows = [row for row in everything if not row["source"].startswith("baseline:")]
    expected = len(config.matrix.sources) * len(config.matrix.real_fractions) * len(config.matrix.seeds)
    assert len(rows) == expected == len(summary.finished)
    baselines = len(everything) - len(rows)
    assert baselines == len(config.matrix.seeds) + 3  # an untrained model per seed, three trivial predictors
    for row in rows:
        assert row["status"] == "finished" and row["target"] == PROXY_LABEL
        for name in METRIC_NAMES:
            assert math.isfinite(float(row[name])), (row["cell_id"], name)
        assert 0.0 <= float(row["iou"]) <= 1.0 and 0.0 <= float(row["ber"]) <= 100.0
    assert {(r["source"], float(r["real_fraction"])) for r in rows} == {
        (s, f) for s in config.matrix.sources for f in config.matrix.real_fractions}
    text = (out / "results.md").read_text()
    assert PROXY_LABEL in text.splitlines()[0]
    lines = table_lines(text, "## Training sources and real-data budget")
    header, table = lines[0], lines[2:]
    assert len(table) == len(rows) + 4  # the cells' rows, then the four baselines
    assert [row[0] for row in table[-4:]] == list(BASELINE_TITLES.values())
    for name in config.report.table_metrics:
        title = metric_by_name(name).title + " "
        column = header.index(next(h for h in header if h.startswith(title)))
        assert any(row[column].startswith("**") for row in table), name
    assert_png(out / "plot_real_fraction.png")
    assert "(contact_sheet.png)" in text  # real_only beside pretrain_finetune at 50 %
    sheet = np.asarray(Image.open(out / "contact_sheet.png").convert("RGB"))
    assert sheet.shape[1] > 7 * 160 and len(np.unique(sheet.reshape(-1, 3), axis=0)) > 100
    assert_png(out / "contact_sheet_hardest.png")  # the frames of the hardest test groups
    assert "(contact_sheet_hardest.png)" in text.split("## Hardest test groups", 1)[1].split("\n## ", 1)[0]
    for name in ("curves_pretrain.png", "curves_target.png"):  # one line per run of the first seed
        assert_png(out / name)
        assert f"({name})" in text
    pools = list((out / "cache" / "synthetic").glob("*/pool"))
    rendered = config.proxy_target.n + sum(len(native.list_samples(pool)) for pool in pools)
    spent = re.search(rf"renders: {rendered} samples, ([0-9.]+) (s|min|h) of render worker time", text)
    assert len(pools) == 1 and spent and float(spent.group(1)) > 0  # the proxy's run and the pool's


def test_smoke_renders_in_its_data_step_before_any_cell_runs(smoke):
    start = SMOKE_LOG.index(next(line for line in SMOKE_LOG if line.startswith("data: ")))
    first_cell = SMOKE_LOG.index(next(line for line in SMOKE_LOG if line.startswith("[1/")))
    rendering = [number for number, line in enumerate(SMOKE_LOG) if "rendering" in line]
    assert len(rendering) == 2 and all(start < number < first_cell for number in rendering)  # proxy, pool
    assert "proxy target" in SMOKE_LOG[rendering[0]] and "synthetic pool" in SMOKE_LOG[rendering[1]]


def test_smoke_results_store_paths_relative_to_the_study_folder(smoke):
    out, _, _ = smoke
    rows = read_results(out)
    stored = [row[column] for row in rows for column in ("checkpoint", "config") if row[column]]
    assert len(stored) == 2 * 4 + 4  # each cell: checkpoint and cell.json; each baseline: baselines.json
    for path in stored:
        assert not os.path.isabs(path) and "\\" not in path and not path.startswith(".."), path
        assert (out / path).is_file(), path
    assert {row["checkpoint"] for row in rows if row["source"] == "real_only"} == {
        f"cells/{row['cell_id']}/train/best.pt" for row in rows if row["source"] == "real_only"}
    assert str(out) not in (out / "results.csv").read_text()
    records = sorted((out / "cells").glob("*/metrics.json"))
    assert records
    for record in records:
        metrics = read_json(record)
        for checkpoint in (metrics["checkpoint"], metrics["eval"]["checkpoint"]):
            assert not os.path.isabs(checkpoint) and (out / checkpoint).is_file()
        assert (out / metrics["eval"]["data"]).is_dir()
        target = read_json(record.with_name("cell.json"))["target"]
        assert not os.path.isabs(target) and (out / target).resolve() == (out / metrics["eval"]["data"]).resolve()
    for record in (out / "cells").glob("*/*.json"):  # the study's own records (not the runs' in train/)
        assert str(out) not in record.read_text(), record  # no path of this machine


def test_a_moved_study_folder_rewrites_the_same_results_from_its_own_files(smoke, tmp_path, capsys):
    out, _, _ = smoke
    moved = tmp_path / "elsewhere" / "study"
    shutil.copytree(out, moved)
    (moved / "contact_sheet.png").unlink()
    away = out.with_name(out.name + "-away")
    out.rename(away)  # the original folder is gone while the copy writes its outputs
    try:
        assert main(["ablate", "--config", str(SMOKE), "--out", str(moved), "--report-only"]) == 0
    finally:
        away.rename(out)
    assert (moved / "results.csv").read_bytes() == (out / "results.csv").read_bytes()
    assert (moved / "contact_sheet.png").is_file()  # drawn from the copy's own checkpoints
    assert str(moved) in capsys.readouterr().out


def test_smoke_per_group_scores_pool_back_to_the_whole_test_split(smoke):
    out, config, _ = smoke
    with open(out / "results_by_group.csv", newline="") as handle:
        by_group = list(csv.DictReader(handle))
    rows = [row for row in read_results(out) if not row["source"].startswith("baseline:")]
    sequences = {path.name for path in (out / "cache").glob("proxy_target-*/gs3d/test/*")}
    assert len(sequences) >= 2 and len(by_group) == len(rows) * len(sequences)
    for row in rows:
        mine = [r for r in by_group if r["cell_id"] == row["cell_id"]]
        assert {r["test_group"] for r in mine} == sequences
        assert sum(int(r["images"]) for r in mine) == int(row["test_images"])
        for metric, weight in (("iou", "images"), ("abs_rel", "depth_images")):
            pooled = sum(float(r[metric]) * int(r[weight]) for r in mine) / sum(int(r[weight]) for r in mine)
            assert pooled == pytest.approx(float(row[metric]), rel=1e-6), (row["cell_id"], metric)
    text = (out / "results.md").read_text()
    hardest = table_lines(text, "### Abs. Rel. ↓")
    assert len(hardest) - 2 == len(rows) // len(config.matrix.seeds)  # one line per cell configuration
    depth_images = sum(int(r["depth_images"]) for r in by_group if r["cell_id"] == rows[0]["cell_id"])
    assert hardest[0][-1] == f"all ({depth_images})"


def test_constant_depth_predictor_puts_every_pixel_at_that_depth():
    import torch

    from synthglass.engine.evaluate import plane_depth
    from synthglass.study.baselines import ConstantPredictor

    output = ConstantPredictor(glass=True, depth_m=2.5)(torch.zeros(2, 3, 14, 28))
    K = torch.tensor([[[30.0, 0.0, 14.0], [0.0, 30.0, 7.0], [0.0, 0.0, 1.0]]]).repeat(2, 1, 1)
    assert torch.allclose(plane_depth(output["plane"], K), torch.full((2, 14, 28), 2.5, dtype=torch.float64))
    assert bool((torch.sigmoid(output["seg_logits"]) > 0.999).all())
    assert "plane" not in ConstantPredictor(glass=False)(torch.zeros(1, 3, 14, 14))


def test_smoke_baselines_are_the_trivial_predictors_measured_on_the_test_split(smoke):
    out, config, _ = smoke
    rows = {row["source"]: row for row in read_results(out) if row["source"].startswith("baseline:")}
    target = out / read_json(next((out / "cells").glob("*/metrics.json")))["eval"]["data"]
    base = train_config.load_config(config.base_train, list(config.set))
    dataset, _ = loaders.evaluation_dataset("gs3d", target, "test", base.data.width, base.data.height,
                                                0.0, base.data.val_fraction)
    fractions = [float(dataset[i]["glass_mask"].mean()) for i in range(len(dataset))]
    glass = rows["baseline:all_glass"]
    # Everything glass: IoU = the glass fraction, image by image (every test image shows glass).
    assert float(glass["iou"]) == pytest.approx(sum(fractions) / len(fractions), abs=1e-6)
    assert float(rows["baseline:all_background"]["iou"]) == 0.0
    assert glass["abs_rel"] == "" and rows["baseline:all_background"]["abs_rel"] == ""  # no depth predicted
    median = read_json(out / "baselines.json")["baselines"][-1]
    assert median["name"] == "median_depth" and 0.05 < median["depth_m"] < 50.0
    assert math.isfinite(float(rows["baseline:median_depth"]["abs_rel"]))
    assert rows["baseline:untrained"]["seed"] == str(config.matrix.seeds[0])
    before = (out / "baselines.json").stat().st_mtime_ns
    study_run.StudyRunner(config, out, str(SMOKE), device="cpu", log=quiet).write_outputs()
    assert (out / "baselines.json").stat().st_mtime_ns == before  # cached, not measured again


def test_smoke_cells_share_the_test_split_and_one_pretraining(smoke):
    out, config, _ = smoke
    target = out / read_json(next((out / "cells").glob("*/metrics.json")))["eval"]["data"]
    test_frames = len(gs3d.list_frames(target, "test"))
    assert test_frames >= 2 and (target / study_renders.PROXY_RECORD).is_file()
    jobs = set()
    for folder in (out / "cells").iterdir():
        record = read_json(folder / "metrics.json")
        assert record["eval"]["split"] == "test" and out / record["eval"]["data"] == target
        assert record["eval"]["overall"]["images"] == test_frames
        cell = read_json(folder / "cell.json")
        if cell["pretrain"] is not None:
            jobs.add(cell["pretrain"]["job_id"])
    assert len(jobs) == 1  # both fine-tuning fractions start from the same pretraining
    assert [p.name for p in (out / "cache" / "pretrain").iterdir()] == list(jobs)


def test_smoke_real_fraction_subsets_whole_sequences(smoke):
    out, _, _ = smoke
    members = {}
    for folder in (out / "cells").glob("real_only-*"):
        fraction = read_json(folder / "cell.json")["cell"]["real_fraction"]
        record = read_json(folder / "train" / "splits.json")["sources"][0]
        members[fraction] = (set(record["train"]), set(record["val"]))
    (half, half_val), (full, full_val) = members[0.5], members[1.0]
    assert half < full and half_val == full_val
    sequences = {name.split("/")[1] for name in full}
    kept = {name.split("/")[1] for name in half}
    assert len(kept) == math.ceil(0.5 * len(sequences))
    assert {name for name in full if name.split("/")[1] in kept} == half  # whole sequences only


def test_smoke_proxy_sequences_are_the_exports_runs_of_frames(smoke):
    out, config, _ = smoke
    target = out / read_json(next((out / "cells").glob("*/metrics.json")))["eval"]["data"]
    record = read_json(target / study_renders.PROXY_RECORD)
    n = config.proxy_target.frames_per_sequence
    layout = {split: [name for name, _ in gs3d.list_frames(target, split)] for split in gs3d.SPLITS}
    assert record["frames"] == layout
    for split, names in layout.items():
        # Frames in index order, cut into runs of n: frame k of the split is in sequence k // n.
        indices = [int(name.split("/")[2]) for name in names]
        assert indices == sorted(i for i in range(config.proxy_target.n)
                                 if index_split(i, config.proxy_target.test_fraction) == split)
        assert [gs3d.sequence_of(name) for name in names] == [
            f"proxy-target-{split}{k // n:03d}" for k in range(len(names))]


def read_json(path: Path):
    import json

    return json.loads(Path(path).read_text())


def test_rerun_skips_finished_cells(smoke):
    out, config, first = smoke
    stamps = {p: p.stat().st_mtime_ns for p in (out / "cells").glob("*/metrics.json")}
    LOG.clear()
    summary = study_run.StudyRunner(config, out, str(SMOKE), device="cpu", log=quiet).run()
    assert summary.finished == [] and summary.failed == []
    assert sorted(summary.skipped) == sorted(first.finished)
    assert sum("finished earlier, skipped" in line for line in LOG) == len(stamps)
    assert not any("rendering" in line for line in LOG)  # the data step found everything there
    assert {p: p.stat().st_mtime_ns for p in stamps} == stamps
    # A cell without metrics.json is evaluated again, from its finished run: not retrained.
    metrics = sorted(stamps)[0]
    best = metrics.parent / "train" / "best.pt"
    best_stamp = best.stat().st_mtime_ns
    metrics.unlink()
    summary = study_run.StudyRunner(config, out, str(SMOKE), device="cpu", log=quiet).run()
    assert summary.finished == [metrics.parent.name] and len(summary.skipped) == len(stamps) - 1
    assert metrics.is_file() and best.stat().st_mtime_ns == best_stamp


def test_a_rerun_keeps_a_finished_training_when_only_the_evaluation_failed(smoke, monkeypatch):
    from synthglass.engine import evaluate

    out, config, _ = smoke
    cell = sorted((out / "cells").glob("real_only-*"))[0]
    best = cell / "train" / "best.pt"
    stamp = best.stat().st_mtime_ns
    (cell / "metrics.json").unlink()

    def broken(*args, **kwargs):
        raise RuntimeError("the evaluation broke")

    with monkeypatch.context() as patch:
        patch.setattr(evaluate, "evaluate_checkpoint", broken)
        summary = study_run.StudyRunner(config, out, str(SMOKE), device="cpu", log=quiet).run()
    assert summary.failed == [cell.name] and "the evaluation broke" in (cell / "error.txt").read_text()
    LOG.clear()
    summary = study_run.StudyRunner(config, out, str(SMOKE), device="cpu", log=quiet).run()
    assert summary.finished == [cell.name] and not (cell / "error.txt").exists()
    assert best.stat().st_mtime_ns == stamp and (cell / "metrics.json").is_file()  # evaluated, not retrained
    assert any("training kept" in line for line in LOG)
    # A training that had not finished when the attempt failed starts over.
    steps = read_json(cell / "done.json")["steps"]
    for name in ("metrics.json", "done.json"):
        (cell / name).unlink()
    (cell / "error.txt").write_text("RuntimeError: the training broke\n")
    summary = study_run.StudyRunner(config, out, str(SMOKE), device="cpu", log=quiet).run()
    assert summary.finished == [cell.name] and best.stat().st_mtime_ns != stamp
    assert read_json(cell / "done.json")["steps"] == steps
    assert [row["step"] for row in csv.DictReader(open(cell / "train" / "train.csv"))][0] == "1"


def test_a_resumed_cell_records_the_seconds_of_every_process_that_trained_it(smoke):
    import torch

    from synthglass.engine import checkpoint as checkpoints

    out, config, _ = smoke
    cell = sorted((out / "cells").glob("pretrain_finetune-*"))[0]
    # The process that trained the cell stopped after its last checkpoint, before done.json: it
    # stands for an hour of training.
    last = cell / "train" / "last.pt"
    payload = torch.load(last, weights_only=True)
    assert payload["progress"]["seconds"] > 0
    payload["progress"]["seconds"] = 3600.0
    checkpoints.save(last, {key: value for key, value in payload.items() if key != "format"})
    for name in ("metrics.json", "done.json"):
        (cell / name).unlink()
    started = time.perf_counter()
    summary = study_run.StudyRunner(config, out, str(SMOKE), device="cpu", log=quiet).run()
    wall = time.perf_counter() - started
    assert summary.finished == [cell.name]
    seconds = read_json(cell / "metrics.json")["info"]["train_seconds"]
    assert 3600.0 <= seconds < 3600.0 + wall and read_json(cell / "done.json")["seconds"] == seconds
    (row,) = [row for row in read_results(out) if row["cell_id"] == cell.name]
    assert float(row["train_seconds"]) == seconds


def test_a_failing_cell_is_recorded_and_the_rest_run(smoke, tmp_path):
    out, _, _ = smoke
    missing = tmp_path / "missing_backbone.pth"
    config = load_config(SMOKE, [
        f"cache={out / 'cache'}",  # renders and the proxy target come from the smoke study
        "matrix.sources=[pretrain_finetune, real_only]", "matrix.real_fractions=[1.0]",
        f"pretrain.set=[model.backbone_weights={missing}]"])
    study_out = tmp_path / "failing"
    summary = study_run.StudyRunner(config, study_out, "failing study", device="cpu", log=quiet).run()
    assert len(summary.failed) == 1 and summary.failed[0].startswith("pretrain_finetune-")
    assert len(summary.finished) == 1 and summary.finished[0].startswith("real_only-")
    error = (study_out / "cells" / summary.failed[0] / "error.txt").read_text()
    assert "missing_backbone.pth" in error.splitlines()[0]
    assert not (study_out / "cells" / summary.failed[0] / "metrics.json").exists()
    rows = {row["source"]: row for row in read_results(study_out)}
    assert rows["pretrain_finetune"]["status"] == "failed" and rows["pretrain_finetune"]["iou"] == ""
    assert "missing_backbone.pth" in rows["pretrain_finetune"]["error"]
    assert rows["real_only"]["status"] == "finished" and math.isfinite(float(rows["real_only"]["iou"]))
    text = (study_out / "results.md").read_text()
    assert "## Failed cells" in text and summary.failed[0] in text
    assert os.path.exists(study_out / "plot_real_fraction.png")


def test_a_pool_that_fails_to_render_fails_only_the_cells_that_read_it(smoke, tmp_path):
    out, _, _ = smoke
    cache = tmp_path / "cache"
    for folder in (out / "cache").glob("proxy_target-*"):
        shutil.copytree(folder, cache / folder.name)  # the smoke study's proxy target; the pool is new
    config = load_config(SMOKE, [
        f"cache={cache}",
        "synthetic.seed=7", "synthetic.render.variant=no_such_variant",
        "matrix.sources=[synthetic_only, real_only]", "matrix.real_fractions=[1.0]"])
    LOG.clear()
    summary = study_run.StudyRunner(config, tmp_path / "study", "bad pool", device="cpu", log=quiet).run()
    assert len(summary.failed) == 1 and summary.failed[0].startswith("synthetic_only-")
    assert len(summary.finished) == 1 and summary.finished[0].startswith("real_only-")
    assert any(line.startswith("  FAILED: the synthetic pool") and "no_such_variant" in line for line in LOG)
    error = (tmp_path / "study" / "cells" / summary.failed[0] / "error.txt").read_text().splitlines()[0]
    assert "was not rendered" in error and "no_such_variant" in error


def test_a_run_with_a_higher_epoch_cap_continues_the_finished_shorter_one(smoke, tmp_path):
    out, _, _ = smoke
    cache = tmp_path / "cache"
    for folder in [out / "cache" / "synthetic", *(out / "cache").glob("proxy_target-*")]:
        shutil.copytree(folder, cache / folder.name)  # the smoke study's renders and proxy target

    def run(name: str, epochs: int, *overrides: str) -> tuple[Path, Path]:
        """The study's pretraining job folder and its real_only cell folder after running them."""
        length = f"[train.max_steps=null, train.epochs={epochs}]"
        config = load_config(SMOKE, [f"cache={cache}", "matrix.sources=[synthetic_only, real_only]",
                                     "matrix.real_fractions=[1.0]", f"pretrain.set={length}",
                                     f"finetune.set={length}", *overrides])
        LOG.clear()
        study = study_run.StudyRunner(config, tmp_path / "study", name, device="cpu", log=quiet)  # one --out
        assert len(study.run().finished) == 2
        (job,) = {study.planner.pretrain_id(study_cells.pretrain_of(cell, config))
                  for cell in study.cells if cell.source == "synthetic_only"}
        (cell,) = [study.ids[cell] for cell in study.cells if cell.source == "real_only"]
        return cache / "pretrain" / job, tmp_path / "study" / "cells" / cell

    def losses(folder: Path) -> list[dict]:
        with open(folder / "train" / "train.csv", newline="") as handle:
            return list(csv.DictReader(handle))

    short = run("short", 1)
    before = [losses(folder) for folder in short]
    (zero_shot,) = [row for row in read_results(tmp_path / "study") if row["source"] == "synthetic_only"]
    assert zero_shot["checkpoint"] == f"../cache/pretrain/{short[0].name}/train/best.pt"  # cache outside
    assert (tmp_path / "study" / zero_shot["checkpoint"]).is_file()
    assert len(before[0]) == 3  # 6 training renders, batch 2
    started = time.perf_counter()
    longer = run("longer", 2)
    wall = time.perf_counter() - started
    for short_folder, long_folder, short_losses in zip(short, longer, before):
        assert long_folder.name != short_folder.name
        assert any(f"continues {short_folder.name}" in line for line in LOG)
        assert len(losses(long_folder)) == 2 * len(short_losses) and losses(long_folder)[:len(short_losses)] == short_losses
        assert read_json(long_folder / "done.json")["epochs"] == 2
        assert losses(short_folder) == short_losses  # copied, not moved on
        assert read_json(long_folder / "continues.json")["from"] == short_folder.name
        # Its seconds are the shorter run's (carried by the copied last.pt), counted once, and its own.
        short_seconds = read_json(short_folder / "done.json")["seconds"]
        assert read_json(long_folder / "continues.json")["seconds"] == short_seconds
        assert short_seconds < read_json(long_folder / "done.json")["seconds"] < short_seconds + wall
    # Any other difference (here the seed) starts from scratch.
    run("reseeded", 2, "matrix.seeds=[1]")
    assert not any("continues" in line for line in LOG)


def test_shards_partition_the_cells_and_keep_pretrainings_together(smoke):
    out, config, _ = smoke
    studies = [study_run.StudyRunner(config, out, str(SMOKE), device="cpu", log=quiet, shard=(i, 3))
               for i in range(3)]
    shard_of = {cell: studies[0].shard_of(cell) for cell in studies[0].cells}
    assert all(study.shard_of(cell) == shard_of[cell] for study in studies for cell in study.cells)
    by_job = {}
    for cell, shard in shard_of.items():
        job = study_cells.pretrain_of(cell, config)
        if job is not None:
            by_job.setdefault(job, set()).add(shard)
    assert by_job and all(len(shards) == 1 for shards in by_job.values())
    folders = studies[0].prepare_data()  # everything is rendered already: returns the cached sets
    assert len(folders) == 1 and (folders[0] / ".complete").is_file()
    samples = [p for p in folders[0].iterdir() if p.is_dir()]
    assert samples and all(p.name.isdigit() for p in samples)


def test_report_only_rewrites_the_outputs(smoke, capsys):
    out, _, _ = smoke
    (out / "results.md").unlink()
    assert main(["ablate", "--config", str(SMOKE), "--out", str(out), "--report-only"]) == 0
    assert (out / "results.md").is_file() and "wrote" in capsys.readouterr().out
    assert [row["status"] for row in read_results(out)] == ["finished"] * (4 + 4)  # cells, then baselines


# ----------------------------------------------------------------------------- rows as units

SMOKE_ROWS = ["sources/baselines", "sources/real_only-f0.5", "sources/real_only-f1",
              "sources/pretrain_finetune-n6-f0.5", "sources/pretrain_finetune-n6-f1"]


def test_list_rows_names_each_row_its_cells_and_what_it_needs(capsys):
    assert main(["ablate", "--config", str(SMOKE), "--list-rows"]) == 0
    lines = [line.split("\t") for line in capsys.readouterr().out.splitlines()]
    assert [line[0] for line in lines] == SMOKE_ROWS
    assert [line[1] for line in lines] == ["the baselines"] + ["1 cell(s)"] * 4
    assert lines[0][2] == "needs: target" and lines[1][2] == "needs: target"
    assert re.fullmatch(r"needs: target; pool all-knobs: first 9 renders; pretraining pretrain-n6-s0-\w{8}",
                        lines[3][2])
    # Every table of the CPU study; the names follow the config, not the seeds.
    config = load_config(CPU)
    rows = table_rows.table_rows(config)
    assert list(rows) == list(table_rows.table_rows(load_config(CPU, ["matrix.seeds=[7]"])))
    assert [name for name in rows if name.startswith("knobs/")] == [
        "knobs/pretrain_finetune-n250-all_on-f0.1",
        *[f"knobs/pretrain_finetune-n250-no_{knob}-f0.1" for knob in config.matrix.knobs]]
    assert [name for name in rows if name.startswith("scale/")] == [
        f"scale/pretrain_finetune-n{n}-f0.1" for n in config.matrix.synthetic_sizes]
    assert "sources/synthetic_only-n1000" in rows and "sources/real_only-f0.25" in rows
    assert all(len(row.cells) == len(config.matrix.seeds) for name, row in rows.items()
               if name != table_rows.BASELINES_ROW)
    assert {cell for row in rows.values() for cell in row.cells} == set(study_cells.expand_cells(config))
    # Rows of two tables may be the same cells: they run once.
    assert rows["knobs/pretrain_finetune-n250-all_on-f0.1"].cells == rows["scale/pretrain_finetune-n250-f0.1"].cells


@pytest.mark.parametrize("arguments, message", [
    (["--row", "sources/real_only-f0.5,sources/nope"], "--row sources/nope: no such row; the rows of this "
                                                       "study are: " + ", ".join(SMOKE_ROWS)),
    (["--row", "sources/real_only-f1", "--report-only"], "--row and --report-only exclude each other"),
    (["--rows-from", "rows"], "--rows-from needs --report-only"),
])
def test_a_wrong_row_option_is_one_line_and_exit_status_2(tmp_path, capsys, arguments, message):
    out = tmp_path / "study"
    assert main(["ablate", "--config", str(SMOKE), "--out", str(out), *arguments]) == 2
    error = capsys.readouterr().err
    assert len(error.splitlines()) == 1 and message in error
    assert not out.exists()


IDENTITY_COLUMNS = ("cell_id", "group_id", "source", "real_fraction", "synthetic_size", "knob_off", "mix_ratio",
                    "seed", "target", "status", "error", "train_steps", "test_images", "checkpoint", "config")


def test_one_row_runs_alone_from_an_empty_folder_as_in_the_whole_run(smoke, tmp_path, capsys):
    name = "sources/pretrain_finetune-n6-f0.5"
    out = tmp_path / "row"
    assert main(["ablate", "--config", str(SMOKE), "--out", str(out), "--device", "cpu", "--row", name]) == 0
    assert "1 cells finished" in capsys.readouterr().out
    (cell,) = [folder.name for folder in (out / "cells").iterdir()]  # exactly the row's cell ran
    assert cell.startswith("pretrain_finetune-n6-f0.5-s0-")
    assert len(list((out / "cache" / "pretrain").iterdir())) == 1  # its pretraining, once
    assert len(list((out / "cache" / "synthetic").glob("*/pool"))) == 1
    files = sorted(path.relative_to(out / "rows").as_posix() for path in (out / "rows").rglob("*.csv"))
    assert files == sorted(f"{row}{suffix}" for row in (name, table_rows.BASELINES_ROW)
                           for suffix in (".csv", ".by_group.csv"))
    with open(table_rows.row_file(out / "rows", name), newline="") as handle:
        (line,) = list(csv.DictReader(handle))
    whole = {row["cell_id"]: row for row in read_results(SMOKE_AS_RUN[0])}
    assert line["cell_id"] == cell and cell in whole
    for column in IDENTITY_COLUMNS + tuple(METRIC_NAMES):  # the same cell and the same numbers
        assert line[column] == whole[cell][column], column
    for row in read_results(out):  # the whole matrix in results.csv, the other rows pending
        assert row["status"] == ("finished" if row["cell_id"] == cell or row["source"].startswith("baseline:")
                                 else "pending")
    with open(table_rows.group_file(out / "rows", name), newline="") as handle:
        groups = list(csv.DictReader(handle))
    with open(SMOKE_AS_RUN[0] / "results_by_group.csv", newline="") as handle:
        assert groups == [line for line in csv.DictReader(handle) if line["cell_id"] == cell] != []


def test_a_report_from_row_files_alone_is_the_whole_runs(smoke, tmp_path, capsys):
    ran = SMOKE_AS_RUN[0]
    assert sorted(path.relative_to(ran / "rows").as_posix() for path in (ran / "rows").rglob("*.csv")) == sorted(
        f"{row}{suffix}" for row in SMOKE_ROWS for suffix in (".csv", ".by_group.csv"))
    out = tmp_path / "no-cells"  # no cell folder, no cache: only the row files
    assert main(["ablate", "--config", str(SMOKE), "--out", str(out), "--report-only",
                 "--rows-from", str(ran / "rows")]) == 0
    assert "4 cell(s) read from the row files" in capsys.readouterr().out
    for name in ("results.csv", "results_by_group.csv"):
        assert (out / name).read_text() == (ran / name).read_text(), name
    mine, theirs = ((folder / "results.md").read_text() for folder in (out, ran))
    tables = [[line for line in text.splitlines() if line.startswith("|")] for text in (mine, theirs)]
    assert tables[0] == tables[1] and len(tables[0]) > 10  # every table of results.md, hardest groups too
    assert "(plot_real_fraction.png)" in mine and "(contact_sheet.png)" not in mine
    assert not (out / "cells").exists() and not (out / "rows").exists()  # row files are read, not written
    # A cell that the study folder holds finished wins over its row file.
    study = study_run.StudyRunner(load_config(SMOKE), out, str(SMOKE), device="cpu", log=quiet)
    cell = next(cell for cell in study.cells if cell.source == "real_only" and cell.real_fraction == 1.0)
    finish_with_made_up_metrics(study, cell, 0.125)
    assert main(["ablate", "--config", str(SMOKE), "--out", str(out), "--report-only",
                 "--rows-from", str(ran / "rows")]) == 0
    ious = {row["cell_id"]: row["iou"] for row in read_results(out)}
    assert ious[study.ids[cell]] == "0.125"
    assert {k: v for k, v in ious.items() if k != study.ids[cell]} == {
        row["cell_id"]: row["iou"] for row in read_results(ran) if row["cell_id"] != study.ids[cell]}
