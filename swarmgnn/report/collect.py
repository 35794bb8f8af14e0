"""Gather what a report shows of a run folder into plain data: its config, metrics rows, eval
summaries and an episode GIF already in its plots. Reads through `experiment/layout.py`; writes nothing."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from swarmgnn.core.errors import RunError
from swarmgnn.experiment.layout import RunLayout
from swarmgnn.experiment.metrics import last_value, logged_values, read_metrics
from swarmgnn.experiment.train import load_run_config

TRAINED = "trained"
# The subfolder of a sweep folder that holds its trials; a folder whose own subfolders are runs works too.
SWEEP_TRIALS = "trials"


@dataclass
class EvalResult:
    """One eval JSON of a run (`RUN/eval/NAME.json`, as `swarmgnn eval` writes it)."""

    name: str  # the file's stem
    task: str
    episodes: int
    seed: int
    sizes: dict[str, dict[str, dict[str, Any]]]  # team size -> policy -> {"team_return": {mean, ci95}, ...}
    task_changes: dict[str, Any]  # task settings evaluated with other values than the run trained with
    reference: str = "goal_seeking"  # the expert whose return the normalized return maps to 1

    def metric_names(self) -> list[str]:
        """The task metrics (`metric/NAME` keys) of the first policy at the first team size."""
        first = next(iter(next(iter(self.sizes.values())).values()))
        return [key for key in first if key.startswith("metric/")]

    def policies(self) -> list[str]:
        """Every policy at any team size, in the order they first appear."""
        names: dict[str, None] = {}
        for per_policy in self.sizes.values():
            names.update(dict.fromkeys(per_policy))
        return list(names)


@dataclass
class RunData:
    """What a report shows of one run folder."""

    path: Path
    label: str  # how tables and legends name the run
    config: dict[str, Any]  # the resolved config (config.yaml, parsed and checked)
    config_text: str  # config.yaml as written
    columns: list[str]  # metrics.csv's header
    rows: list[dict[str, float]]  # metrics.csv, NaN where a row has no value
    evals: list[EvalResult]
    summary: dict[str, Any] = field(default_factory=dict)  # train_summary.json, empty for an unfinished run
    gif_path: Path | None = None  # an episode GIF in RUN/plots/, if there is one

    def final(self, column: str) -> float:
        """The last value of a metrics column that is a number (NaN where there is none)."""
        return last_value(self.rows, column)

    def best(self, column: str) -> float:
        """The largest value of a metrics column (NaN where there is none)."""
        values = logged_values(self.rows, column)
        return max(values) if values else math.nan

    def headline_eval(self) -> tuple[EvalResult, str] | None:
        """The eval of the trained policy at the run's own team size (`trained.json` first, then the
        other files by name), with that team size; None when no eval has one."""
        own = str(self.config["task"]["n_agents"])
        ordered = sorted(self.evals, key=lambda e: (e.name != TRAINED, e.name))
        for result in ordered:
            if not result.task_changes and TRAINED in result.sizes.get(own, {}):
                return result, own
        return None


def is_run_folder(path: Path) -> bool:
    """Whether `path` is a folder holding a swarmgnn run (its config.yaml and metrics.csv)."""
    layout = RunLayout(path)
    return path.is_dir() and layout.config.is_file() and layout.metrics.is_file()


def find_runs(paths: list[Path]) -> list[Path]:
    """The run folders `paths` name: each a run folder, or a sweep folder whose `trials/` subfolders
    (or its own subfolders) are runs. Anything else is a one-line `RunError`."""
    runs: list[Path] = []
    for path in paths:
        if not path.is_dir():
            raise RunError(f"run: no such folder {str(path)!r}")
        if RunLayout(path).config.is_file():
            runs.append(path)
            continue
        inside = path / SWEEP_TRIALS if (path / SWEEP_TRIALS).is_dir() else path
        trials = [p for p in sorted(inside.iterdir()) if is_run_folder(p)]
        if not trials:
            raise RunError(
                f"run: {str(path)!r} is not a run folder (no config.yaml) "
                "nor a sweep folder (no subfolders holding runs)"
            )
        runs += trials
    duplicates = {p.resolve() for p in runs if sum(q.resolve() == p.resolve() for q in runs) > 1}
    if duplicates:
        raise RunError(f"run: {str(sorted(duplicates)[0])!r} is named more than once")
    return runs


def run_labels(runs: list[Path]) -> list[str]:
    """Short distinct names: each run's path below the folder all of them share (its name for one run)."""
    if len(runs) == 1:
        return [runs[0].absolute().name]
    resolved = [p.absolute() for p in runs]
    common = Path(*_common_parts(resolved))
    return [str(p.relative_to(common)) for p in resolved]


