"""`synthglass ablate`: the domain-gap study — a matrix of training runs evaluated on one test split."""

from __future__ import annotations

import argparse
from pathlib import Path

from synthglass.errors import UserError
from synthglass.job.run import Shard
from synthglass.study.renders import RenderFailed
from synthglass.study.study_config import documented_config, load_config

NAME = "ablate"
HELP = ("run the domain-gap study of a YAML config (sources, real-data budget, synthetic scale, "
        "leave-one-out knobs); finished cells are skipped on rerun")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--config", type=Path, required=True,
                        help="study config: a YAML file or a packaged name, e.g. domain_gap_smoke "
                             "(synthglass configs)")
    parser.add_argument("--out", type=Path, default=None, help="study folder (default: runs/<config name>)")
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                        help="override a field of the study config (dotted keys, YAML values; repeatable), "
                             "e.g. --set real.root=/data/gs3d --set 'matrix.seeds=[0, 1, 2]'")
    parser.add_argument("--device", default="auto", choices=["auto", "cpu", "cuda"],
                        help="auto: the GPU when CUDA is available, else CPU")
    parser.add_argument("--threads", type=int, default=None,
                        help="torch CPU threads (default: the training config's)")
    parser.add_argument("--prepare", action="store_true",
                        help="only render and export the data the cells need (then start --shard jobs)")
    parser.add_argument("--shard", default="0/1",
                        help="run only shard i of K (i/K) of the cells, e.g. one per GPU after --prepare; "
                             "cells that share a pretraining run in the same shard")
    parser.add_argument("--report-only", action="store_true",
                        help="run nothing: rewrite results.csv, results.md and the plots from the "
                             "finished cells")
    parser.add_argument("--list-rows", action="store_true",
                        help="print each row of the study's tables (its name, its cells, the synthetic "
                             "sets and pretrainings it needs) and exit")
    parser.add_argument("--row", dest="rows", action="append", default=None, metavar="NAME",
                        help="run only the cells of this row of the tables (--list-rows names them; "
                             "repeatable or a comma list), with only the data and pretrainings they "
                             "need; --shard then splits those cells, --prepare renders their data only")
    parser.add_argument("--rows-from", type=Path, default=None, metavar="FOLDER",
                        help="with --report-only: take the cells that the study folder does not hold "
                             "finished or failed from the row files in FOLDER (a study's rows/ folder "
                             "or a copy of it); the study folder's own cells win")
    parser.add_argument("--print-config", action="store_true",
                        help="print the resolved study config, every field with its docstring, and exit")


def run(args: argparse.Namespace) -> int:
    from synthglass.study.run import StudyRunner  # deferred: loads torch

    if args.threads is not None and args.threads < 1:
        raise UserError(f"--threads must be >= 1, got {args.threads}")
    config = load_config(args.config, args.overrides)
    if args.print_config:
        print(documented_config(config), end="")
        return 0
    shard = Shard.parse(args.shard)
    if sum((args.prepare, args.report_only)) > 1:
        raise UserError("--prepare and --report-only exclude each other")
    if args.rows is not None and args.report_only:
        raise UserError("--row and --report-only exclude each other (--report-only rewrites the outputs "
                        "of every row)")
    if args.rows_from is not None and not args.report_only:
        raise UserError("--rows-from needs --report-only (a run writes its rows' files into <out>/rows)")
    out = args.out if args.out is not None else Path("runs") / args.config.stem
    study = StudyRunner(config, out, str(args.config), device=args.device, threads=args.threads,
                        shard=(shard.index, shard.count), rows=args.rows,
                        rows_from=args.rows_from)  # renders nothing yet
    if args.list_rows:
        for row in study.rows.values():
            sets, jobs = study.row_needs(row)
            what = f"{len(row.cells)} cell(s)" if row.cells else "the baselines"
            needs = "; ".join(["target"] + [", ".join(sets)] * bool(sets)
                              + ["pretraining " + ", ".join(jobs)] * bool(jobs))
            print(f"{row.name}\t{what}\tneeds: {needs}")
        return 0
    if args.report_only:
        outputs = study.write_outputs()
        print("wrote " + ", ".join(outputs.values()))
        return 0
    if args.prepare:
        folders = study.prepare_data(study.selected_cells())  # the rows' cells, whatever --shard says
        if study.render_failures:
            raise RenderFailed(f"{len(study.render_failures)} synthetic set(s) could not be rendered: "
                               f"{next(iter(study.render_failures.values()))}")
        print(f"ready: the target {study.target} and {len(folders)} synthetic set(s) under {study.cache}")
        return 0
    summary = study.run()
    print(f"{len(summary.finished)} cells finished, {len(summary.skipped)} skipped (finished earlier), "
          f"{len(summary.failed)} failed; wrote " + ", ".join(summary.outputs.values()))
    return 1 if summary.failed else 0
