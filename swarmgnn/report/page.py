"""The content of a report page, built from collected runs: the sections, their tables and images.
The templates (`render.py`) lay it out as HTML and as Markdown."""

from __future__ import annotations

import base64
import importlib.metadata
import math
from dataclasses import dataclass, field
from datetime import datetime
from pathlib import Path

from swarmgnn.report.collect import EvalResult, RunData
from swarmgnn.report.episode import Episode, episode_gif
from swarmgnn.report.figures import curves_png
from swarmgnn.report.tables import Table, comparison_table, eval_table, size_tables

CURVES = "curves.png"
EPISODE = "episode.gif"
IMAGE_NAMES = (CURVES, EPISODE)  # every image a report writes beside its Markdown


@dataclass
class Image:
    """An image of the page: its file name beside the Markdown, its type and bytes."""

    name: str
    mime: str
    data: bytes
    alt: str

    def data_uri(self) -> str:
        """The image as a `data:` URI, so the HTML page holds it."""
        return f"data:{self.mime};base64,{base64.b64encode(self.data).decode('ascii')}"


@dataclass
class EvalSection:
    """One eval JSON: its table of every policy and, for several team sizes, its team-size tables."""

    result: EvalResult
    table: Table
    size_tables: list[Table]

    @property
    def heading(self) -> str:
        return f"eval/{self.result.name}.json"

    @property
    def description(self) -> str:
        text = f"{self.result.task}, {self.result.episodes} episodes per team size, seed {self.result.seed}"
        if self.result.task_changes:
            changed = ", ".join(f"task.{key} = {value}" for key, value in self.result.task_changes.items())
            text += f"; evaluated on a changed task: {changed}"
        return text


@dataclass
class RunSection:
    """What the page shows of one run."""

    run: RunData
    facts: list[tuple[str, str]]
    evals: list[EvalSection]
    curves: Image | None = None
    episode: Image | None = None
    episode_source: str = ""


@dataclass
class Page:
    """A whole report: one run's sections, or for several runs their comparison, overlaid curves and
    each run's evaluation and config."""

    title: str
    generated: str  # when and by which swarmgnn version
    runs: list[RunSection]
    comparison: Table | None = None
    curves: Image | None = None  # several runs: their curves overlaid
    files_dir: str = ""  # the folder beside the Markdown its images are in
    images: list[Image] = field(default_factory=list)


def run_facts(run: RunData) -> list[tuple[str, str]]:
    """The run's key facts, label and value: task, team, model, learner, progress, time."""
    task, config = run.config["task"], run.config
    transitions = run.summary.get("transitions", run.final("transitions"))
    episodes = run.summary.get("episodes", run.final("episodes"))
    wall = run.summary.get("wall_time", run.final("wall_time"))
    finished = "finished" if run.summary else "not finished (no train_summary.json)"
    return [
        ("folder", str(run.path)),
        ("task", f"{task['name']} ({task['n_agents']} robots, {task['num_envs']} environments)"),
        ("model", config["model"]["name"]),
        ("learner", config["learner"]["name"]),
        ("seed", str(config["seed"])),
        ("trained", f"{_count(transitions)} transitions, {_count(episodes)} episodes, {_seconds(wall)}; {finished}"),
    ]


def _count(value: float) -> str:
    return "-" if value is None or math.isnan(value) else f"{value:,.0f}"


def _seconds(value: float) -> str:
    if value is None or math.isnan(value):
        return "- s"
    return f"{value:,.0f} s" if value >= 10 else f"{value:.1f} s"


def run_section(run: RunData, curves: bytes | None = None, episode: Episode | None = None) -> RunSection:
    """A run's section, with its curves figure (PNG) and episode where the page shows them."""
    evals = [EvalSection(result, eval_table(result), size_tables(result)) for result in run.evals]
    section = RunSection(run, run_facts(run), evals)
    if curves is not None:
        section.curves = Image(CURVES, "image/png", curves, f"training curves of {run.label}")
    if episode is not None:
        section.episode = Image(EPISODE, "image/gif", episode.gif, f"an episode of {run.label}")
        section.episode_source = episode.source
    return section


def build_page(
    runs: list[RunData], subject: str | None, files_dir: str, gif: bool, gif_steps: int, checkpoint: Path | None = None
) -> Page:
    """The page of one run (its curves and an episode GIF: the run's own, or with `gif` one of
    `gif_steps` steps of `checkpoint`'s policy rendered) or of several (comparison, overlaid curves; no
    GIFs), titled by `subject` (the folder named: a run's or a sweep's) where there is one."""
    version = importlib.metadata.version("swarmgnn")
    generated = f"{datetime.now().astimezone():%Y-%m-%d %H:%M %Z} by swarmgnn {version}"
    if len(runs) == 1:
        run = runs[0]
        section = run_section(run, curves_png(runs), episode_gif(run, gif, gif_steps, checkpoint))
        images = [image for image in (section.curves, section.episode) if image is not None]
        title = f"swarmgnn report: {subject or run.label}"
        return Page(title, generated, [section], files_dir=files_dir, images=images)
    curves = curves_png(runs)
    overlay = Image(CURVES, "image/png", curves, "training curves of the runs") if curves else None
    title = f"swarmgnn report: {subject} ({len(runs)} runs)" if subject else f"swarmgnn report: {len(runs)} runs"
    page = Page(title, generated, [run_section(run) for run in runs], comparison_table(runs), overlay, files_dir)
    page.images = [overlay] if overlay else []
    return page
