"""Run logs: CSV files (one row per logged step / validation), TensorBoard scalars, progress bars.

`train.csv` has a row per logged optimiser step, `val.csv` a row per validation; columns are
fixed by the first row written (later rows may leave some empty). On resume, rows after the
checkpoint's step are dropped (they belong to the part of the run that is redone), so the CSV of
a resumed run reads like the CSV of an uninterrupted one.
"""

from __future__ import annotations

import csv
import io
import math
import warnings
from pathlib import Path

from synthglass import atomic


class CsvLog:
    """Append-only CSV with a header taken from the first row."""

    def __init__(self, path: Path | str):
        self.path = Path(path)
        self.columns: list[str] | None = None
        if self.path.is_file() and self.path.stat().st_size:
            with open(self.path, newline="", encoding="utf-8") as handle:
                self.columns = next(csv.reader(handle), None)

    def write(self, row: dict) -> None:
        if self.columns is None:
            self.columns = list(row)
            with open(self.path, "w", newline="", encoding="utf-8") as handle:
                csv.writer(handle).writerow(self.columns)
        extra = [key for key in row if key not in self.columns]
        if extra:
            self._widen(extra)
        with open(self.path, "a", newline="", encoding="utf-8") as handle:
            csv.writer(handle).writerow([_cell(row.get(column)) for column in self.columns])

    def _widen(self, extra: list[str]) -> None:
        """New columns (e.g. a metric that appears later): rewrite the file with them."""
        rows = read_csv(self.path)
        self.columns = self.columns + extra
        _rewrite(self.path, self.columns, rows)

    def truncate_after(self, step: int) -> None:
        """Drop the rows whose `step` is greater than `step` (resume)."""
        if not self.path.is_file() or self.columns is None:
            return
        rows = [row for row in read_csv(self.path) if _as_int(row.get("step")) <= step]
        _rewrite(self.path, self.columns, rows)


def _rewrite(path: Path, columns: list[str], rows: list[dict]) -> None:
    buffer = io.StringIO()
    writer = csv.writer(buffer)
    writer.writerow(columns)
    for row in rows:
        writer.writerow([row.get(column, "") for column in columns])
    atomic.write_text(path, buffer.getvalue())


def _cell(value) -> str:
    if value is None:
        return ""
    if isinstance(value, float):
        return repr(value) if math.isfinite(value) else str(value)
    return str(value)


def _as_int(text) -> int:
    try:
        return int(float(text))
    except (TypeError, ValueError):
        return -1


def read_csv(path: Path | str) -> list[dict]:
    """Rows of a CSV log as dicts of strings."""
    with open(path, newline="", encoding="utf-8") as handle:
        return list(csv.DictReader(handle))


class TensorBoardLog:
    """Scalars for TensorBoard under `<run>/tensorboard/`; a warning and no-op without tensorboard."""

    def __init__(self, folder: Path | str, purge_step: int | None = None):
        self.writer = None
        try:
            from torch.utils.tensorboard import SummaryWriter
        except ImportError:
            warnings.warn("tensorboard is not installed: no TensorBoard logs (pip install tensorboard)",
                          stacklevel=2)
            return
        # purge_step drops events logged after a checkpoint when a run resumes.
        self.writer = SummaryWriter(str(folder), purge_step=purge_step)

    def scalars(self, values: dict[str, float], step: int) -> None:
        if self.writer is None:
            return
        for tag, value in values.items():
            if isinstance(value, (int, float)) and not isinstance(value, bool):
                self.writer.add_scalar(tag, float(value), step)

    def flush(self) -> None:
        if self.writer is not None:
            self.writer.flush()

    def close(self) -> None:
        if self.writer is not None:
            self.writer.close()


def progress_bar(total: int, description: str, enabled: bool):
    """A tqdm bar (or a silent stand-in) with `update(n)`, `set_postfix_str(text)`, `close()`."""
    if not enabled:
        return _NoBar()
    from tqdm import tqdm

    return tqdm(total=total, desc=description, unit="step", dynamic_ncols=True, leave=True)


class _NoBar:
    def update(self, n: int = 1) -> None:
        pass

    def set_postfix_str(self, text: str) -> None:
        pass

    def close(self) -> None:
        pass
