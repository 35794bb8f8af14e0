"""The layout of a run folder: where training, evaluation and rendering read and write its files.

RUN/config.yaml            the resolved config the run was trained with
RUN/metrics.csv            one row per `train.log_every` transitions (TensorBoard's copy in RUN/tb/)
RUN/checkpoints/last.pt    the latest checkpoint (a resumed run continues from it)
RUN/checkpoints/best.pt    the checkpoint of the best validation return so far
RUN/eval/                  evaluation summaries (JSON)
RUN/train_summary.json     transitions, episodes and wall time of the finished training
RUN/plots/                 training curves (`swarmgnn plot` without --out), and videos put there
RUN/report.html            `swarmgnn report RUN`: one self-contained page (images embedded)
RUN/report.md              the same report in Markdown
RUN/report_files/          the images report.md shows (training curves PNG, the episode GIF)

Nothing else belongs in a run folder: `train` writes only into a new or empty folder or one
that holds nothing but these (`foreign_entries`), and replaces an existing run only when asked.
This module also checks and writes the output files the commands are given (`check_output`,
`write_output`): a bad path is a one-line error before anything runs, not an OSError after.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import IO

from swarmgnn.core.errors import ConfigError
from swarmgnn.experiment.files import write_atomic_with

CONFIG = Path("config.yaml")
METRICS = Path("metrics.csv")
TENSORBOARD = Path("tb")
CHECKPOINT = Path("checkpoints") / "last.pt"
BEST_CHECKPOINT = Path("checkpoints") / "best.pt"
EVAL = Path("eval")
TRAIN_SUMMARY = Path("train_summary.json")
PLOTS = Path("plots")
REPORT = Path("report.html")
REPORT_MARKDOWN = Path("report.md")
REPORT_FILES = Path("report_files")

# plots/ holds what `plot` and `render` write: matplotlib's formats and the videos.
_FIGURE_SUFFIXES = (".png", ".pdf", ".svg", ".svgz", ".eps", ".ps", ".pgf", ".jpg", ".jpeg", ".tif", ".tiff")
_FIGURE_SUFFIXES += (".webp", ".avif", ".raw", ".rgba", ".gif", ".mp4")
# What swarmgnn writes at the top of a run folder, each with a test of the names it writes inside
# (folders) or None (files). `.NAME.PID.tmp` files are the temporaries of atomic writes.
ENTRIES: dict[Path, Callable[[str], bool] | None] = {
    CONFIG: None,
    METRICS: None,
    TENSORBOARD: lambda name: name.startswith("events.out.tfevents."),
    CHECKPOINT.parent: lambda name: name.endswith((".pt", ".pt.tmp")),
    EVAL: lambda name: name.endswith(".json"),
    TRAIN_SUMMARY: None,
    PLOTS: lambda name: name.lower().endswith(_FIGURE_SUFFIXES),
    REPORT: None,
    REPORT_MARKDOWN: None,
    REPORT_FILES: lambda name: name.endswith((".png", ".gif")),
}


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

    @property
    def plots(self) -> Path:
        return self.root / PLOTS

    @property
    def report(self) -> Path:
        return self.root / REPORT

    def entries(self) -> list[Path]:
        """The swarmgnn entries (files and folders of `ENTRIES`) that exist in the folder."""
        return [self.root / entry for entry in ENTRIES if (self.root / entry).exists()]

    def foreign_entries(self) -> list[Path]:
        """What the folder holds that swarmgnn does not write (nothing for a run folder, or a missing one)."""
        if not self.root.is_dir():
            return []
        known = {str(entry): test for entry, test in ENTRIES.items()}
        foreign = []
        for path in sorted(self.root.iterdir()):
            if _temporary(path.name):
                continue
            if path.name not in known:
                foreign.append(path)
                continue
            test = known[path.name]
            if path.is_dir() != (test is not None):  # a file where a folder belongs, or the other way
                foreign.append(path)
            elif test is not None:
                foreign += [p for p in sorted(path.iterdir()) if p.is_dir() or not (test(p.name) or _temporary(p.name))]
        return foreign


def _temporary(name: str) -> bool:
    return name.startswith(".") and name.endswith(".tmp")


def check_output(path: Path, field: str, suffixes: tuple[str, ...] | None = None) -> None:
    """Refuse an output file path that cannot be written: a folder, a suffix not in `suffixes`, or
    a path whose nearest existing folder above is a file or not writable. Creates nothing."""
    if path.is_dir():
        raise ConfigError(field, f"{str(path)!r} is a folder; allowed: a file path")
    if suffixes is not None and path.suffix.lower() not in suffixes:
        shown = repr(path.suffix) if path.suffix else "no suffix"
        raise ConfigError(field, f"{str(path)!r} has {shown}; allowed: {', '.join(suffixes)}")
    above = path.absolute().parent
    while not above.exists():
        above = above.parent
    if not above.is_dir():
        raise ConfigError(field, f"cannot write {str(path)!r}: {str(above)!r} is a file, not a folder")
    if not os.access(above, os.W_OK | os.X_OK):
        raise ConfigError(field, f"cannot write {str(path)!r}: the folder {str(above)!r} is not writable")


def write_output(path: Path, field: str, write: Callable[[IO[bytes]], object]) -> None:
    """`write_atomic_with(path, write)`, with an OS error (no space, no permission) as one `ConfigError`."""
    try:
        write_atomic_with(path, write)
    except OSError as err:
        raise ConfigError(field, f"cannot write {str(path)!r} ({err.strerror or type(err).__name__})") from None
