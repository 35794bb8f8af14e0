"""Training a run: the entry point the `swarmgnn train` command calls. The run's steps (build,
resume, iterate, validate, log, checkpoint) are `swarmgnn.experiment.run.Run`."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from swarmgnn.experiment.config import ExperimentConfig
from swarmgnn.experiment.layout import BEST_CHECKPOINT, CHECKPOINT
from swarmgnn.experiment.run import VALIDATION_SEED_OFFSET, Run, init_policy_from, load_run_config


def train(
    config: ExperimentConfig,
    run_dir: Path,
    resume: bool = False,
    show_progress: bool = True,
) -> dict[str, Any]:
    """Train `config` into `run_dir`; with `resume`, continue from its last checkpoint. Returns the
    train summary (transitions, episodes, wall time)."""
    return Run(config, run_dir, show_progress=show_progress).train(resume=resume)


__all__ = [
    "BEST_CHECKPOINT",
    "CHECKPOINT",
    "VALIDATION_SEED_OFFSET",
    "Run",
    "init_policy_from",
    "load_run_config",
    "train",
]
