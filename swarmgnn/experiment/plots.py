"""Training-curve plots: runs that share a config name are seeds of one curve (mean and spread)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.backends.backend_agg import FigureCanvasAgg  # noqa: E402

from swarmgnn.core.errors import ConfigError, RunError  # noqa: E402
from swarmgnn.experiment.config import read_yaml  # noqa: E402
from swarmgnn.experiment.layout import PLOTS, RunLayout, check_output, write_output  # noqa: E402
from swarmgnn.experiment.metrics import read_metrics  # noqa: E402

FORMATS = tuple(f".{ext}" for ext in FigureCanvasAgg.get_supported_filetypes())


def _group_runs(runs: list[Path]) -> dict[str, list[Path]]:
    groups: dict[str, list[Path]] = {}
    for run in runs:
        layout = RunLayout(run)
        if not run.is_dir():
            raise RunError(f"run: no such run folder {str(run)!r}")
        if not layout.metrics.is_file():
            raise RunError(f"run: {str(run)!r} has no metrics.csv (not a trained swarmgnn run folder)")
        if not layout.config.is_file():
            raise RunError(f"run: {str(run)!r} has no config.yaml (not a swarmgnn run folder)")
        config = read_yaml(layout.config, "run")
        if not isinstance(config, dict):
            raise RunError(f"run: {str(layout.config)!r} is not a swarmgnn config (a mapping of sections)")
        groups.setdefault(str(config.get("name", run.name)), []).append(run)
    return groups


def _columns(run: Path) -> list[str]:
    """The columns of the run's metrics.csv (its header)."""
    with RunLayout(run).metrics.open(newline="") as f:
        header = f.readline().strip()
    return header.split(",") if header else []


def check_columns(runs: list[Path], columns: list[str]) -> None:
    """Every run's metrics.csv must have `transitions` and every column asked for (`--metric`)."""
    for run in runs:
        have = _columns(run)
        if "transitions" not in have:
            raise RunError(
                f"run: {str(RunLayout(run).metrics)!r} is not a swarmgnn metrics file (no transitions column)"
            )
        for column in columns:
            if column not in have:
                allowed = ", ".join(c for c in have if c != "transitions")
                raise ConfigError("--metric", f"{str(run)!r} has no column {column!r}; allowed: {allowed}")


def _rows(run: Path) -> list[dict[str, float]]:
    try:
        return read_metrics(run)
    except (ValueError, UnicodeDecodeError, OSError) as err:
        path = str(RunLayout(run).metrics)
        raise RunError(f"run: {path!r} is not a readable metrics file ({str(err).splitlines()[0]})") from None


def curve_over_seeds(
    runs: list[Path], column: str, points: int = 100
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Curves of `column` against transitions, interpolated on a common grid.

    Returns `(x [P], mean [P], low [P], high [P])`: mean and min/max over the runs.
    """
    series = []
    for run in runs:
        rows = [r for r in _rows(run) if r.get(column) == r.get(column)]  # drop NaN rows
        if not rows:
            raise RunError(f"run: {str(run)!r} has no values for column {column!r}")
        series.append((np.array([r["transitions"] for r in rows]), np.array([r[column] for r in rows])))
    end = min(s[0][-1] for s in series)
    start = max(s[0][0] for s in series)
    x = np.linspace(start, end, points)
    ys = np.stack([np.interp(x, sx, sy) for sx, sy in series])
    return x, ys.mean(axis=0), ys.min(axis=0), ys.max(axis=0)


def plot_runs(runs: list[Path], out: Path | None, columns: list[str], title: str | None = None) -> Path:
    """Plot `columns` of the runs' metrics.csv against transitions, one curve per config name (its
    runs are seeds: mean and min-max band), into `out` (default FIRST_RUN/plots/curves.png; any
    format matplotlib writes, by suffix). Returns the path written."""
    path = out or runs[0] / PLOTS / "curves.png"
    check_output(path, "--out", FORMATS)
    groups = _group_runs(runs)
    check_columns(runs, columns)
    fig, axes = plt.subplots(1, len(columns), figsize=(6 * len(columns), 4), squeeze=False)
    try:
        for ax, column in zip(axes[0], columns, strict=True):
            for name, members in groups.items():
                x, mean, low, high = curve_over_seeds(members, column)
                ax.plot(x, mean, label=f"{name} ({len(members)} seed{'s' if len(members) > 1 else ''})")
                ax.fill_between(x, low, high, alpha=0.25)
            ax.set_xlabel("transitions (single-environment steps)")
            ax.set_ylabel(column)
            ax.grid(alpha=0.3)
            ax.legend(fontsize=8)
        if title:
            fig.suptitle(title)
        fig.tight_layout()
        write_output(path, "--out", lambda f: fig.savefig(f, format=path.suffix[1:].lower(), dpi=120))
    finally:
        plt.close(fig)
    return path
