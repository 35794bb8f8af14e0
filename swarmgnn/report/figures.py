"""The report's training-curve figure as PNG bytes: one panel per metrics column against transitions,
one line per run (several runs overlaid)."""

from __future__ import annotations

import io
import math

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from swarmgnn.report.collect import RunData  # noqa: E402

# The columns a run's curves show, where it has values for them: the training return and loss,
# the greedy validation episodes' return; then each validation metric of the task (one run only).
MAIN_COLUMNS = ("episode_return", "loss", "validation_return")
VALIDATION_PREFIX = "validation/"
PANEL_INCHES = (4.0, 3.0)
PANELS_PER_ROW = 3
DPI = 100


def curve_columns(runs: list[RunData]) -> list[str]:
    """The columns to plot: `MAIN_COLUMNS` any run has values for, and for one run its validation metrics."""
    candidates = list(MAIN_COLUMNS)
    if len(runs) == 1:
        candidates += [c for c in runs[0].columns if c.startswith(VALIDATION_PREFIX)]
    return [c for c in candidates if any(_points(run, c)[0] for run in runs)]


def _points(run: RunData, column: str) -> tuple[list[float], list[float]]:
    """(transitions, values) of the rows that have a value in `column`."""
    rows = [row for row in run.rows if column in row and not math.isnan(row[column])]
    return [row["transitions"] for row in rows], [row[column] for row in rows]


def curves_png(runs: list[RunData]) -> bytes | None:
    """The training curves of `runs` as a PNG (None when no column has values)."""
    columns = curve_columns(runs)
    if not columns:
        return None
    per_row = min(PANELS_PER_ROW, len(columns))
    n_rows = math.ceil(len(columns) / per_row)
    size = (PANEL_INCHES[0] * per_row, PANEL_INCHES[1] * n_rows)
    fig, axes = plt.subplots(n_rows, per_row, figsize=size, squeeze=False)
    try:
        for ax, column in zip(axes.flat, columns, strict=False):
            for run in runs:
                x, y = _points(run, column)
                # A column logged once (validation of a short run) would be an invisible line.
                ax.plot(x, y, label=run.label, marker="o" if len(x) < 12 else None, markersize=3)
            ax.set_title(column, fontsize=10)
            ax.set_xlabel("transitions", fontsize=8)
            ax.tick_params(labelsize=8)
            ax.grid(alpha=0.3)
        for ax in list(axes.flat)[len(columns) :]:
            ax.set_visible(False)
        if len(runs) > 1:
            handles, labels = axes.flat[0].get_legend_handles_labels()
            fig.legend(handles, labels, loc="lower center", ncol=min(4, len(runs)), fontsize=8, frameon=False)
            fig.tight_layout(rect=(0, 0.04 + 0.03 * math.ceil(len(runs) / 4) / n_rows, 1, 1))
        else:
            fig.tight_layout()
        buffer = io.BytesIO()
        fig.savefig(buffer, format="png", dpi=DPI)
    finally:
        plt.close(fig)
    return buffer.getvalue()
