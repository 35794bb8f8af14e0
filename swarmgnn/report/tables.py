"""The report's tables as plain rows of text, so the HTML and Markdown templates show the same cells:
a run's evaluation (every policy, mean ± 95% CI per team size), its team-size tables, and the
comparison of several runs."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from swarmgnn.experiment import stats as seed_stats
from swarmgnn.report.collect import TRAINED, EvalResult, RunData, flat_config

SIGNIFICANT = 3  # digits shown of a mean (its CI with as many decimals)
MAX_VARIED_COLUMNS = 8  # config settings a comparison shows beside each run
_NOT_VARIED = ("name",)  # differs between runs without being a setting compared


@dataclass
class Table:
    """A table of text cells; `label_columns` columns on the left are names, the rest numbers."""

    columns: list[str]
    rows: list[list[str]]
    label_columns: int = 1
    emphasis: list[bool] = field(default_factory=list)  # rows to show in bold (the trained policy)
    group_starts: list[bool] = field(default_factory=list)  # rows that begin a group (a team size)
    caption: str = ""


def decimals(value: float) -> int:
    """Decimals that show `value` with `SIGNIFICANT` significant digits (at least 0, at most 6)."""
    if value == 0 or not math.isfinite(value):
        return SIGNIFICANT - 1
    return min(6, max(0, SIGNIFICANT - 1 - math.floor(math.log10(abs(value)))))


def number(value: float | None) -> str:
    """A number with `SIGNIFICANT` significant digits; `-` for none or NaN."""
    if value is None or math.isnan(value):
        return "-"
    return f"{value:.{decimals(value)}f}"


def ratio(value: float | None) -> str:
    """A normalized return, with three decimals as `swarmgnn eval` prints it; `-` for none or NaN."""
    return "-" if value is None or math.isnan(value) else f"{value:.3f}"


def mean_ci(stats: dict[str, float]) -> str:
    """`mean ± ci95`, both with the decimals of the larger of the two."""
    mean, ci = stats["mean"], stats["ci95"]
    if math.isnan(mean):
        return "-"
    places = decimals(max(abs(mean), abs(ci) if math.isfinite(ci) else 0.0))
    return f"{mean:.{places}f} ± {ci:.{places}f}"


def over_seeds(values: list[float], places: int = 2, each: bool = True) -> str:
    """One metric over training seeds: a single value; for two, the mean; for more, mean ± the 95%
    t-interval (on one degree of freedom it is 12.7 standard errors wide, so two seeds get none);
    with `each`, every seed's value follows in brackets. `-` for no values."""
    if not values:
        return "-"
    if len(values) == 1:
        return f"{values[0]:.{places}f}"
    stats = seed_stats.mean_ci(values)
    cell = f"{stats['mean']:.{places}f}"
    if len(values) > 2:
        cell += f" ± {stats['ci95']:.{places}f}"
    if each:
        cell += " (" + ", ".join(f"{v:.{places}f}" for v in values) + ")"
    return cell


def eval_table(result: EvalResult) -> Table:
    """Every policy at every team size: team return, normalized return, the task's metrics."""
    metrics = result.metric_names()
    columns = ["robots", "policy", "team return", "normalized", *[m.removeprefix("metric/") for m in metrics]]
    rows, emphasis, group_starts = [], [], []
    for size, per_policy in result.sizes.items():
        for index, (policy, stats) in enumerate(per_policy.items()):
            cells = [size, policy, mean_ci(stats["team_return"]), ratio(stats.get("normalized_return"))]
            cells += [mean_ci(stats[m]) if m in stats else "-" for m in metrics]
            rows.append(cells)
            emphasis.append(policy == TRAINED)
            group_starts.append(index == 0 and bool(rows[:-1]))
    return Table(columns, rows, label_columns=2, emphasis=emphasis, group_starts=group_starts)


def size_tables(result: EvalResult) -> list[Table]:
    """Where the eval has several team sizes: team return per policy and team size, and the
    normalized return (idle = 0, the task's normalizing expert = 1) where the eval has it; none for one size."""
    if len(result.sizes) < 2:
        return []
    sizes = list(result.sizes)
    policies = result.policies()
    returns = Table(["policy", *[f"N = {n}" for n in sizes]], [], emphasis=[p == TRAINED for p in policies])
    normalized = Table(list(returns.columns), [], emphasis=list(returns.emphasis))
    for policy in policies:
        stats = [result.sizes[n].get(policy) for n in sizes]
        returns.rows.append([policy, *[mean_ci(s["team_return"]) if s else "-" for s in stats]])
        normalized.rows.append([policy, *[ratio(s.get("normalized_return")) if s else "-" for s in stats]])
    returns.caption = "team return by team size (mean ± 95% CI)"
    normalized.caption = f"normalized return by team size (idle = 0, {result.reference} = 1)"
    has_normalized = any(cell != "-" for row in normalized.rows for cell in row[1:])
    return [returns, normalized] if has_normalized else [returns]


def varied_settings(runs: list[RunData]) -> list[str]:
    """The config settings (dotted keys) whose values differ between the runs, at most `MAX_VARIED_COLUMNS`."""
    flats = [flat_config(run.config) for run in runs]
    keys = sorted({key for flat in flats for key in flat})
    varied = [k for k in keys if k not in _NOT_VARIED and len({flat.get(k, "-") for flat in flats}) > 1]
    return varied[:MAX_VARIED_COLUMNS]


def comparison_table(runs: list[RunData]) -> Table:
    """One row per run: its task, model and learner, the settings that differ between the runs, the
    final metrics of training and the trained policy's eval return at its own team size."""
    varied = varied_settings(runs)
    columns = ["run", "task", "model", "learner", *varied, "transitions", "final return"]
    columns += ["best validation", "eval return", "normalized", "eval file"]
    rows = []
    for run in runs:
        flat = flat_config(run.config)
        cells = [run.label, run.config["task"]["name"], run.config["model"]["name"], run.config["learner"]["name"]]
        cells += [flat.get(key, "-") for key in varied]
        transitions = run.final("transitions")
        cells += [f"{transitions:,.0f}" if not math.isnan(transitions) else "-", number(run.final("episode_return"))]
        cells.append(number(run.best("validation_return")) if "validation_return" in run.columns else "-")
        cells += _headline_cells(run)
        rows.append(cells)
    table = Table(columns, rows, label_columns=4 + len(varied))
    table.caption = (
        "final return: the last training episodes' mean; best validation: the best greedy validation return; "
        "eval return: the trained policy at the run's own team size N, mean ± 95% CI (RUN/eval/FILE)"
    )
    return table


def _headline_cells(run: RunData) -> list[str]:
    found = run.headline_eval()
    if found is None:
        return ["-", "-", "no eval (swarmgnn eval RUN)"]
    result, size = found
    stats: dict[str, Any] = result.sizes[size][TRAINED]
    return [mean_ci(stats["team_return"]), ratio(stats.get("normalized_return")), f"{result.name} (N = {size})"]
