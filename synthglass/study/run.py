"""The domain-gap study (`synthglass ablate`): a matrix of training runs, every one evaluated on
the same test split of the target domain, and the tables and plots that compare them.

`<out>/` holds `study.yaml` (the resolved study config), `cells/<cell id>/` per cell and seed
(`cell.json`: what the cell is and its resolved training configs; `train/`: its run;
`metrics.json`: written atomically when the cell is finished; `error.txt` when it failed),
`results.csv`, `results.md` and the plots (`plot_real_fraction.png`, `plot_synthetic_size.png`,
`plot_knobs.png`). Renders, exports and pretraining runs live in the cache folder
(`study.data`, `<cache>/pretrain/<job id>/`) and are shared between cells.

A rerun skips finished cells (their metrics.json exists), resumes a run that was interrupted
(its last.pt), and retries failed cells: a training that had not finished starts over, a finished
one (done.json and train/best.pt) is kept and only what failed after it runs again. A cell that
fails is recorded (error.txt, status "failed" in results.csv) and the rest still run. A pretraining or a cell's run that differs
from a finished one only by a higher `train.epochs` starts from a copy of it (its first epochs).
Each cell selects its checkpoint (`best.pt`) on a validation split only: pretraining on the
renders' validation split, runs with real data on the real validation sequences; the test split
is read once, by the evaluation.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import time
import traceback
from dataclasses import asdict, dataclass, field
from pathlib import Path

import yaml

from synthglass import atomic
from synthglass.engine import evaluate
from synthglass.engine.evaluate import DEPTH_NAMES, METRIC_NAMES, SEGMENTATION_NAMES
from synthglass.engine.train import train as train_run
from synthglass.errors import UserError
from synthglass.identity import config_digest, differences
from synthglass.study import cells as study_cells, data as study_data, report as study_report
from synthglass.study.baselines import study_baselines
from synthglass.study.cells import CellSpec, Planner, PretrainSpec
from synthglass.study.sheet import prediction_sheet
from synthglass.study.sources import BASELINE_PREFIX
from synthglass.study.study_config import AblationConfig, config_to_dict

CELL_FORMAT = "synthglass-ablation-cell/1"
PLOT_FILES = {"real_fraction": "plot_real_fraction.png", "synthetic_size": "plot_synthetic_size.png",
              "knobs": "plot_knobs.png", "curves_pretrain": "curves_pretrain.png",
              "curves_target": "curves_target.png", "sheet": "contact_sheet.png",
              "sheet_hardest": "contact_sheet_hardest.png"}


def write_json_atomic(path: Path, value) -> None:
    """JSON to a temporary file in the same folder, flushed to disk, then renamed over `path`."""
    with atomic.replacing(path, fsync=True) as temporary, open(temporary, "w", encoding="utf-8") as handle:
        json.dump(value, handle, indent=1, sort_keys=True, allow_nan=True)
        handle.write("\n")


def _read_json(path: Path):
    return json.loads(path.read_text(encoding="utf-8"))


def _cell_run(record: dict) -> dict:
    """What decides a cell's own run, from its cell.json: the cell, its training config, the
    target's folder (named by the target's identity) and the pretraining job it starts from (its id
    names what that is, pool included)."""
    return {"cell": record["cell"], "train": record["train_config"], "target": record["target"],
            "pretrain": (record.get("pretrain") or {}).get("job_id")}


@dataclass
class AblationSummary:
    """What a call did: cell ids run and finished, skipped (finished before) and failed."""

    finished: list[str] = field(default_factory=list)
    skipped: list[str] = field(default_factory=list)
    failed: list[str] = field(default_factory=list)
    outputs: dict[str, str] = field(default_factory=dict)


class StudyRunner:
    """One study folder: plans the cells, runs the missing ones, writes the outputs."""

    def __init__(self, config: AblationConfig, out: Path | str, origin: str, device: str = "auto",
                 threads: int | None = None, log=print, shard: tuple[int, int] = (0, 1), build: bool = True):
        """`shard` (i, K): run only the cells of shard i of K (cells sharing a pretraining stay
        together); `build` False: do not render a missing proxy target (for rewriting outputs)."""
        self.config, self.out, self.origin = config, Path(out), origin
        self.device, self.threads, self.log, self.shard = device, threads, log, shard
        self.cache = Path(config.cache) if config.cache else self.out / "cache"
        self.failed_pretraining: dict[str, str] = {}
        self.target = study_data.target_root(config, self.cache, origin, build)  # may render the proxy
        self.sets = study_data.SyntheticSets(config, self.cache)
        target_identity = ({"proxy_target": config_digest(study_data.proxy_identity(config), 8)}
                           if config.proxy_target is not None else {"root": config.real.root})
        self.planner = Planner(config, origin, target_identity, self.sets.identity)
        self.tables = study_cells.table_cells(config)
        self.cells = study_cells.expand_cells(config)
        self.ids = {cell: self.planner.cell_id(cell) for cell in self.cells}
        self.groups = {cell: self.planner.group_id(cell) for cell in self.cells}

    # ------------------------------------------------------------------ running

    def run(self) -> AblationSummary:
        self.out.mkdir(parents=True, exist_ok=True)
        (self.out / "study.yaml").write_text(yaml.safe_dump(config_to_dict(self.config), sort_keys=False),
                                             encoding="utf-8")
        summary = AblationSummary()
        cells = [cell for cell in study_cells.run_order(self.cells, self.config)
                 if self.shard_of(cell) == self.shard[0]]
        total = len(cells)
        shard = f" (shard {self.shard[0]}/{self.shard[1]})" if self.shard[1] > 1 else ""
        self.log(f"target: {self.target} ({self.config.target_label}); "
                 f"{total} of {len(self.cells)} cells{shard}")
        for number, cell in enumerate(cells, 1):
            cell_id = self.ids[cell]
            folder = self.out / "cells" / cell_id
            if (folder / "metrics.json").is_file():
                self.log(f"[{number}/{total}] {cell_id}: finished earlier, skipped")
                summary.skipped.append(cell_id)
                continue
            self.log(f"[{number}/{total}] {cell_id}: running")
            start = time.perf_counter()
            try:
                self._run_cell(cell, folder)
            except Exception as error:  # a failing cell is recorded; the others still run
                message = record_error(folder, error)
                self.log(f"[{number}/{total}] {cell_id}: FAILED ({message})")
                summary.failed.append(cell_id)
                continue
            self.log(f"[{number}/{total}] {cell_id}: finished in {time.perf_counter() - start:.1f} s")
            summary.finished.append(cell_id)
        summary.outputs = self.write_outputs()
        return summary

    def shard_of(self, cell: CellSpec) -> int:
        """The shard that runs `cell`: by its pretraining job when it has one, so that a
        pretraining is never run by two shards."""
        job = study_cells.pretrain_of(cell, self.config)
        key = self.planner.pretrain_id(job) if job is not None else self.ids[cell]
        return int(config_digest(key, 8), 16) % self.shard[1]

    def prepare(self) -> list[Path]:
        """Render every synthetic set the cells need (the target is built by the constructor), so
        that shards started afterwards only train. Returns the synthetic run folders."""
        folders = {}
        for cell in self.cells:
            job = study_cells.pretrain_of(cell, self.config)
            runs = [self.planner.cell_config(cell)]
            if job is not None:
                runs.append(self.planner.pretrain_config(job))
            for train in filter(None, runs):
                resolved = study_cells.resolve_roots(train, self.target, self.sets.view)
                for source in resolved["data"]["sources"]:
                    if source["kind"] == "native":
                        folders[source["root"]] = Path(source["root"])
        return sorted(folders.values())

    def _cell_record(self, cell: CellSpec) -> dict:
        job = study_cells.pretrain_of(cell, self.config)
        return {"format": CELL_FORMAT, "cell_id": self.ids[cell], "group_id": self.groups[cell],
                "cell": asdict(cell), "target": str(self.target), "target_kind": self.config.target_label,
                "pretrain": None if job is None else {"job_id": self.planner.pretrain_id(job),
                                                      "train_config": self.planner.pretrain_config(job)},
                "train_config": self.planner.cell_config(cell)}

    def _run_cell(self, cell: CellSpec, folder: Path) -> None:
        folder.mkdir(parents=True, exist_ok=True)
        _clear_failure(folder, self.log)
        write_json_atomic(folder / "cell.json", self._cell_record(cell))
        info = {"pretrain_seconds": None, "train_seconds": None, "train_steps": None}
        checkpoint = None
        job = study_cells.pretrain_of(cell, self.config)
        if job is not None:
            checkpoint, pretrain_summary = self._pretrain(job)
            info["pretrain_seconds"] = pretrain_summary.get("seconds")
            info["train_steps"] = pretrain_summary.get("steps")
        own = self.planner.cell_config(cell)
        if own is not None:  # a run of its own, fine-tuning the pretraining when there is one
            origin = f"{self.origin} (cell {self.ids[cell]})"
            if not (folder / "done.json").is_file():
                self._continue_shorter_run(folder, "*/cell.json", _cell_run, "train.train.epochs")
            checkpoint, train_summary = self._train(own, folder, checkpoint, origin)
            info["train_seconds"] = train_summary.get("seconds")
            info["train_steps"] = train_summary.get("steps")
        start = time.perf_counter()
        report = evaluate.evaluate_checkpoint(checkpoint, self.target, "test", self.config.eval.batch_size,
                                              self.config.eval.workers, self.device)
        info["eval_seconds"] = time.perf_counter() - start
        info["test_images"] = report["overall"]["images"]
        write_json_atomic(folder / "metrics.json", {
            "format": CELL_FORMAT, "cell_id": self.ids[cell], "target": self.config.target_label,
            "checkpoint": str(checkpoint), "metrics": flat_metrics(report["overall"]), "info": info,
            "eval": report})

    def _pretrain(self, job: PretrainSpec) -> tuple[Path, dict]:
        """best.pt of the pretraining job (run once, shared by every cell that needs it)."""
        job_id = self.planner.pretrain_id(job)
        if job_id in self.failed_pretraining:
            raise UserError(f"pretraining {job_id} failed earlier in this run: "
                            f"{self.failed_pretraining[job_id]}")
        folder = self.cache / "pretrain" / job_id
        try:
            folder.mkdir(parents=True, exist_ok=True)
            _clear_failure(folder, self.log)
            train = self.planner.pretrain_config(job)
            identity = self.planner.identity(train)
            write_json_atomic(folder / "job.json",
                              {"job_id": job_id, "job": asdict(job), "train_config": train, "identity": identity})
            if not (folder / "done.json").is_file():
                self.log(f"  pretraining {job_id} (shared by every cell that starts from it)")
                self._continue_shorter_run(folder, "*/job.json", lambda record: record.get("identity"),
                                           "train.epochs")  # job files of older versions have no identity
            return self._train(train, folder, None, f"{self.origin} (pretraining {job_id})")
        except Exception as error:
            message = record_error(folder, error)
            self.failed_pretraining[job_id] = message
            raise UserError(f"pretraining {job_id} failed: {message}") from error

    def _continue_shorter_run(self, folder: Path, records: str, comparable, epochs_key: str) -> None:
        """Start a run that has none yet from the finished run (done.json) of the longest other job
        or cell that differs from it only by a lower epoch cap: nothing in the training loop depends
        on the cap (the schedule steps on plateaus), so that run is this one's first epochs and
        raising a cap costs only the new epochs (a run the plateau rule stopped stays stopped).
        `records`: the glob of the other folders' record files (job.json, cell.json), `comparable`:
        a record -> what must match (None: not comparable), `epochs_key`: the cap's dotted key there.
        The other folder is copied, never changed; continues.json says which it was."""
        if (folder / "train").exists():
            return
        (folder / "continues.json").unlink(missing_ok=True)  # from a failed attempt: it starts over
        mine = comparable(_read_json(folder / Path(records).name))
        if mine is None:
            return
        shorter = {}  # folder -> its epoch cap
        for record in sorted(folder.parent.glob(records)):
            other = record.parent
            if other == folder or not (other / "done.json").is_file():
                continue
            theirs = comparable(_read_json(record))
            changed = differences(theirs, mine) if theirs is not None else []
            if len(changed) == 1 and changed[0][0] == epochs_key and changed[0][1] < changed[0][2]:
                shorter[other] = changed[0][1]
        if not shorter:
            return
        other = max(shorter, key=shorter.get)
        partial = folder / ".train.copying"
        shutil.rmtree(partial, ignore_errors=True)
        shutil.copytree(other / "train", partial)
        seconds = _read_json(other / "done.json").get("seconds") or 0.0
        write_json_atomic(folder / "continues.json", {"from": other.name, "epochs": shorter[other],
                                                      "seconds": seconds})
        os.replace(partial, folder / "train")
        self.log(f"  continues {other.name}: the same run with a cap of {shorter[other]} epochs is its start")

    def _train(self, train: dict, folder: Path, init: Path | None, origin: str) -> tuple[Path, dict]:
        """Train `train` (placeholder roots) into folder/train unless done.json says it finished;
        resume an interrupted run. Returns (best.pt, the trainer's summary)."""
        done, run = folder / "done.json", folder / "train"
        if finished_training(folder):
            return run / "best.pt", _read_json(done)
        resolved = study_cells.resolve_roots(train, self.target, self.sets.view)
        if self.threads is not None:
            resolved["train"]["threads"] = self.threads
        config = study_cells.checked_config(resolved, origin)
        resume = (run / "last.pt").is_file()
        summary = train_run(config, run, init=None if resume else init, resume=resume, device=self.device,
                            origin=origin)
        best = run / "best.pt"
        if not best.is_file():
            raise UserError(f"{run}: no best.pt (no validation quantity was finite, or there is no "
                            "validation split): the cell has no checkpoint selected on validation data")
        # `seconds` is the run's whole training time: every process that trained it, and the shorter
        # run it continues (its last.pt, copied, carries that run's seconds).
        summary = {key: value for key, value in summary.items() if key != "validation"}
        write_json_atomic(done, summary)
        return best, summary

    # ------------------------------------------------------------------ outputs

    def rows(self) -> list[study_report.CellRow]:
        rows = []
        for cell in self.cells:
            folder = self.out / "cells" / self.ids[cell]
            row = study_report.CellRow(
                cell_id=self.ids[cell], group_id=self.groups[cell], source=cell.source, seed=cell.seed,
                real_fraction=cell.real_fraction, synthetic_size=cell.synthetic_size, knob_off=cell.knob,
                mix_ratio=cell.mix_ratio, info={"config": str(folder / "cell.json")})
            if (folder / "metrics.json").is_file():
                record = _read_json(folder / "metrics.json")
                row.status, row.metrics = "finished", record["metrics"]
                row.info.update(record.get("info", {}), checkpoint=record.get("checkpoint"))
                row.test_groups = {name: {**flat_metrics(scores), "images": scores["images"],
                                          "depth_images": scores.get("depth_images", 0)}
                                   for name, scores in record.get("eval", {}).get("groups", {}).items()}
            elif (folder / "error.txt").is_file():
                row.status = "failed"
                row.error = (folder / "error.txt").read_text(encoding="utf-8").splitlines()[0]
            rows.append(row)
        return rows

    def baseline_rows(self) -> list[study_report.CellRow]:
        """The baselines (`study.baselines`) as finished rows of the sources table; none while the
        target's test split does not exist yet."""
        if not (self.target / "test").is_dir():
            return []
        measured = study_baselines(self.out, self.target, self.planner.target_identity,
                                   self.planner.finetune_base, list(self.config.matrix.seeds),
                                   self.config.eval.batch_size, self.device)
        rows = []
        for record in measured:
            source = BASELINE_PREFIX + record["name"]
            info = {"test_images": record["test_images"], "config": str(self.out / "baselines.json")}
            rows.append(study_report.CellRow(
                cell_id=f"{source}-s{record['seed']}", group_id=source, source=source, seed=record["seed"],
                status="finished", metrics=record["metrics"], info=info))
        return rows

    def write_outputs(self) -> dict[str, str]:
        """results.csv, results.md and the plots from whatever cells are finished."""
        self.out.mkdir(parents=True, exist_ok=True)
        baseline_rows = self.baseline_rows()
        rows = self.rows()
        target = self.config.target_label
        study_report.write_csv(self.out / "results.csv", rows + baseline_rows, list(METRIC_NAMES), target)
        study_report.write_group_csv(self.out / "results_by_group.csv", rows, list(METRIC_NAMES))
        groups = study_report.group_rows(rows + baseline_rows)

        def group_of(cells: list[CellSpec]) -> study_report.Group:
            return groups[self.groups[cells[0]]]

        title = "Domain-gap study" + (f" on the {target}" if self.config.is_proxy else " on real data")
        study = study_report.ReportTables(title=title, target=target, is_proxy=self.config.is_proxy,
                                          hardest_groups=self.config.report.hardest_groups)
        study.sources = [group_of(cells) for cells in self.tables["sources"]]
        study.sources += list(study_report.group_rows(baseline_rows).values())
        study.scale = [group_of(cells) for cells in self.tables["scale"]]
        baselines = {}
        for cells in self.tables["knobs"]:
            group = group_of(cells)
            if group.knob_off is None:
                baselines[group.source] = group
            study.knobs.append((group.source, group, baselines.get(group.source)))
        metrics = list(self.config.report.plot_metrics)
        outputs = {"csv": str(self.out / "results.csv"), "group_csv": str(self.out / "results_by_group.csv"),
                   "md": str(self.out / "results.md")}
        plots = {}
        knob_pairs = [(s, g, b) for s, g, b in study.knobs if g.knob_off is not None and b is not None]
        drawn = (("real_fraction", study_report.plot_real_fraction, study.sources),
                 ("synthetic_size", study_report.plot_synthetic_size, study.scale),
                 ("knobs", study_report.plot_knobs, knob_pairs))
        for name, draw, groups_drawn in drawn:
            path = self.out / PLOT_FILES[name]
            if draw(path, groups_drawn, metrics, title):
                plots[name] = PLOT_FILES[name]
                outputs[name] = str(path)
            elif path.is_file():
                path.unlink()  # a plot of an earlier matrix that this one has no data for
        for name, curves in self.learning_curves().items():
            path = self.out / PLOT_FILES[name]
            what = "pretraining on renders" if name == "curves_pretrain" else "runs on the target's training split"
            if study_report.plot_learning_curves(path, curves, metrics, f"{title}: {what} (first seed)"):
                plots[name] = PLOT_FILES[name]
                outputs[name] = str(path)
            elif path.is_file():
                path.unlink()
        sheet = self.sheet_checkpoints()
        if sheet:
            prediction_sheet(self.out / PLOT_FILES["sheet"], self.target, sheet, self.config.report.sheet_frames)
            plots["sheet"] = PLOT_FILES["sheet"]
            outputs["sheet"] = str(self.out / PLOT_FILES["sheet"])
            hardest = study_report.sheet_test_groups(study.sources, metrics, study.hardest_groups)
            path = self.out / PLOT_FILES["sheet_hardest"]
            if hardest:
                prediction_sheet(path, self.target, sheet, self.config.report.sheet_frames,
                                 test_groups=hardest)
                plots["sheet_hardest"] = PLOT_FILES["sheet_hardest"]
                outputs["sheet_hardest"] = str(path)
            elif path.is_file():
                path.unlink()
        failed = [row for row in rows if row.status == "failed"]
        pending = [row for row in rows if row.status == "pending"]
        if failed:
            study.notes += ["## Failed cells", "", *[f"- `{row.cell_id}`: {row.error}" for row in failed],
                            "", "Rerun the same command to retry them (see each cell's error.txt).", ""]
        if pending:
            study.notes += [f"{len(pending)} cell(s) have not run yet.", ""]
        seconds = sum(row.info.get(key) or 0.0 for row in rows for key in ("train_seconds", "eval_seconds"))
        rendered, render_time = study_data.render_seconds(self.render_runs())
        study.notes += [f"Cells: {len(rows) - len(failed) - len(pending)} finished, {len(failed)} failed, "
                        f"{len(pending)} pending. Measured time: training and evaluation of the cells "
                        f"{_duration(seconds)}, pretraining runs (each counted once) "
                        f"{_duration(self._pretrain_seconds())}; renders: {rendered} samples, "
                        f"{_duration(render_time)} of render worker time (the sum of their "
                        "per-sample times: with nothing beside them, wall time is that over the "
                        "number of workers)."]
        md = study_report.render_markdown(study, list(self.config.report.table_metrics), metrics, plots)
        study_report.write_markdown(self.out / "results.md", md)
        return outputs

    def sheet_checkpoints(self) -> dict[str, Path]:
        """{"<source> <fraction> %": best.pt} of real_only and pretrain_finetune at the sheet's real
        fraction (first seed, main pool), when both are finished; else {}."""
        fraction = self.config.report.sheet_real_fraction or self.config.matrix.smallest_fraction
        found = {}
        for cell in self.cells:
            if (cell.seed == self.config.matrix.seeds[0] and cell.real_fraction == fraction and cell.knob is None
                    and cell.source in ("real_only", "pretrain_finetune")
                    and cell.synthetic_size in (None, self.config.synthetic_size)):
                record = self.out / "cells" / self.ids[cell] / "metrics.json"
                if record.is_file():
                    found[f"{cell.source} {100 * fraction:g} %"] = Path(_read_json(record)["checkpoint"])
        return found if len(found) == 2 else {}

    def learning_curves(self) -> dict[str, dict[str, list]]:
        """Validation curves of the first seed's runs so far: the pretrainings ("curves_pretrain",
        one per pool) and the source rows' runs on the target ("curves_target"), each against
        the training images it has seen."""
        first = self.config.matrix.seeds[0]
        pretrain, target = {}, {}
        for cell in self.cells:
            if cell.seed != first:
                continue
            job = study_cells.pretrain_of(cell, self.config)
            if job is not None:
                run = self.cache / "pretrain" / self.planner.pretrain_id(job) / "train"
                if (run / "val.csv").is_file():
                    batch = self.planner.pretrain_base["data"]["batch_size"]
                    pretrain[job.label()] = study_report.validation_curve(run / "val.csv", batch)
            run = self.out / "cells" / self.ids[cell] / "train"
            if self.planner.cell_config(cell) is not None and (run / "val.csv").is_file():
                batch = self.planner.finetune_base["data"]["batch_size"]
                target[cell.label()] = study_report.validation_curve(run / "val.csv", batch)
        return {"curves_pretrain": pretrain, "curves_target": target}

    def render_runs(self) -> list[Path]:
        """The render run folders of this study: the proxy target's and each synthetic pool the
        cells train on."""
        runs = []
        if self.config.is_proxy and self.config.proxy_target is not None:
            runs.append(study_data.proxy_render_folder(study_data.proxy_identity(self.config), self.cache))
        pools = {self.sets.pool_folder(cell.knob) / "pool" for cell in self.cells
                 if cell.synthetic_size is not None}
        return runs + sorted(pools)

    def _pretrain_seconds(self) -> float:
        """Training time of this study's finished pretraining jobs, each counted once."""
        jobs = {self.planner.pretrain_id(job) for job in (study_cells.pretrain_of(cell, self.config) for cell in self.cells) if job}
        total = 0.0
        for job_id in jobs:
            done = self.cache / "pretrain" / job_id / "done.json"
            if done.is_file():
                total += float(_read_json(done).get("seconds") or 0.0)
        return total


def finished_training(folder: Path) -> bool:
    """Whether the run of a cell or pretraining folder is finished: done.json (written once the run
    has ended) and the checkpoint it selected, train/best.pt."""
    return (folder / "done.json").is_file() and (folder / "train" / "best.pt").is_file()


def _clear_failure(folder: Path, log) -> None:
    """Before retrying a folder whose last attempt failed (error.txt): a training that had not
    finished starts over (its run folder is removed), a finished one is kept, so that only the
    step that failed after it (the evaluation, a later write) runs again."""
    if not (folder / "error.txt").is_file():
        return
    if finished_training(folder):
        log(f"  {folder.name}: the last attempt failed after its training had finished: training kept")
    else:
        shutil.rmtree(folder / "train", ignore_errors=True)
        (folder / "done.json").unlink(missing_ok=True)
    (folder / "error.txt").unlink()


def record_error(folder: Path, error: Exception) -> str:
    """Write error.txt (the message, then the traceback) into `folder`; the message's first line."""
    message = str(error).strip() or type(error).__name__
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "error.txt").write_text(f"{type(error).__name__}: {message}\n\n{traceback.format_exc()}",
                                      encoding="utf-8")
    return message.splitlines()[0]


def _duration(seconds: float) -> str:
    if seconds < 120:
        return f"{seconds:.0f} s"
    return f"{seconds / 60:.1f} min" if seconds < 7200 else f"{seconds / 3600:.1f} h"


def flat_metrics(overall: dict) -> dict[str, float]:
    """The eval report's overall metrics as flat names (engine.evaluate.METRIC_NAMES); nan where
    the report holds null or no depth section."""
    flat = {}
    for section, names in (("segmentation", SEGMENTATION_NAMES), ("depth", DEPTH_NAMES)):
        values = overall.get(section) or {}
        for key, name in names.items():
            value = values.get(key)
            flat[name] = math.nan if value is None else float(value)
    return flat
