"""`swarmgnn report RUN... [-o report.html]`: an HTML page and its Markdown twin for one run, several
runs or a sweep folder. Every check of the output path comes before anything is read or drawn.
The modules behind it are imported when the command runs, so `swarmgnn --help` stays quick."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Annotated

import typer

from swarmgnn.core.errors import ConfigError, RunError, SwarmgnnError
from swarmgnn.experiment.layout import REPORT, RunLayout, check_output, write_output

HTML_SUFFIXES = (".html", ".htm")
GIF_STEPS = 60  # steps of a rendered episode: enough to see the policy act, a few seconds to draw
MAX_GIF_STEPS = 1000


@dataclass(frozen=True)
class ReportPaths:
    """The files a report writes: the page, its Markdown beside it and the Markdown's images folder."""

    html: Path

    @property
    def markdown(self) -> Path:
        return self.html.with_suffix(".md")

    @property
    def files(self) -> Path:
        """`NAME_files/` beside `NAME.html`, as browsers save a page's parts."""
        return self.html.with_name(f"{self.html.stem}_files")


def check_report_output(out: Path) -> ReportPaths:
    """Refuse an output path the report cannot write, or one inside a run folder other than the run's
    own report (`RUN/report.html`, which the run-folder layout allows). Creates nothing."""
    from swarmgnn.report.collect import is_run_folder

    check_output(out, "--out", HTML_SUFFIXES)
    paths = ReportPaths(out)
    check_output(paths.markdown, "--out")
    if paths.files.exists() and not paths.files.is_dir():
        raise ConfigError("--out", f"{str(paths.files)!r} (for the Markdown's images) is a file, not a folder")
    for folder in out.absolute().parents:
        if is_run_folder(folder) and out.absolute() != (folder / REPORT).absolute():
            raise ConfigError(
                "--out",
                f"{str(out)!r} is inside the run folder {str(folder)!r}, which holds only what swarmgnn writes; "
                f"allowed: {str(folder / REPORT)!r} or a path outside the run",
            )
    return paths


def make_report(
    runs: list[Path],
    out: Path | None,
    gif: bool = True,
    gif_steps: int = GIF_STEPS,
    checkpoint: Path | None = None,
) -> ReportPaths:
    """Write the report of `runs` (run folders or sweep folders) to `out` (default RUN/report.html
    for one run) and report.md with its images beside it; a rendered GIF acts with `checkpoint`
    (default RUN/checkpoints/last.pt). Returns the paths written."""
    from swarmgnn.report.collect import collect_run, find_runs, run_labels
    from swarmgnn.report.page import IMAGE_NAMES, build_page
    from swarmgnn.report.render import render_html, render_markdown

    if not 1 <= gif_steps <= MAX_GIF_STEPS:
        raise ConfigError("--gif-steps", f"must be in [1, {MAX_GIF_STEPS}], got {gif_steps}")
    if out is not None:
        paths = check_report_output(out)
    if not runs:
        raise ConfigError("runs", "name at least one run folder or sweep folder")
    folders = find_runs(runs)
    if checkpoint is not None and len(folders) > 1:
        raise ConfigError("--checkpoint", "picks the policy of one run's GIF; a report of several runs has none")
    if checkpoint is not None and not checkpoint.is_file():
        raise ConfigError("--checkpoint", f"no such checkpoint file {str(checkpoint)!r}")
    if out is None:
        if len(runs) > 1 or len(folders) > 1 or not RunLayout(runs[0]).config.is_file():
            raise ConfigError("--out", "a report of several runs or a sweep needs --out PATH.html")
        paths = check_report_output(RunLayout(folders[0]).report)
    collected = [collect_run(folder, label) for folder, label in zip(folders, run_labels(folders), strict=True)]
    subject = runs[0].absolute().name if len(runs) == 1 else None
    page = build_page(collected, subject, paths.files.name, gif, gif_steps, checkpoint)
    html, markdown = render_html(page), render_markdown(page)
    for image in page.images:
        write_output(paths.files / image.name, "--out", lambda f, data=image.data: f.write(data))
    written = {image.name for image in page.images}
    for name in IMAGE_NAMES:
        if name not in written:  # an earlier report's image this one no longer shows
            (paths.files / name).unlink(missing_ok=True)
    write_output(paths.markdown, "--out", lambda f: f.write(markdown.encode()))
    write_output(paths.html, "--out", lambda f: f.write(html.encode()))
    return paths


def report(
    runs: Annotated[list[Path], typer.Argument(help="run folders, or a sweep folder (its trials/ are the runs)")],
    out: Annotated[
        Path | None,
        typer.Option(
            "--out", "-o", help="HTML file (default RUN/report.html for one run); NAME.md and NAME_files/ beside it"
        ),
    ] = None,
    gif: Annotated[
        bool, typer.Option(help="one run: render an episode GIF when RUN/plots/ has none (a few seconds)")
    ] = True,
    gif_steps: Annotated[int, typer.Option(help="steps of the rendered episode")] = GIF_STEPS,
    checkpoint: Annotated[
        Path | None, typer.Option(help="the rendered GIF's policy (default RUN/checkpoints/last.pt)")
    ] = None,
) -> None:
    """A report page (HTML, self-contained) and its Markdown: config, eval tables, curves, an episode."""
    try:
        paths = make_report(runs, out, gif, gif_steps, checkpoint)
    except SwarmgnnError as err:
        _fail(str(err))
    except OSError as err:
        where = f" ({str(err.filename)!r})" if err.filename else ""
        _fail(str(RunError(f"run: {err.strerror or type(err).__name__}{where}")))
    typer.echo(f"written {paths.html} (and {paths.markdown.name}, images in {paths.files.name}/)")


def _fail(message: str) -> None:
    typer.echo(f"error: {message}", err=True)
    raise typer.Exit(code=2)
