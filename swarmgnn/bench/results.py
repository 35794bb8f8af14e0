"""The result files of a benchmark: FILE.json, FILE.md and FILE.png beside each other.

Everything is rendered first and then moved into place file by file (temporary file in the
same folder + `os.replace`), so a renderer that fails leaves the previous files untouched and
a reader never sees a half-written one.
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any, NamedTuple

if TYPE_CHECKING:
    from matplotlib.figure import Figure


class ResultFiles(NamedTuple):
    """Where the results of one run go; `png` is None for a benchmark without a figure."""

    json: Path
    markdown: Path
    png: Path | None


# A Markdown renderer gets the results, the files and the command line that produced them.
Renderer = Callable[[dict[str, Any], ResultFiles, str], str]
FigureMaker = Callable[[dict[str, Any]], "Figure"]


def ratio_text(value: float | None) -> str:
    """A ratio for a table: two significant digits below 1 (0.10x, 0.018x), else one decimal (4.7x,
    1,225.3x); "-" where there is none."""
    if value is None:
        return "-"
    return f"{value:#.2g}x" if value < 1 else f"{value:,.1f}x"


def result_files(out: Path, with_figure: bool) -> ResultFiles:
    """The JSON path `out` and the Markdown and PNG paths with the same stem beside it."""
    return ResultFiles(out, out.with_suffix(".md"), out.with_suffix(".png") if with_figure else None)


def heading(bench: str, command: str, files: ResultFiles) -> list[str]:
    """The first lines of every benchmark page: its title and the command that wrote it."""
    written = ", ".join(p.name for p in (files.json, files.png) if p is not None)
    return [f"# `swarmgnn bench {bench}`", "", f"    {command}   # writes {written} and this page", ""]


def _temporary(path: Path) -> Path:
    return path.with_name(f".{path.name}.{os.getpid()}.tmp")


def write_results(
    results: dict[str, Any], out: Path, markdown: Renderer, command: str, figure: FigureMaker | None = None
) -> list[Path]:
    """Write `results` as JSON to `out`, `markdown(results, files, command)` beside it as .md and,
    when `figure` is given, `figure(results)` as .png; returns the paths written (JSON, Markdown, PNG).

    `command` is the command line that produced the results, for the page to show. The figure is
    saved at its own dpi (`Figure(dpi=...)`).
    """
    files = result_files(out, figure is not None)
    out.parent.mkdir(parents=True, exist_ok=True)
    staged: list[tuple[Path, Path]] = []
    try:
        for path, text in (
            (files.json, json.dumps(results, indent=2) + "\n"),
            (files.markdown, markdown(results, files, command)),
        ):
            tmp = _temporary(path)
            staged.append((tmp, path))
            tmp.write_text(text)
        if figure is not None and files.png is not None:
            fig = figure(results)
            tmp = _temporary(files.png)
            staged.append((tmp, files.png))
            fig.savefig(tmp, format="png", dpi="figure")
        for tmp, path in staged:
            os.replace(tmp, path)
    finally:
        for tmp, _ in staged:
            tmp.unlink(missing_ok=True)
    return [path for _, path in staged]
