"""Training a run: the entry point the `swarmgnn train` command calls, and the checks of the run
folder it writes into. The run's steps (build, resume, iterate, validate, log, checkpoint) are
`swarmgnn.experiment.run.Run`.

A run folder is written only by swarmgnn: a new run goes into a new or empty folder; an existing
run is continued (`resume`) or, when asked (`--force`), replaced; a folder holding anything
else is refused. Every check comes before anything is written.
"""

from __future__ import annotations

import shutil
from collections.abc import Callable
from pathlib import Path
from typing import Any

from swarmgnn.core.errors import ConfigError, RunError
from swarmgnn.experiment.checkpoint import load_checkpoint
from swarmgnn.experiment.config import ExperimentConfig
from swarmgnn.experiment.layout import BEST_CHECKPOINT, CHECKPOINT, RunLayout
from swarmgnn.experiment.run import VALIDATION_SEED_OFFSET, Run, init_policy_from, load_run_config


def check_new_run_folder(run_dir: Path, force: bool = False) -> list[Path]:
    """Refuse to train a new run into `run_dir` unless it is new, empty, or (with `force`) a run
    folder; returns the old run's entries that training will replace (empty without `force`).

    `run_dir` must not be a file or lie inside one, and must hold nothing swarmgnn does not write.
    """
    if run_dir.exists() and not run_dir.is_dir():
        raise ConfigError("--out", f"{str(run_dir)!r} is a file; allowed: a new or empty folder, or a run folder")
    above = run_dir.absolute().parent
    while not above.exists():
        above = above.parent
    if not above.is_dir():
        raise ConfigError("--out", f"cannot make {str(run_dir)!r}: {str(above)!r} is a file, not a folder")
    layout = RunLayout(run_dir)
    foreign = layout.foreign_entries()
    if foreign:
        shown = ", ".join(_shown(run_dir, p) for p in foreign[:5]) + (", ..." if len(foreign) > 5 else "")
        raise ConfigError(
            "--out",
            f"{str(run_dir)!r} holds files swarmgnn did not write ({shown}); allowed: a new or empty folder, "
            "or a run folder",
        )
    entries = layout.entries()
    if entries and not force:
        shown = ", ".join(_shown(run_dir, p) for p in entries)
        raise ConfigError(
            "--out",
            f"{str(run_dir)!r} already holds a run ({shown}); allowed: --resume {run_dir} to continue it, "
            "--force to replace it, or another --out",
        )
    return entries


def replace_run(run_dir: Path, entries: list[Path]) -> None:
    """Remove an old run's entries (from `check_new_run_folder`) and the temporaries of its atomic writes."""
    for path in entries:
        if path.is_dir():
            shutil.rmtree(path)
        else:
            path.unlink(missing_ok=True)
    for path in run_dir.glob(".*.tmp"):
        path.unlink(missing_ok=True)


def describe_entries(run_dir: Path, entries: list[Path]) -> str:
    """`config.yaml, metrics.csv, checkpoints/ (last.pt, best.pt), ...`: what a run folder's entries hold."""
    parts = []
    for path in entries:
        if path.is_dir():
            inside = sorted(p.name for p in path.iterdir())
            listed = ", ".join(inside[:4]) + (", ..." if len(inside) > 4 else "")
            parts.append(f"{path.name}/ ({listed})" if inside else f"{path.name}/")
        else:
            parts.append(_shown(run_dir, path))
    return ", ".join(parts)


def check_resume(run_dir: Path, config: ExperimentConfig) -> None:
    """Refuse to resume a folder without a last checkpoint, or to train it to fewer transitions than it has.

    The checkpoint's fit to the run (task, team size, model, learner, sizes) is checked by
    `Run.resume` once the network is built, before anything is written.
    """
    path = RunLayout(run_dir).last_checkpoint
    if not path.is_file():
        raise RunError(f"--resume: {str(run_dir)!r} has no {CHECKPOINT} (nothing to continue)")
    progress = load_checkpoint(path, mmap=True)["meta"].get("progress", {})
    done = int(progress.get("transitions", 0))
    total = config.train.total_transitions
    if done > total:
        raise ConfigError(
            "train.total_transitions",
            f"the run has trained {done:,} transitions already; allowed: >= {done:,} to continue it",
        )


def train(
    config: ExperimentConfig,
    run_dir: Path,
    resume: bool = False,
    show_progress: bool = True,
    on_row: Callable[[dict[str, float]], None] | None = None,
) -> dict[str, Any]:
    """Train `config` into `run_dir`; with `resume`, continue from its last checkpoint. Returns the
    train summary (transitions, episodes, wall time). `on_row` is called with each metrics row as it
    is written.

    A new run that fails before its first checkpoint leaves no trace: what it wrote is removed
    (the folder too, where it made it). A resumed run's folder is never cleaned up.
    """
    made = [p for p in (run_dir, *run_dir.parents) if not p.exists()]  # the folders training will make
    was_empty = bool(made) or not any(run_dir.iterdir())
    try:
        return Run(config, run_dir, show_progress=show_progress, on_row=on_row).train(resume=resume)
    except BaseException:
        if not resume and was_empty and not RunLayout(run_dir).last_checkpoint.exists():
            replace_run(run_dir, RunLayout(run_dir).entries())
            for folder in made:
                if folder.is_dir() and not any(folder.iterdir()):
                    folder.rmdir()
        raise


def _shown(run_dir: Path, path: Path) -> str:
    name = str(path.relative_to(run_dir))
    return f"{name}/" if path.is_dir() else name


__all__ = [
    "BEST_CHECKPOINT",
    "CHECKPOINT",
    "VALIDATION_SEED_OFFSET",
    "Run",
    "check_new_run_folder",
    "check_resume",
    "describe_entries",
    "init_policy_from",
    "load_run_config",
    "replace_run",
    "train",
]
