"""The rows of a study's tables as units of work and of record: a row is the cells of one table
row, one per seed, under a name that the config decides (`table_rows`); `synthglass ablate --row`
runs one, and its row file keeps its results where the study folder may not survive.

Names are `<table>/<the cells' label without the seed>`, the label as cell ids spell it
(`cells.CellSpec.label`): `sources/real_only-f0.25`, `sources/synthetic_only-n1000`,
`sources/pretrain_finetune-n1000-f0.25`, `scale/pretrain_finetune-n500-f0.1`, and in the knobs
table `knobs/pretrain_finetune-n250-all_on-f0.1` (every knob on) and
`knobs/pretrain_finetune-n250-no_lighting-f0.1`. `sources/baselines` is the sources table's
baselines: no cell, only the target (`baselines`). Rows of two tables may hold the same cells
(the scale row at the knob size and the knobs table's all-on row): each cell still runs once.

A row file, `<out>/rows/<name>.csv` (the name's slash a folder: `rows/sources/real_only-f0.25.csv`),
holds the row's lines of results.csv, in its columns, and `<name>.by_group.csv` its lines of
results_by_group.csv. The outputs step writes it once every cell of the row is finished or
failed in the study folder (`write_row_files`); `--rows-from` reads such files back
(`read_row_files`) for the cells whose folders are not there.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

from synthglass.errors import UserError
from synthglass.study.cells import CellSpec, table_cells
from synthglass.study.results_csv import write_csv, write_group_csv
from synthglass.study.rows import CellRow, add_group_scores, row_from_csv
from synthglass.study.study_config import AblationConfig

BASELINES_ROW = "sources/baselines"
ROWS_FOLDER = "rows"
"""The folder of the row files in a study folder."""


@dataclass(frozen=True)
class TableRow:
    """One row of a table of results.md: its name and its cells (one per seed; none for the
    baselines row)."""

    name: str
    table: str
    cells: tuple[CellSpec, ...]


def row_label(table: str, cell: CellSpec) -> str:
    """The cell's label without its seed (`CellSpec.label`), with `all_on` in the knobs table's
    row that switches no knob off."""
    return cell.label(seed=False, all_knobs_on="all_on" if table == "knobs" else None)


def table_rows(config: AblationConfig) -> dict[str, TableRow]:
    """Every row of the study's tables by name, in table order (sources, scale, knobs), the
    baselines row first: it needs the target alone, so that a study run row by row has them in
    its tables from its first row on."""
    rows: dict[str, TableRow] = {BASELINES_ROW: TableRow(BASELINES_ROW, "sources", ())}
    for table, cell_lists in table_cells(config).items():
        for cells in cell_lists:
            name = f"{table}/{row_label(table, cells[0])}"
            rows.setdefault(name, TableRow(name, table, tuple(cells)))
    return rows


def select_rows(rows: dict[str, TableRow], names: list[str]) -> list[TableRow]:
    """The rows named in `names` (each entry one name or a comma list); UserError naming the valid
    names for one that is not a row of this study."""
    chosen: dict[str, TableRow] = {}
    for entry in names:
        for name in filter(None, (part.strip() for part in entry.split(","))):
            if name not in rows:
                raise UserError(f"--row {name}: no such row; the rows of this study are: "
                                + ", ".join(rows))
            chosen.setdefault(name, rows[name])
    if not chosen:
        raise UserError("--row names no row; the rows of this study are: " + ", ".join(rows))
    return list(chosen.values())


def row_file(folder: Path, name: str) -> Path:
    """The row file of row `name` in a folder of row files (`<out>/rows`)."""
    return folder / f"{name}.csv"


def group_file(folder: Path, name: str) -> Path:
    """The results_by_group.csv lines of row `name` beside its row file."""
    return folder / f"{name}.by_group.csv"


def write_row_files(folder: Path, rows: dict[str, TableRow], ids: dict[CellSpec, str],
                    own: dict[str, CellRow], baselines: list[CellRow], metric_names: list[str],
                    target: str) -> list[str]:
    """The row file of every row whose cells are all finished or failed in `own` (the study
    folder's own cells, by id), and of the baselines row when `baselines` were measured. Returns
    the names written."""
    written = []
    for row in rows.values():
        lines = baselines if row.name == BASELINES_ROW else [own[ids[cell]] for cell in row.cells]
        if not lines or any(line.status not in ("finished", "failed") for line in lines):
            continue
        path = row_file(folder, row.name)
        path.parent.mkdir(parents=True, exist_ok=True)
        write_csv(path, lines, metric_names, target)
        write_group_csv(group_file(folder, row.name), lines, metric_names)
        written.append(row.name)
    return written


def _read_lines(path: Path) -> list[dict[str, str]]:
    with open(path, newline="", encoding="utf-8") as handle:
        return list(csv.DictReader(handle))


def read_row_files(folder: Path, rows: dict[str, TableRow], metric_names: list[str]) -> dict[str, CellRow]:
    """The cells of every row file in `folder` of one of `rows`, by cell id (the baselines row's
    too), with their per-test-group scores. A cell in two row files (rows of two tables share it)
    is read from the first. UserError when `folder` is not a folder."""
    if not folder.is_dir():
        raise UserError(f"--rows-from {folder}: not a folder")
    found: dict[str, CellRow] = {}
    for name in rows:
        path = row_file(folder, name)
        if not path.is_file():
            continue
        cells = {}
        for line in _read_lines(path):
            cells.setdefault(line["cell_id"], row_from_csv(line, metric_names))
        if group_file(folder, name).is_file():
            add_group_scores(cells, _read_lines(group_file(folder, name)), metric_names)
        for cell_id, cell in cells.items():
            found.setdefault(cell_id, cell)
    return found
