"""One trial's run folder: what state it is in, and training the trial into it.

The run folder is the truth about a trial: `train_summary.json` (with the transitions the trial
asks for) means finished, `checkpoints/last.pt` means it can resume through swarmgnn's own resume
(`swarmgnn train --resume`), and anything else is a new run. The folder must hold a run of the
trial's own config (its total transitions may grow) and nothing swarmgnn does not write.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

from swarmgnn.core.errors import ConfigError, SwarmgnnError
from swarmgnn.experiment.config import ExperimentConfig
from swarmgnn.experiment.layout import RunLayout
from swarmgnn.experiment.train import check_resume, load_run_config, replace_run, train

FINISHED, RESUMABLE, NEW = "finished", "resumable", "new"


def trial_state(config: ExperimentConfig, run_dir: Path, field: str) -> str:
    """`finished`, `resumable` or `new`; a folder holding foreign files or a run of another config is
    one `ConfigError` naming `field` (the trial)."""
    layout = RunLayout(run_dir)
    if run_dir.exists() and not run_dir.is_dir():
        raise ConfigError(field, f"{str(run_dir)!r} is a file; allowed: a run folder")
    foreign = layout.foreign_entries()
    if foreign:
        shown = ", ".join(p.name for p in foreign[:3])
        raise ConfigError(
            field, f"{str(run_dir)!r} holds files swarmgnn did not write ({shown}); allowed: a run folder"
        )
    if not layout.last_checkpoint.is_file():
        return NEW
    old = load_run_config(run_dir)
    if _without_total(old.to_dict()) != _without_total(config.to_dict()):
        raise ConfigError(
            field,
            f"{str(run_dir)!r} holds a run of another config (the sweep file changed?); "
            "allowed: the config it was trained with, or another --out",
        )
    if layout.train_summary.is_file():
        summary = json.loads(layout.train_summary.read_text())
        if int(summary.get("transitions", 0)) >= config.train.total_transitions:
            return FINISHED
    return RESUMABLE


def run_trial(config: ExperimentConfig, run_dir: Path, metric: str, on_row: Callable[[dict[str, float]], None]) -> str:
    """Train the trial into `run_dir` (resuming it, or skipping it when it is finished, as its
    folder says at this moment); `on_row` gets every metrics row. Returns the state it started from."""
    state = trial_state(config, run_dir, "trial")
    if state == FINISHED:
        return state
    if state == NEW:  # what a run killed before its first checkpoint left
        replace_run(run_dir, RunLayout(run_dir).entries())
    else:
        check_resume(run_dir, config)

    def checked_row(row: dict[str, float]) -> None:
        if metric not in row:
            allowed = ", ".join(k for k in row if k not in ("transitions", "wall_time", "env_steps_per_s"))
            raise ConfigError("metric", f"this trial's metrics.csv has no column {metric!r}; allowed: {allowed}")
        on_row(row)

    train(config, run_dir, resume=state == RESUMABLE, show_progress=False, on_row=checked_row)
    return state


def one_line(err: BaseException) -> str:
    """An error as one line: swarmgnn's own as they print (`KEY: what is allowed`), others with their type."""
    if isinstance(err, SwarmgnnError):
        return str(err)
    text = str(err).strip().splitlines()
    return f"{type(err).__name__}: {text[0]}" if text else type(err).__name__


def _without_total(config: dict) -> dict:
    return {**config, "train": {k: v for k, v in config["train"].items() if k != "total_transitions"}}
