"""The outputs step of a study (`StudyRunner.write_outputs`): read what the cells' folders hold so
far into rows, then write results.csv and results_by_group.csv (`results_csv`), the plots
(`plots`), the contact sheets (`sheet`) and results.md (`results_md`).

The functions take the study's `run.StudyRunner` (its config, folders, planner and cells) and
never run a cell or render; the baselines are measured here once (`baselines`, cached in
baselines.json). The step also writes the row file of every row whose cells are all finished or
failed (`table_rows`), and with `study.rows_from` (a folder of row files) it fills the cells that
the study folder does not hold finished or failed from those files: the study folder's own
outcome of a cell wins over a row file's.
"""

from __future__ import annotations

from pathlib import Path

from synthglass.formats.jsonio import read_json
from synthglass.study import cells as study_cells, renders as study_renders, table_rows
from synthglass.study.aggregate import Group, group_rows, sheet_test_groups
from synthglass.study.plots import (plot_knobs, plot_learning_curves, plot_real_fraction, plot_synthetic_size,
                                    validation_curve)
from synthglass.study.results_csv import write_csv, write_group_csv
from synthglass.study.results_md import ReportTables, render_markdown, write_markdown
from synthglass.study.rows import CellRow, read_cell_outcome
from synthglass.study.recipes import BASELINE_PREFIX
from synthglass.study.stored_paths import relative_path, study_path

PLOT_FILES = {"real_fraction": "plot_real_fraction.png", "synthetic_size": "plot_synthetic_size.png",
              "knobs": "plot_knobs.png", "curves_pretrain": "curves_pretrain.png",
              "curves_target": "curves_target.png", "sheet": "contact_sheet.png",
              "sheet_hardest": "contact_sheet_hardest.png"}


def write_outputs(study) -> dict[str, str]:
    """results.csv, results_by_group.csv, results.md and the plots from whatever cells of `study`
    (a `run.StudyRunner`) are finished. Returns {output name: path written}."""
    from synthglass.engine.evaluate import METRIC_NAMES  # deferred: loads torch

    study.out.mkdir(parents=True, exist_ok=True)
    metric_names = list(METRIC_NAMES)
    baselines = baseline_rows(study)
    rows = cell_rows(study)
    table_rows.write_row_files(study.out / table_rows.ROWS_FOLDER, study.rows, study.ids,
                               {row.cell_id: row for row in rows}, baselines, metric_names,
                               study.config.target_label)
    from_files = 0
    if study.rows_from is not None:
        rows, baselines, from_files = merge_row_files(study, rows, baselines, metric_names)
    write_csv(study.out / "results.csv", rows + baselines, list(METRIC_NAMES), study.config.target_label)
    write_group_csv(study.out / "results_by_group.csv", rows, list(METRIC_NAMES))
    outputs = {"csv": str(study.out / "results.csv"), "group_csv": str(study.out / "results_by_group.csv"),
               "md": str(study.out / "results.md")}
    tables = report_tables(study, rows, baselines)
    if from_files:
        study.log(f"{from_files} cell(s) read from the row files of {study.rows_from}: the contact "
                  "sheets and learning curves leave them out (their folders are not here)")
    plots = draw_plots(study, tables, keep_old=study.rows_from is not None)
    plots.update(draw_sheets(study, tables, keep_old=study.rows_from is not None))
    outputs.update({name: str(study.out / file) for name, file in plots.items()})
    tables.notes = notes(study, rows)
    report = study.config.report
    text = render_markdown(tables, list(report.table_metrics), list(report.plot_metrics), plots)
    write_markdown(study.out / "results.md", text)
    return outputs


# ----------------------------------------------------------------------------- rows


def cell_rows(study) -> list[CellRow]:
    """Every cell of the matrix as a row (finished, failed or pending), with the pretraining job it
    starts from (what its seeds share, `aggregate.spread_over`)."""
    rows = []
    for cell in study.cells:
        job = study_cells.pretrain_of(cell, study.config)
        row = CellRow(cell_id=study.ids[cell], group_id=study.groups[cell], source=cell.source,
                      seed=cell.seed, real_fraction=cell.real_fraction, synthetic_size=cell.synthetic_size,
                      knob_off=cell.knob, mix_ratio=cell.mix_ratio,
                      pretraining=None if job is None else study.planner.pretrain_id(job),
                      own_run=study.planner.cell_config(cell) is not None)
        rows.append(read_cell_outcome(row, study.out / "cells" / study.ids[cell], study.out))
    return rows


def merge_row_files(study, rows: list[CellRow], baselines: list[CellRow],
                    metric_names: list[str]) -> tuple[list[CellRow], list[CellRow], int]:
    """`rows` with each pending cell's outcome (status, error, metrics, timings, stored paths,
    per-test-group scores) taken from the row files of `study.rows_from` when they hold it, and
    the baselines from there when the study folder has none; a cell finished or failed in the
    study folder keeps its own. Returns (rows, baselines, how many cells came from files)."""
    found = table_rows.read_row_files(Path(study.rows_from), study.rows, metric_names)
    merged, from_files = [], 0
    for row in rows:
        saved = found.get(row.cell_id)
        if row.status == "pending" and saved is not None:
            row.status, row.error, row.metrics = saved.status, saved.error, saved.metrics
            row.info, row.test_groups = saved.info, saved.test_groups
            from_files += 1
        merged.append(row)
    if not baselines:
        baselines = [row for row in found.values() if row.source.startswith(BASELINE_PREFIX)]
    return merged, baselines, from_files


