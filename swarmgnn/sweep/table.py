"""The sweep's results, read from the trials' run folders: each trial's record, the configurations
ranked by the metric (mean and 95% CI over seeds), the table (rich, Markdown) and the curves.

Only finished trials count in a configuration's mean: a trial stopped early (ASHA) or failed is
counted beside it.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from rich.table import Table

from swarmgnn.experiment.layout import RunLayout
from swarmgnn.experiment.metrics import last_value, read_metrics
from swarmgnn.experiment.stats import mean_ci
from swarmgnn.sweep.spec import Sweep, Trial
from swarmgnn.sweep.trial import FINISHED

FAILED, STOPPED = "failed", "stopped"


@dataclass(frozen=True)
class TrialRecord:
    """One trial as sweep.json lists it."""

    trial: Trial
    status: str  # finished, stopped (early, by the scheduler) or failed
    error: str | None
    final_metric: float  # the metric's last logged value (NaN: none)
    transitions: int  # of the last metrics row

    def to_dict(self) -> dict[str, Any]:
        t = self.trial
        return {
            "trial": t.name,
            "config_id": t.config_id,
            "varied": t.varied,
            "seed": t.seed,
            "run_dir": str(t.run_dir),
            "status": self.status,
            "error": self.error,
            "final_metric": None if math.isnan(self.final_metric) else self.final_metric,
            "transitions": self.transitions,
        }


@dataclass(frozen=True)
class ConfigRow:
    """One configuration of the ranked table."""

    config_id: str
    varied: dict[str, Any]
    stats: dict[str, float]  # mean_ci of the finished trials' final metrics
    finished: int
    stopped: int
    failed: int


def record(trial: Trial, metric: str, status: str, error: str | None) -> TrialRecord:
    """The trial's record, its final metric read from its metrics.csv."""
    metrics = RunLayout(trial.run_dir).metrics
    rows = read_metrics(trial.run_dir) if metrics.is_file() else []
    transitions = int(rows[-1]["transitions"]) if rows else 0
    return TrialRecord(trial, status, error, last_value(rows, metric), transitions)


def rank(records: list[TrialRecord], mode: str) -> list[ConfigRow]:
    """The configurations, best mean first (`mode` max or min); those with no finished trial last."""
    by_config: dict[str, list[TrialRecord]] = {}
    for rec in records:
        by_config.setdefault(rec.trial.config_id, []).append(rec)
    rows = []
    for config_id, members in by_config.items():
        done = [r.final_metric for r in members if r.status == FINISHED and not math.isnan(r.final_metric)]
        rows.append(
            ConfigRow(
                config_id,
                members[0].trial.varied,
                mean_ci(done),
                sum(r.status == FINISHED for r in members),
                sum(r.status == STOPPED for r in members),
                sum(r.status == FAILED for r in members),
            )
        )
    sign = -1.0 if mode == "max" else 1.0
    return sorted(rows, key=lambda r: (math.isnan(r.stats["mean"]), sign * r.stats["mean"] if r.stats["n"] else 0))


def table_cells(sweep: Sweep, rows: list[ConfigRow]) -> tuple[list[str], list[list[str]]]:
    """Header and cells of the ranked table."""
    metric = sweep.spec.metric
    header = [
        "rank",
        "config",
        *sweep.varied_keys,
        f"{metric} (mean ± 95% CI)",
        "seeds",
        "finished",
        "stopped",
        "failed",
    ]
    cells = []
    for i, row in enumerate(rows, 1):
        stats = row.stats
        value = f"{stats['mean']:.3f} ± {stats['ci95']:.3f}" if stats["n"] else "-"
        varied = [shown_value(row.varied[k]) for k in sweep.varied_keys]
        counts = [str(row.finished), str(row.stopped), str(row.failed)]
        cells.append([str(i), row.config_id, *varied, value, str(stats["n"]), *counts])
    return header, cells


def rich_table(sweep: Sweep, rows: list[ConfigRow]) -> Table:
    header, cells = table_cells(sweep, rows)
    table = Table(title=f"sweep {sweep.name}: {sweep.spec.metric} ({sweep.spec.mode}), last logged value")
    for column in header:
        table.add_column(column, justify="right")
    for line in cells:
        table.add_row(*line)
    return table


def markdown(sweep: Sweep, rows: list[ConfigRow], records: list[TrialRecord]) -> str:
    """sweep.md: the ranked table, then the failed trials with their errors."""
    header, cells = table_cells(sweep, rows)
    lines = [
        f"# Sweep {sweep.name}",
        "",
        f"Ranked by the last logged `{sweep.spec.metric}` ({sweep.spec.mode}), mean and 95% CI over the "
        f"finished seeds. Trials: `trials/CONFIG-seedS/` (run folders); every trial in `sweep.json`.",
        "",
        "| " + " | ".join(header) + " |",
        "|" + "---|" * len(header),
        *("| " + " | ".join(line) + " |" for line in cells),
    ]
    failed = [r for r in records if r.status == FAILED]
    if failed:
        lines += ["", "## Failed trials", ""]
        lines += [f"- `{r.trial.name}`: {r.error}" for r in failed]
    return "\n".join(lines) + "\n"


def plot_curves(sweep: Sweep, rows: list[ConfigRow], records: list[TrialRecord], path: Path) -> bool:
    """sweep.png: each configuration's metric against transitions (mean over its finished seeds,
    min-max band), in the ranked order. Returns False (writing nothing) when no trial has logged the metric."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from swarmgnn.experiment.files import write_atomic_with
    from swarmgnn.experiment.plots import curve_over_seeds

    metric = sweep.spec.metric
    figure = Figure(figsize=(8, 5))
    FigureCanvasAgg(figure)
    ax = figure.add_subplot()
    drawn = 0
    for row in rows:
        runs = [
            r.trial.run_dir
            for r in records
            if r.trial.config_id == row.config_id and r.status == FINISHED and not math.isnan(r.final_metric)
        ]
        if not runs:
            continue
        x, mean, low, high = curve_over_seeds(runs, metric)
        values = ", ".join(f"{k.rsplit('.', 1)[-1]}={shown_value(v)}" for k, v in row.varied.items())
        ax.plot(x, mean, label=f"{row.config_id} {values} ({len(runs)} seed{'s' if len(runs) > 1 else ''})")
        ax.fill_between(x, low, high, alpha=0.2)
        drawn += 1
    if not drawn:
        return False
    ax.set_xlabel("transitions (single-environment steps)")
    ax.set_ylabel(metric)
    ax.set_title(f"sweep {sweep.name}")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    figure.tight_layout()
    write_atomic_with(path, lambda f: figure.savefig(f, format="png", dpi=120))
    return True


def shown_value(value: Any) -> str:
    """A varied value as the table shows it (as YAML writes it, floats to 4 digits)."""
    if isinstance(value, float):
        return f"{value:.4g}"
    return json.dumps(value) if value is None or isinstance(value, (bool, list, dict)) else str(value)
