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
from swarmgnn.sweep.evaluation import eval_value, read_eval
from swarmgnn.sweep.spec import Sweep, Trial
from swarmgnn.sweep.trial import FINISHED

FAILED, STOPPED = "failed", "stopped"


@dataclass(frozen=True)
class TrialRecord:
    """One trial as sweep.json lists it."""

    trial: Trial
    status: str  # finished, stopped (early, by the scheduler) or failed
    error: str | None
    final_metric: float  # the metric's last logged value, or its evaluated value (NaN: none)
    transitions: int  # of the last metrics row
    evaluation: dict[str, dict[str, float]] | None = None  # team size -> policy -> normalized return

    def to_dict(self) -> dict[str, Any]:
        return {
            **self.trial.to_dict(),
            "status": self.status,
            "error": self.error,
            "final_metric": None if math.isnan(self.final_metric) else self.final_metric,
            "transitions": self.transitions,
            "eval_normalized_return": self.evaluation,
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


def record(trial: Trial, metric: str, status: str, error: str | None, by_eval: bool = False) -> TrialRecord:
    """The trial's record: its final metric read from its metrics.csv, or with `by_eval` from its
    evaluation file (at its own team size), and the normalized returns it was evaluated with."""
    metrics = RunLayout(trial.run_dir).metrics
    rows = read_metrics(trial.run_dir) if metrics.is_file() else []
    transitions = int(rows[-1]["transitions"]) if rows else 0
    results = read_eval(trial.run_dir) if status == FINISHED else None
    evaluation = None
    if results is not None:
        evaluation = {
            n: {policy: stats.get("normalized_return") for policy, stats in per_policy.items()}
            for n, per_policy in results["sizes"].items()
        }
    final = eval_value(results, metric, trial.config.task.n_agents) if by_eval else last_value(rows, metric)
    return TrialRecord(trial, status, error, final, transitions, evaluation)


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
    table = Table(title=f"sweep {sweep.name}: {sweep.spec.metric} ({sweep.spec.mode}), {_metric_source(sweep)}")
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
        f"Ranked by `{sweep.spec.metric}` ({sweep.spec.mode}; {_metric_source(sweep)}), mean and 95% CI over "
        f"the finished seeds. Trials: `trials/CONFIG-seedS/` (run folders); every trial in `sweep.json`.",
        "",
        "| " + " | ".join(header) + " |",
        "|" + "---|" * len(header),
        *("| " + " | ".join(line) + " |" for line in cells),
    ]
    if sweep.spec.eval is not None:
        lines += ["", *team_size_table(sweep, rows, records)]
    failed = [r for r in records if r.status == FAILED]
    if failed:
        lines += ["", "## Failed trials", ""]
        lines += [f"- `{r.trial.name}`: {r.error}" for r in failed]
    return "\n".join(lines) + "\n"


def _metric_source(sweep: Sweep) -> str:
    if sweep.spec.ranks_by_eval:
        return "the trained policy's evaluated value at its own team size"
    return "its last logged value"


def team_size_table(sweep: Sweep, rows: list[ConfigRow], records: list[TrialRecord]) -> list[str]:
    """Markdown lines: each configuration's normalized return (idle 0, goal-seeking 1) at every
    evaluated team size, mean ± 95% CI and the lowest over its evaluated seeds, then the baselines."""
    sizes: dict[str, None] = {}
    for rec in records:
        for n in rec.evaluation or {}:
            sizes[n] = None
    ordered = sorted(sizes, key=int)
    if not ordered:
        return ["## Evaluation", "", "No trial has been evaluated yet."]
    spec = sweep.spec.eval
    assert spec is not None
    lines = [
        "## Evaluation: normalized return by team size",
        "",
        f"Each finished trial's `{spec.checkpoint}` checkpoint, greedy, {spec.episodes} episodes per team size "
        f"(evaluation seed {spec.seed}; RUN/eval/sweep.json). Cells: mean ± 95% CI over the seeds "
        "(min over seeds); the trained team size is marked *.",
        "",
        "| config | " + " | ".join(sweep.varied_keys) + " | " + " | ".join(f"{n} robots" for n in ordered) + " |",
        "|" + "---|" * (1 + len(sweep.varied_keys) + len(ordered)),
    ]
    members = _evaluated_by_config(records)
    for row in rows:
        evaluated = members.get(row.config_id, [])
        own = evaluated[0].trial.config.task.n_agents if evaluated else None
        cells = []
        for n in ordered:
            values = [r.evaluation[n]["trained"] for r in evaluated if n in r.evaluation]
            values = [v for v in values if v is not None]
            mark = "*" if own is not None and str(own) == n else ""
            cells.append(f"{_stat(values)}{mark}")
        varied = [shown_value(row.varied[k]) for k in sweep.varied_keys]
        lines.append("| " + " | ".join([row.config_id, *varied, *cells]) + " |")
    baselines = sorted({p for r in records for per in (r.evaluation or {}).values() for p in per} - {"trained"})
    # A baseline's value depends on the task: with several tasks in the sweep, one row per task.
    tasks = sorted({r.trial.config.task.name for r in records if r.evaluation})
    for policy in baselines:
        for task in tasks:
            group = [r for r in records if r.evaluation and r.trial.config.task.name == task]
            cells = []
            for n in ordered:
                values = [r.evaluation[n].get(policy) for r in group if n in r.evaluation]  # type: ignore[index]
                values = [v for v in values if v is not None]
                cells.append(f"{sum(values) / len(values):.3f}" if values else "-")
            label = policy if len(tasks) == 1 else f"{policy} ({task})"
            lines.append("| " + " | ".join([label, *([""] * len(sweep.varied_keys)), *cells]) + " |")
    return lines


def _evaluated_by_config(records: list[TrialRecord]) -> dict[str, list[TrialRecord]]:
    members: dict[str, list[TrialRecord]] = {}
    for rec in records:
        if rec.evaluation is not None:
            members.setdefault(rec.trial.config_id, []).append(rec)
    return members


def _stat(values: list[float]) -> str:
    if not values:
        return "-"
    stats = mean_ci(values)
    return f"{stats['mean']:.3f} ± {stats['ci95']:.3f} ({min(values):.3f})"


def plot_curves(sweep: Sweep, rows: list[ConfigRow], records: list[TrialRecord], path: Path) -> bool:
    """sweep.png: each configuration's curve metric (the ranking metric, or the validation return
    when ranking by an evaluation) against transitions (mean over its finished seeds,
    min-max band), in the ranked order. Returns False (writing nothing) when no trial has logged the metric."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from swarmgnn.experiment.files import write_atomic_with
    from swarmgnn.experiment.plots import curve_over_seeds

    metric = sweep.curve_metric
    figure = Figure(figsize=(8, 5))
    FigureCanvasAgg(figure)
    ax = figure.add_subplot()
    drawn = 0
    for row in rows:
        runs = [
            r.trial.run_dir
            for r in records
            if r.trial.config_id == row.config_id and r.status == FINISHED and _logged(r.trial.run_dir, metric)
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


def _logged(run_dir: Path, metric: str) -> bool:
    metrics = RunLayout(run_dir).metrics
    return metrics.is_file() and not math.isnan(last_value(read_metrics(run_dir), metric))


def shown_value(value: Any) -> str:
    """A varied value as the table shows it (as YAML writes it, floats to 4 digits)."""
    if isinstance(value, float):
        return f"{value:.4g}"
    return json.dumps(value) if value is None or isinstance(value, (bool, list, dict)) else str(value)
