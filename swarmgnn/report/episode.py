"""The episode GIF a one-run report shows: the run's own (the first GIF in RUN/plots/), else one
short episode of the trained policy drawn by `experiment/render.py`."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from swarmgnn.experiment.layout import RunLayout
from swarmgnn.report.collect import TRAINED, RunData

GIF_FPS = 10
GIF_SEED = 0


@dataclass
class Episode:
    """A GIF's bytes and a sentence saying where it comes from."""

    gif: bytes
    source: str


def episode_gif(run: RunData, render: bool, steps: int, checkpoint: Path | None = None) -> Episode | None:
    """The run's GIF from RUN/plots/, or with `render` a new one of at most `steps` steps of the
    policy in `checkpoint` (default the run's last.pt); None when the run has none and `render` is off."""
    if run.gif_path is not None:
        return Episode(run.gif_path.read_bytes(), f"{run.gif_path.relative_to(run.path)} (the run's own)")
    if not render:
        return None
    from swarmgnn.experiment.config import config_from_dict
    from swarmgnn.experiment.render import episode_video

    config = config_from_dict(run.config)
    n_agents = config.task.n_agents
    gif = episode_video(config, run.path, TRAINED, n_agents, GIF_SEED, GIF_FPS, ".gif", steps, checkpoint)
    length = "the whole episode" if steps >= config.task.max_steps else f"its first {steps} steps"
    weights = checkpoint or RunLayout(run.path).last_checkpoint
    source = (
        f"rendered for this report: the trained policy ({weights.name}), {n_agents} robots, "
        f"episode seed {GIF_SEED}, {length}"
    )
    return Episode(gif, source)
