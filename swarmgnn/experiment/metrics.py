"""Training metrics: a CSV file and TensorBoard event files, written side by side."""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path

from torch.utils.tensorboard import SummaryWriter

from swarmgnn.experiment.files import write_atomic
from swarmgnn.experiment.layout import RunLayout


class MetricsLogger:
    """Appends rows `{name: number}` to `metrics.csv` and to TensorBoard under `tb/`.

    On resume (`keep_until`: the checkpoint's transitions), rows logged after the checkpoint are
    dropped, so the curve has no duplicated stretch: the rows kept are written to a temporary
    file and renamed over metrics.csv (a kill leaves the old file or the new one). A row cut
    short by a kill while it was appended is dropped too.
    """

    def __init__(self, run_dir: Path, columns: list[str], keep_until: int | None = None) -> None:
        self.path = RunLayout(run_dir).metrics
        self.columns = columns
        if keep_until is not None and self.path.is_file():
            with self.path.open(newline="") as f:
                rows = [r for r in csv.DictReader(f) if _complete(r) and float(r["transitions"]) <= keep_until]
            self._rewrite(rows)
        else:
            self._rewrite([])
        self.tb = SummaryWriter(log_dir=str(RunLayout(run_dir).tensorboard), purge_step=keep_until)

    def _rewrite(self, rows: list[dict[str, str]]) -> None:
        """metrics.csv becomes the header and `rows` (atomically)."""
        text = io.StringIO()
        writer = csv.DictWriter(text, fieldnames=self.columns, extrasaction="ignore")
        writer.writeheader()
        writer.writerows(rows)
        write_atomic(self.path, text.getvalue())

    def log(self, row: dict[str, float]) -> None:
        with self.path.open("a", newline="") as f:
            csv.DictWriter(f, fieldnames=self.columns, extrasaction="ignore").writerow(row)
        step = int(row["transitions"])
        for key, value in row.items():
            if key != "transitions" and value == value:  # skip NaN
                self.tb.add_scalar(key, value, step)
        self.tb.flush()

    def close(self) -> None:
        self.tb.close()


def _complete(row: dict[str, str | None]) -> bool:
    """A row with every column (one cut short by a kill lacks the last ones) and a number of transitions."""
    if None in row.values() or None in row:
        return False
    try:
        float(row["transitions"] or "nan")
    except ValueError:
        return False
    return True


def read_metrics(run_dir: Path) -> list[dict[str, float]]:
    path = RunLayout(run_dir).metrics
    with path.open() as f:
        return [{k: float(v) if v not in ("", None) else float("nan") for k, v in r.items()} for r in csv.DictReader(f)]


def logged_values(rows: list[dict[str, float]], column: str) -> list[float]:
    """The values of `column` in metrics rows (`read_metrics`) that are numbers, in row order."""
    return [row[column] for row in rows if column in row and not math.isnan(row[column])]


def last_value(rows: list[dict[str, float]], column: str) -> float:
    """The last logged (non-NaN) value of `column` in metrics rows; NaN when it has none."""
    values = logged_values(rows, column)
    return values[-1] if values else math.nan
