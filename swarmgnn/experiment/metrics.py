"""Training metrics: a CSV file and TensorBoard event files, written side by side."""

from __future__ import annotations

import csv
from pathlib import Path

from torch.utils.tensorboard import SummaryWriter

from swarmgnn.experiment.layout import RunLayout


class MetricsLogger:
    """Appends rows `{name: number}` to `metrics.csv` and to TensorBoard under `tb/`.

    On resume, rows logged after the checkpoint (`keep_until` transitions) are dropped so
    the curve has no duplicated stretch.
    """

    def __init__(self, run_dir: Path, columns: list[str], keep_until: int | None = None) -> None:
        self.path = RunLayout(run_dir).metrics
        self.columns = columns
        if keep_until is not None and self.path.is_file():
            with self.path.open() as f:
                rows = [r for r in csv.DictReader(f) if float(r["transitions"]) <= keep_until]
            self._write_header()
            with self.path.open("a", newline="") as f:
                writer = csv.DictWriter(f, fieldnames=self.columns, extrasaction="ignore")
                writer.writerows(rows)
        elif not self.path.is_file() or keep_until is None:
            self._write_header()
        self.tb = SummaryWriter(log_dir=str(RunLayout(run_dir).tensorboard), purge_step=keep_until)

    def _write_header(self) -> None:
        with self.path.open("w", newline="") as f:
            csv.DictWriter(f, fieldnames=self.columns).writeheader()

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


def read_metrics(run_dir: Path) -> list[dict[str, float]]:
    path = RunLayout(run_dir).metrics
    with path.open() as f:
        return [{k: float(v) if v not in ("", None) else float("nan") for k, v in r.items()} for r in csv.DictReader(f)]