def baseline_rows(study) -> list[CellRow]:
    """The baselines (`study.baselines`) as finished rows of the sources table; none while the
    target's test split does not exist yet."""
    from synthglass.study import baselines  # deferred: loads torch

    if not (study.target / "test").is_dir():
        return []
    measured = baselines.study_baselines(study.out, study.target, study.planner.target_identity,
                                         study.planner.finetune_base, list(study.config.matrix.seeds),
                                         study.config.eval.batch_size, study.device)
    config = relative_path(study.out / "baselines.json", study.out)
    rows = []
    for record in measured:
        source = BASELINE_PREFIX + record["name"]
        info = {"test_images": record["test_images"], "config": config}
        rows.append(CellRow(cell_id=f"{source}-s{record['seed']}", group_id=source, source=source,
                            seed=record["seed"], status="finished", metrics=record["metrics"], info=info,
                            own_run=False))
    return rows


def report_tables(study, rows: list[CellRow], baselines: list[CellRow]) -> ReportTables:
    """The groups of each table of results.md, in the matrix's row order (`cells.table_cells`)."""
    groups = group_rows(rows + baselines)

    def group_of(cells) -> Group:
        return groups[study.groups[cells[0]]]

    target = study.config.target_label
    title = "Domain-gap study" + (f" on the {target}" if study.config.is_proxy else " on real data")
    tables = ReportTables(title=title, target=target, is_proxy=study.config.is_proxy,
                          hardest_groups=study.config.report.hardest_groups)
    tables.sources = [group_of(cells) for cells in study.tables["sources"]]
    tables.sources += list(group_rows(baselines).values())
    tables.scale = [group_of(cells) for cells in study.tables["scale"]]
    all_on = {}
    for cells in study.tables["knobs"]:
        group = group_of(cells)
        if group.knob_off is None:
            all_on[group.source] = group
        tables.knobs.append((group.source, group, all_on.get(group.source)))
    return tables


# ----------------------------------------------------------------------------- plots and sheets


def _keep(study, name: str, drawn: bool, plots: dict[str, str], keep_old: bool = False) -> None:
    """Record a drawn plot; remove the file a plot that was not drawn left from an earlier matrix
    (one that this one has no data for), unless `keep_old` (a plot that needs cell folders, in a
    report partly from row files: its old file is left as it is, unlinked)."""
    if drawn:
        plots[name] = PLOT_FILES[name]
    elif not keep_old and (study.out / PLOT_FILES[name]).is_file():
        (study.out / PLOT_FILES[name]).unlink()


def draw_plots(study, tables: ReportTables, keep_old: bool = False) -> dict[str, str]:
    """The metric plots and the learning curves: {name: file in the study folder} of those drawn
    (`keep_old`: see `_keep`, for the learning curves)."""
    metrics = list(study.config.report.plot_metrics)
    plots: dict[str, str] = {}
    knob_pairs = [(s, g, b) for s, g, b in tables.knobs if g.knob_off is not None and b is not None]
    drawn = (("real_fraction", plot_real_fraction, tables.sources),
             ("synthetic_size", plot_synthetic_size, tables.scale),
             ("knobs", plot_knobs, knob_pairs))
    for name, draw, groups in drawn:
        _keep(study, name, draw(study.out / PLOT_FILES[name], groups, metrics, tables.title), plots)
    for name, curves in learning_curves(study).items():
        what = ("pretraining on renders" if name == "curves_pretrain"
                else "runs on the target's training split")
        _keep(study, name, plot_learning_curves(study.out / PLOT_FILES[name], curves, metrics,
                                                f"{tables.title}: {what} (first seed)"), plots, keep_old)
    return plots


def draw_sheets(study, tables: ReportTables, keep_old: bool = False) -> dict[str, str]:
    """The contact sheets of real_only beside pretrain_finetune (`sheet_checkpoints`): the first
    test frames, and the frames of the hardest test groups. {} until both cells are finished
    (`keep_old`: see `_keep`)."""
    checkpoints = sheet_checkpoints(study)
    if not checkpoints:
        return {}
    from synthglass.study.sheet import prediction_sheet  # deferred: loads torch

    frames = study.config.report.sheet_frames
    prediction_sheet(study.out / PLOT_FILES["sheet"], study.target, checkpoints, frames)
    plots = {"sheet": PLOT_FILES["sheet"]}
    hardest = sheet_test_groups(tables.sources, list(study.config.report.plot_metrics), tables.hardest_groups)
    if hardest:
        prediction_sheet(study.out / PLOT_FILES["sheet_hardest"], study.target, checkpoints, frames,
                         test_groups=hardest)
    _keep(study, "sheet_hardest", bool(hardest), plots, keep_old)
    return plots


