"""The layout of a run folder: where training, evaluation and rendering read and write its files.

RUN/config.yaml            the resolved config the run was trained with
RUN/metrics.csv            one row per `train.log_every` transitions (TensorBoard's copy in RUN/tb/)
RUN/checkpoints/last.pt    the latest checkpoint (a resumed run continues from it)
RUN/checkpoints/best.pt    the checkpoint of the best validation return so far
RUN/eval/                  evaluation summaries (JSON)
RUN/train_summary.json     transitions, episodes and wall time of the finished training
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

CONFIG = Path("config.yaml")
METRICS = Path("metrics.csv")
TENSORBOARD = Path("tb")
CHECKPOINT = Path("checkpoints") / "last.pt"
BEST_CHECKPOINT = Path("checkpoints") / "best.pt"
EVAL = Path("eval")
TRAIN_SUMMARY = Path("train_summary.json")


@dataclass(frozen=True)
class RunLayout:
    """The paths of one run folder `root` (nothing is created or checked)."""

    root: Path

    @property
    def config(self) -> Path:
        return self.root / CONFIG

    @property
    def metrics(self) -> Path:
        return self.root / METRICS

    @property
    def tensorboard(self) -> Path:
        return self.root / TENSORBOARD

    @property
    def last_checkpoint(self) -> Path:
        return self.root / CHECKPOINT

    @property
    def best_checkpoint(self) -> Path:
        return self.root / BEST_CHECKPOINT

    @property
    def eval_dir(self) -> Path:
        return self.root / EVAL

    @property
    def train_summary(self) -> Path:
        return self.root / TRAIN_SUMMARY
