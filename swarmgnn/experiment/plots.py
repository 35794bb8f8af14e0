"""Training-curve plots: runs that share a config name are seeds of one curve (mean and spread)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import yaml  # noqa: E402

from swarmgnn.core.errors import RunError  # noqa: E402
from swarmgnn.experiment.layout import RunLayout  # noqa: E402
from swarmgnn.experiment.metrics import read_metrics  # noqa: E402


def _group_runs(runs: list[Path]) -> dict[str, list[Path]]:
    groups: dict[str, list[Path]] = {}
    for run in runs:
        if not RunLayout(run).metrics.is_file():
            raise RunError(f"run: {str(run)!r} has no metrics.csv (not a trained swarmgnn run folder)")
        name = yaml.safe_load((run / "config.yaml").read_text()).get("name", run.name)
        groups.setdefault(name, []).append(run)
    return groups


def curve_over_seeds(
    runs: list[Path], column: str, points: int = 100
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Curves of `column` against transitions, interpolated on a common grid.

    Returns `(x [P], mean [P], low [P], high [P])`: mean and min/max over the runs.
    """
    series = []
    for run in runs:
        rows = [r for r in read_metrics(run) if r.get(column) == r.get(column)]  # drop NaN rows
        if not rows:
            raise RunError(f"run: {str(run)!r} has no values for column {column!r}")
        series.append((np.array([r["transitions"] for r in rows]), np.array([r[column] for r in rows])))
    end = min(s[0][-1] for s in series)
    start = max(s[0][0] for s in series)
    x = np.linspace(start, end, points)
    ys = np.stack([np.interp(x, sx, sy) for sx, sy in series])
    return x, ys.mean(axis=0), ys.min(axis=0), ys.max(axis=0)


def plot_runs(runs: list[Path], out: Path | None, columns: list[str], title: str | None = None) -> Path:
    groups = _group_runs(runs)
    fig, axes = plt.subplots(1, len(columns), figsize=(6 * len(columns), 4), squeeze=False)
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
    path = out or runs[0] / "plots" / "curves.png"
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