def _common_parts(paths: list[Path]) -> tuple[str, ...]:
    parts = paths[0].parts
    for path in paths[1:]:
        n = 0
        while n < min(len(parts), len(path.parts)) and parts[n] == path.parts[n]:
            n += 1
        parts = parts[:n]
    return parts


def collect_run(path: Path, label: str) -> RunData:
    """Read one run folder; a missing or broken file is a one-line `RunError` naming it."""
    layout = RunLayout(path)
    config = load_run_config(path).to_dict()
    if not layout.metrics.is_file():
        raise RunError(f"run: {str(path)!r} has no metrics.csv (not a trained swarmgnn run folder)")
    try:
        rows = read_metrics(path)
        with layout.metrics.open(newline="") as f:
            columns = f.readline().strip().split(",")
    except (ValueError, UnicodeDecodeError, OSError) as err:
        raise RunError(f"run: {str(layout.metrics)!r} is not a readable metrics file ({err})") from None
    if "transitions" not in columns:
        raise RunError(f"run: {str(layout.metrics)!r} is not a swarmgnn metrics file (no transitions column)")
    evals = [_read_eval(p, config["task"]) for p in sorted(layout.eval_dir.glob("*.json"))]
    summary = _read_json(layout.train_summary) if layout.train_summary.is_file() else {}
    gifs = sorted(layout.plots.glob("*.gif")) if layout.plots.is_dir() else []
    return RunData(
        path=path,
        label=label,
        config=config,
        config_text=layout.config.read_text(),
        columns=columns,
        rows=rows,
        evals=evals,
        summary=summary if isinstance(summary, dict) else {},
        gif_path=gifs[0] if gifs else None,
    )


def _read_json(path: Path) -> Any:
    try:
        return json.loads(path.read_text())
    except (ValueError, UnicodeDecodeError, OSError) as err:
        raise RunError(f"run: {str(path)!r} is not readable JSON ({str(err).splitlines()[0]})") from None


def _read_eval(path: Path, task: dict[str, Any]) -> EvalResult:
    data = _read_json(path)
    sizes = data.get("sizes") if isinstance(data, dict) else None
    if not _has_team_returns(sizes):
        raise RunError(f"run: {str(path)!r} is not a swarmgnn eval summary (no team returns per team size)")
    spec = data.get("task_spec", {})
    changes = {key: value for key, value in _flat(spec).items() if _flat(task).get(key, value) != value}
    return EvalResult(
        name=path.stem,
        task=str(data.get("task", task["name"])),
        episodes=int(data.get("episodes", 0)),
        seed=int(data.get("seed", 0)),
        sizes=sizes,
        task_changes={k: v for k, v in changes.items() if k not in ("n_agents", "num_envs")},
        reference=_normalizing_expert(str(data.get("task", task["name"]))),
    )


def _normalizing_expert(task: str) -> str:
    """The task's `normalizing_expert` (normalized return 1), goal_seeking for a task not registered."""
    from swarmgnn.envs.registry import TASKS

    return TASKS.get(task).normalizing_expert if task in TASKS.names() else "goal_seeking"


def _has_team_returns(sizes: Any) -> bool:
    """Whether an eval's `sizes` maps each team size to policies, each with a team return's mean and CI."""
    if not isinstance(sizes, dict) or not sizes:
        return False
    for per_policy in sizes.values():
        if not isinstance(per_policy, dict) or not per_policy:
            return False
        for stats in per_policy.values():
            team_return = stats.get("team_return") if isinstance(stats, dict) else None
            if not isinstance(team_return, dict) or not {"mean", "ci95"} <= set(team_return):
                return False
    return True


def _flat(tree: Any, prefix: str = "") -> dict[str, Any]:
    """A nested mapping as `{"a.b.c": leaf}`."""
    if not isinstance(tree, dict):
        return {prefix: tree} if prefix else {}
    flat: dict[str, Any] = {}
    for key, value in tree.items():
        flat.update(_flat(value, f"{prefix}.{key}" if prefix else str(key)))
    return flat


def flat_config(config: dict[str, Any]) -> dict[str, str]:
    """The config as `{"learner.options.lr": "0.0003", ...}`: strings as they are, other leaves as JSON."""
    return {key: value if isinstance(value, str) else json.dumps(value) for key, value in _flat(config).items()}
