"""The domain-gap study (`synthglass ablate`): a matrix of training runs, every one evaluated on
the same test split of the target domain, and the tables and plots that compare them.

`<out>/` holds `study.yaml` (the resolved study config), `cells/<cell id>/` per cell and seed
(`cell.json`: what the cell is and its resolved training configs; `train/`: its run;
`metrics.json`: written atomically when the cell is finished; `error.txt` when it failed),
`results.csv`, `results.md` and the plots (`plot_real_fraction.png`, `plot_synthetic_size.png`,
`plot_knobs.png`). Renders, exports and pretraining runs live in the cache folder
(`study.renders`, `<cache>/pretrain/<job id>/`) and are shared between cells. Paths in
results.csv and metrics.json are relative to `<out>` (`study.stored_paths`).

`StudyRunner.run` takes three steps in order: `prepare_data` renders what this shard's cells
need (the proxy target, the synthetic views; nothing else renders), the cells run (each trains
and is evaluated; a pretraining trains once for every cell that needs it), and `write_outputs`
writes the tables and plots (`study.outputs`).

A study can run row by row (`rows`: the rows of its tables, `table_rows`): only those rows'
cells, their data and their pretrainings, with the same cell ids as a whole run; the outputs
step writes each row's file (`<out>/rows/`) once its cells are all finished or failed, and
`rows_from` rebuilds the outputs from such files for cells whose folders are gone.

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
import os
import shutil
import time
import traceback
from dataclasses import asdict, dataclass, field
from pathlib import Path

import yaml

from synthglass import atomic
from synthglass.engine import evaluate
from synthglass.engine.train import train as train_run
from synthglass.errors import UserError
from synthglass.formats.jsonio import read_json
from synthglass.identity import config_digest, differences
from synthglass.study import cells as study_cells, renders as study_renders, outputs as study_outputs
from synthglass.study import table_rows
from synthglass.study.cells import CellSpec, Planner, PretrainSpec
from synthglass.study.rows import flat_metrics
from synthglass.study.stored_paths import relative_path
from synthglass.study.study_config import AblationConfig, config_to_dict

CELL_FORMAT = "synthglass-ablation-cell/1"


def write_json_atomic(path: Path, value) -> None:
    """JSON to a temporary file in the same folder, flushed to disk, then renamed over `path`."""
    with atomic.replacing(path, fsync=True) as temporary, open(temporary, "w", encoding="utf-8") as handle:
        json.dump(value, handle, indent=1, sort_keys=True, allow_nan=True)
        handle.write("\n")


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
    """One study folder: plans the cells, renders the data they need (`prepare_data`), runs the
    missing cells, writes the outputs. Constructing one reads configs and computes ids only: it
    renders, trains and writes nothing."""

    def __init__(self, config: AblationConfig, out: Path | str, origin: str, device: str = "auto",
                 threads: int | None = None, log=print, shard: tuple[int, int] = (0, 1),
                 rows: list[str] | None = None, rows_from: Path | str | None = None):
        """`shard` (i, K): run only the cells of shard i of K (cells sharing a pretraining stay
        together). `rows`: run only the cells of these rows (`table_rows.select_rows`: names or
        comma lists; UserError for a name that is not a row), the shard then splits those.
        `rows_from`: a folder of row files that the outputs step reads for the cells this study
        folder does not hold finished or failed (`outputs.merge_row_files`)."""
        self.config, self.out, self.origin = config, Path(out), origin
        self.rows_from = None if rows_from is None else Path(rows_from)
        self.device, self.threads, self.log, self.shard = device, threads, log, shard
        self.cache = Path(config.cache) if config.cache else self.out / "cache"
        self.failed_pretraining: dict[str, str] = {}
        self.render_failures: dict[Path, str] = {}
        """View folder -> why its render failed (`prepare_data`): the cells that read it fail."""
        self.target = study_renders.target_folder(config, self.cache, origin)  # a path: prepare_data makes it
        self.sets = study_renders.SyntheticSets(config, self.cache)
        target_identity = ({"proxy_target": config_digest(study_renders.proxy_identity(config), 8)}
                           if config.proxy_target is not None else {"root": config.real.root})
        self.planner = Planner(config, origin, target_identity, self.sets.identity)
        self.tables = study_cells.table_cells(config)
        self.cells = study_cells.expand_cells(config)
        self.ids = {cell: self.planner.cell_id(cell) for cell in self.cells}
        self.groups = {cell: self.planner.group_id(cell) for cell in self.cells}
        self.rows = table_rows.table_rows(config)
        self.selected_rows = None if rows is None else table_rows.select_rows(self.rows, rows)

    # ------------------------------------------------------------------ running

    def selected_cells(self) -> list[CellSpec]:
        """The cells of the selected rows (every cell without `rows`), each once, in run order
        (`cells.run_order`)."""
        if self.selected_rows is None:
            cells = self.cells
        else:
            chosen = {cell for row in self.selected_rows for cell in row.cells}
            cells = [cell for cell in self.cells if cell in chosen]
        return study_cells.run_order(cells, self.config)

    def shard_cells(self) -> list[CellSpec]:
        """The cells this shard runs of the selected ones (`selected_cells`), in run order."""
        return [cell for cell in self.selected_cells() if self.shard_of(cell) == self.shard[0]]

    def row_needs(self, row: table_rows.TableRow) -> tuple[list[str], list[str]]:
        """What running `row` needs besides the target: its synthetic sets (`pool all-knobs: first
        1098 renders`: the pool of every knob on or of one knob off, and the first renders of it
        that its runs read) and the ids of its pretraining jobs."""
        sets = [f"pool {knob or study_cells.ALL_KNOBS}: first " + ", ".join(map(str, sorted(sizes)))
                + " renders" for knob, sizes in self.synthetic_needs(list(row.cells)).items()]
        jobs = {self.planner.pretrain_id(job): None for job in
                (study_cells.pretrain_of(cell, self.config) for cell in row.cells) if job is not None}
        return sets, list(jobs)

    def synthetic_needs(self, cells: list[CellSpec]) -> dict[str | None, set[int]]:
        """Knob switched off (None: the main pool) -> the run lengths of its views that the runs
        and pretrainings of `cells` read; the main pool first."""
        sizes: dict[str | None, set[int]] = {}
        for cell in cells:
            job = study_cells.pretrain_of(cell, self.config)
            runs = [self.planner.cell_config(cell)]
            if job is not None:
                runs.append(self.planner.pretrain_config(job))
            for train in filter(None, runs):
                for knob, n in study_cells.synthetic_sets(train):
                    sizes.setdefault(knob, set()).add(n)
        return {knob: sizes[knob] for knob in sorted(sizes, key=lambda knob: (knob is not None, knob or ""))}

    def run(self) -> AblationSummary:
        """Render the data of this shard's cells (`prepare_data`), run the cells that are not
        finished, write the outputs (`write_outputs`)."""
        cells = self.shard_cells()
        total = len(cells)
        shard = f" (shard {self.shard[0]}/{self.shard[1]})" if self.shard[1] > 1 else ""
        if self.selected_rows is not None:
            shard += " of the row(s) " + ", ".join(row.name for row in self.selected_rows)
        self.log(f"target: {self.target} ({self.config.target_label}); "
                 f"{total} of {len(self.cells)} cells{shard}")
        self.prepare_data(cells)
        self.out.mkdir(parents=True, exist_ok=True)
        (self.out / "study.yaml").write_text(yaml.safe_dump(config_to_dict(self.config), sort_keys=False),
                                             encoding="utf-8")
        summary = AblationSummary()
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

    def prepare_data(self, cells: list[CellSpec] | None = None) -> list[Path]:
        """The one step of a study that renders: make the target (a missing proxy target is
        rendered and exported; a real dataset is only checked) and the synthetic views that the
        runs and pretrainings of `cells` (default: every cell of the matrix) read, rendering only
        what is missing. Cells and pretrainings then only train (`cells.resolve_roots` maps their
        data to these folders and never renders). A pool whose render fails is logged and kept in
        `render_failures`, and the cells that read it fail with its message; the others still
        run. Returns the synthetic view folders.

        UserError (the target is not there or holds something else), RenderFailed (the proxy
        target's render): nothing can run without the target."""
        cells = self.cells if cells is None else cells
        self.log(f"data: the target and the synthetic sets of {len(cells)} cells "
                 "(what is missing is rendered)")
        study_renders.prepare_target(self.config, self.cache, self.origin, self.log)
        sizes = self.synthetic_needs(cells)  # knob switched off -> run lengths of its views
        views = []
        for knob in sizes:  # the main pool first
            try:
                views += self.sets.render_views(knob, sorted(sizes[knob]), self.log)
            except Exception as error:  # as a failing cell: recorded, and the cells without it still run
                message = f"{type(error).__name__}: {str(error).strip() or 'no message'}"
                self.log(f"  FAILED: the synthetic pool {self.sets.pool_folder(knob)}: {message}")
                for n in sizes[knob]:
                    self.render_failures[self.sets.view_folder(knob, n)] = message
        return sorted(views)

    def _view_folder(self, knob: str | None, n: int) -> Path:
        """The folder of a synthetic set for `resolve_roots`; RenderFailed when its render failed."""
        folder = self.sets.view_folder(knob, n)
        if folder in self.render_failures:
            raise study_renders.RenderFailed(f"the synthetic set {folder} was not rendered: "
                                          f"{self.render_failures[folder]}")
        return folder

    def _cell_record(self, cell: CellSpec) -> dict:
        job = study_cells.pretrain_of(cell, self.config)
        return {"format": CELL_FORMAT, "cell_id": self.ids[cell], "group_id": self.groups[cell],
                "cell": asdict(cell), "target": relative_path(self.target, self.out),
                "target_kind": self.config.target_label,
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
            "checkpoint": relative_path(checkpoint, self.out), "metrics": flat_metrics(report["overall"]),
            "info": info,
            # the evaluation's own paths as the study's records store them (stored_paths)
            "eval": {**report, "checkpoint": relative_path(checkpoint, self.out),
                     "data": relative_path(self.target, self.out)}})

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
        mine = comparable(read_json(folder / Path(records).name))
        if mine is None:
            return
        shorter = {}  # folder -> its epoch cap
        for record in sorted(folder.parent.glob(records)):
            other = record.parent
            if other == folder or not (other / "done.json").is_file():
                continue
            theirs = comparable(read_json(record))
            changed = differences(theirs, mine) if theirs is not None else []
            if len(changed) == 1 and changed[0][0] == epochs_key and changed[0][1] < changed[0][2]:
                shorter[other] = changed[0][1]
        if not shorter:
            return
        other = max(shorter, key=shorter.get)
        partial = folder / ".train.copying"
        shutil.rmtree(partial, ignore_errors=True)
        shutil.copytree(other / "train", partial)
        seconds = read_json(other / "done.json").get("seconds") or 0.0
        write_json_atomic(folder / "continues.json", {"from": other.name, "epochs": shorter[other],
                                                      "seconds": seconds})
        os.replace(partial, folder / "train")
        self.log(f"  continues {other.name}: the same run with a cap of {shorter[other]} epochs is its start")

    def _train(self, train: dict, folder: Path, init: Path | None, origin: str) -> tuple[Path, dict]:
        """Train `train` (placeholder roots) into folder/train unless done.json says it finished;
        resume an interrupted run. Returns (best.pt, the trainer's summary)."""
        done, run = folder / "done.json", folder / "train"
        if finished_training(folder):
            return run / "best.pt", read_json(done)
        resolved = study_cells.resolve_roots(train, self.target, self._view_folder)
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
        if "out" in summary:  # a path as the study's records store them (stored_paths)
            summary["out"] = relative_path(summary["out"], self.out)
        write_json_atomic(done, summary)
        return best, summary

    # ------------------------------------------------------------------ outputs

    def write_outputs(self) -> dict[str, str]:
        """results.csv, results_by_group.csv, results.md and the plots from whatever cells are
        finished (`outputs.write_outputs`); renders and trains nothing."""
        return study_outputs.write_outputs(self)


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