def sheet_checkpoints(study) -> dict[str, Path]:
    """{"<source> <fraction> %": best.pt} of real_only and pretrain_finetune at the sheet's real
    fraction (first seed, main pool), when both are finished; else {}."""
    config = study.config
    fraction = config.report.sheet_real_fraction or config.matrix.smallest_fraction
    found = {}
    for cell in study.cells:
        if (cell.seed == config.matrix.seeds[0] and cell.real_fraction == fraction and cell.knob is None
                and cell.source in ("real_only", "pretrain_finetune")
                and cell.synthetic_size in (None, config.synthetic_size)):
            record = study.out / "cells" / study.ids[cell] / "metrics.json"
            if record.is_file():
                checkpoint = read_json(record)["checkpoint"]
                found[f"{cell.source} {100 * fraction:g} %"] = study_path(checkpoint, study.out)
    return found if len(found) == 2 else {}


def learning_curves(study) -> dict[str, dict[str, list]]:
    """Validation curves of the first seed's runs so far: the pretrainings ("curves_pretrain",
    one per pool) and the source rows' runs on the target ("curves_target"), each against
    the training images it has seen."""
    first = study.config.matrix.seeds[0]
    pretrain, target = {}, {}
    for cell in study.cells:
        if cell.seed != first:
            continue
        job = study_cells.pretrain_of(cell, study.config)
        if job is not None:
            run = study.cache / "pretrain" / study.planner.pretrain_id(job) / "train"
            if (run / "val.csv").is_file():
                batch = study.planner.pretrain_base["data"]["batch_size"]
                pretrain[job.label()] = validation_curve(run / "val.csv", batch)
        run = study.out / "cells" / study.ids[cell] / "train"
        if study.planner.cell_config(cell) is not None and (run / "val.csv").is_file():
            batch = study.planner.finetune_base["data"]["batch_size"]
            target[cell.label()] = validation_curve(run / "val.csv", batch)
    return {"curves_pretrain": pretrain, "curves_target": target}


# ----------------------------------------------------------------------------- notes


def notes(study, rows: list[CellRow]) -> list[str]:
    """The end of results.md: the failed cells, how many are pending, and the time measured."""
    failed = [row for row in rows if row.status == "failed"]
    pending = [row for row in rows if row.status == "pending"]
    lines = []
    if failed:
        lines += ["## Failed cells", "", *[f"- `{row.cell_id}`: {row.error}" for row in failed],
                  "", "Rerun the same command to retry them (see each cell's error.txt).", ""]
    if pending:
        lines += [f"{len(pending)} cell(s) have not run yet.", ""]
    seconds = sum(row.info.get(key) or 0.0 for row in rows for key in ("train_seconds", "eval_seconds"))
    rendered, render_time = study_renders.render_seconds(render_runs(study))
    lines += [f"Cells: {len(rows) - len(failed) - len(pending)} finished, {len(failed)} failed, "
              f"{len(pending)} pending. Measured time: training and evaluation of the cells "
              f"{_duration(seconds)}, pretraining runs (each counted once) "
              f"{_duration(pretrain_seconds(study, rows))}; renders: {rendered} samples, "
              f"{_duration(render_time)} of render worker time (the sum of their "
              "per-sample times: with nothing beside them, wall time is that over the "
              "number of workers)."]
    return lines


def render_runs(study) -> list[Path]:
    """The render run folders of this study: the proxy target's and each synthetic pool the
    cells train on."""
    runs = []
    if study.config.is_proxy and study.config.proxy_target is not None:
        runs.append(study_renders.proxy_render_folder(study_renders.proxy_identity(study.config), study.cache))
    pools = {study.sets.pool_folder(cell.knob) / "pool" for cell in study.cells
             if cell.synthetic_size is not None}
    return runs + sorted(pools)


def pretrain_seconds(study, rows: list[CellRow] = ()) -> float:
    """Training time of this study's finished pretraining jobs, each counted once: its done.json,
    or where the cache does not hold it, the pretrain_seconds of a finished row that starts from
    it (a row read from a row file)."""
    jobs = {study.planner.pretrain_id(job)
            for job in (study_cells.pretrain_of(cell, study.config) for cell in study.cells) if job}
    recorded = {row.pretraining: row.info["pretrain_seconds"] for row in rows
                if row.status == "finished" and row.info.get("pretrain_seconds") is not None}
    total = 0.0
    for job_id in jobs:
        done = study.cache / "pretrain" / job_id / "done.json"
        if done.is_file():
            total += float(read_json(done).get("seconds") or 0.0)
        else:
            total += float(recorded.get(job_id) or 0.0)
    return total


def _duration(seconds: float) -> str:
    if seconds < 120:
        return f"{seconds:.0f} s"
    return f"{seconds / 60:.1f} min" if seconds < 7200 else f"{seconds / 3600:.1f} h"
